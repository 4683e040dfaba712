"""An unknown config key is named with the nearest valid key, wherever a config is read."""
from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hydro_sync_nodes.core.controllers import make_params
from hydro_sync_nodes.core.errors import ConfigError, did_you_mean, reject_unknown_keys
from hydro_sync_nodes.core.plants import make_plant
from hydro_sync_nodes.engine.scenario import _PLANT_KEYS, _TOP_KEYS, load_scenario, scenario_from_dict
from hydro_sync_nodes.evaluation.campaigns.study import load_study
from hydro_sync_nodes.nodes.params import unknown_parameters

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'


def _error(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data, 'bad.yaml')
    message = str(info.value)
    assert '\n' not in message
    return message


def _misspelt_duration_file(tmp_path: Path, s0_dict: dict) -> Path:
    data = {k: v for k, v in s0_dict.items() if k != 'duration'}
    path = tmp_path / 'typo.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False) + 'durration: 20\n', encoding='utf-8')
    return path


def test_did_you_mean_names_the_closest_candidate_ignoring_case():
    assert did_you_mean('durration', ['dt', 'duration', 'description']) == " (did you mean 'duration'?)"
    assert did_you_mean('Duration', ['duration']) == " (did you mean 'duration'?)"
    assert did_you_mean('kp', ['Kp', 'Ki']) == " (did you mean 'Kp'?)"
    assert did_you_mean('xyz', ['duration', 'dt']) == ''
    assert did_you_mean(3, ['duration']) == '' and did_you_mean('a', []) == ''


def test_reject_unknown_keys_gives_the_section_then_the_key():
    with pytest.raises(ConfigError) as info:
        reject_unknown_keys({'cout': 1}, {'count', 'seed'}, 'f.yaml: draws', '; expected one of count, seed')
    assert str(info.value) == "f.yaml: draws: unknown key 'cout' (did you mean 'count'?); expected one of count, seed"
    with pytest.raises(ConfigError) as info:
        reject_unknown_keys({'zzz': 1}, {'count'}, 'f.yaml: draws')
    assert str(info.value) == "f.yaml: draws: unknown key 'zzz'"
    reject_unknown_keys({'count': 1}, {'count'}, 'f.yaml: draws')


def test_a_misspelt_required_key_is_named_not_reported_missing(tmp_path, s0_dict):
    path = _misspelt_duration_file(tmp_path, s0_dict)
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert str(info.value) == f"{path}: unknown key 'durration' (did you mean 'duration'?)"


def test_a_misspelt_key_of_a_section_names_the_section_then_the_key(s0_dict):
    data = copy.deepcopy(s0_dict)
    data['nonideal'] = {'saturatoin': 1.5}
    assert _error(data) == "bad.yaml: nonideal: unknown key 'saturatoin' (did you mean 'saturation'?)"
    data = copy.deepcopy(s0_dict)
    data['plant']['initial_positons'] = data['plant'].pop('initial_positions')
    assert _error(data) == "bad.yaml: plant: unknown key 'initial_positons' (did you mean 'initial_positions'?)"
    data = copy.deepcopy(s0_dict)
    data['Duration'] = data.pop('duration')
    assert _error(data) == "bad.yaml: unknown key 'Duration' (did you mean 'duration'?)"


@pytest.mark.parametrize('topology, message', [
    ({'presett': 'chain', 'n': 3}, "topology: unknown key 'presett' (did you mean 'preset'?)"),
    ({'preset': 'chain', 'nn': 3}, "topology: unknown key 'nn' (did you mean 'n'?)"),
    ({'preset': 'chain', 'n': 3, 'pinning': 'first'}, "topology: unknown key 'pinning' (did you mean 'pinned'?)"),
    ({'adjacency': [[0, 1, 0], [1, 0, 1], [0, 1, 0]], 'pinned': [1, 0, 0]},
     "topology: unknown key 'pinned' (did you mean 'pinning'?)"),
])
def test_a_misspelt_topology_key_is_named(s0_dict, topology, message):
    data = copy.deepcopy(s0_dict)
    data['topology'] = topology
    assert _error(data) == f'bad.yaml: {message}'


def test_a_key_with_nothing_close_is_named_alone(s0_dict):
    data = copy.deepcopy(s0_dict)
    data['xyz'] = 1
    assert _error(data) == "bad.yaml: unknown key 'xyz'"
    data = copy.deepcopy(s0_dict)
    data['metrics'] = {'qqq': 1}
    assert _error(data) == "bad.yaml: metrics: unknown key 'qqq'"
    data = copy.deepcopy(s0_dict)
    data['a\nb'] = 1  # an unprintable key stays on one line
    assert _error(data) == "bad.yaml: unknown key 'a\\nb'"


@pytest.mark.parametrize('path', [
    ('name',), ('duration',), ('dt',), ('topology',), ('plant',), ('reference',), ('controller',),
    ('plant', 'kind'), ('plant', 'initial_positions'), ('controller', 'name'), ('topology', 'n'),
    ('reference', 'kind'), ('disturbance', 'times'), ('disturbance', 'levels'),
], ids='.'.join)
def test_a_missing_required_key_with_nothing_close_stays_missing(s0_dict, path):
    """Valid keys beside it (perturbation beside duration, initial_velocities beside initial_positions)
    are never taken for its misspelling."""
    data = copy.deepcopy(s0_dict)
    data['perturbation'] = {'mass': 1.1}
    data['plant']['initial_velocities'] = [[0.0]] * 3
    data['disturbance']['scale'] = 1.0
    node = data
    for key in path[:-1]:
        node = node[key]
    del node[path[-1]]
    assert _error(data) == f'bad.yaml: {".".join(path)}: missing required key'


def test_the_key_lists_cover_every_key_the_scenario_writes(s0_dict):
    resolved = scenario_from_dict(s0_dict, 's0').resolved()
    assert set(_TOP_KEYS) == set(resolved) | {'links', 'hardware'}  # written only when given
    assert set(_PLANT_KEYS) == set(resolved['plant'])


def test_a_misspelt_link_key_is_named(s0_dict):
    data = copy.deepcopy(s0_dict)
    data['links'] = [{'edges': 'all', 'dorp': 0.1}]
    assert _error(data) == "bad.yaml: links[0]: unknown key 'dorp' (did you mean 'drop'?)"


def test_a_misspelt_controller_parameter_names_the_nearest(s0_dict):
    with pytest.raises(ConfigError) as info:
        make_params('ftsmc', {'lambda_1': 1.0})
    assert str(info.value).startswith("unknown parameter 'lambda_1' for controller 'ftsmc' (did you mean 'lambda1'?); "
                                      "expected one of ['K1_0',")
    data = copy.deepcopy(s0_dict)
    data['controller'] = {'name': 'pid', 'params': {'kp': 2.0}}
    assert _error(data).startswith("bad.yaml: controller.params: unknown parameter 'kp' for controller 'pid' "
                                   "(did you mean 'Kp'?); expected one of")


def test_a_misspelt_plant_parameter_names_the_nearest(s0_dict):
    with pytest.raises(ConfigError) as info:
        make_plant('normalized_cylinder', {'dampng': 1.0})
    assert str(info.value) == ("unknown parameter 'dampng' for plant 'normalized_cylinder' (did you mean 'damping'?); "
                               'expected one of mass, damping, b_u, p_v, p_s')
    data = copy.deepcopy(s0_dict)
    data['plant']['params'] = {'mas': 1.2}
    assert _error(data).startswith("bad.yaml: plant.params: unknown parameter 'mas' for plant 'normalized_cylinder' "
                                   "(did you mean 'mass'?);")


def _study(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'study.yaml'
    path.write_text(text.format(scenario=S0), encoding='utf-8')
    return path


@pytest.mark.parametrize('text, message', [
    ('stduy:\n  scenario: {scenario}\n', "unknown key 'stduy' (did you mean 'study'?)"),
    ('study:\n  scenario: {scenario}\n  sampels: 2\n',
     "study: unknown key 'sampels' (did you mean 'samples'?); expected one of controllers, description,"),
    ('study:\n  scenario: {scenario}\n  samples: 2\n  factors: {{mas: [0.9, 1.1]}}\n',
     "study.factors: unknown key 'mas' (did you mean 'mass'?); expected one of initial_offset,"),
])
def test_a_misspelt_study_key_names_the_nearest(tmp_path, text, message):
    path = _study(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_study(path)
    assert str(info.value).startswith(f'{path}: {message}'), str(info.value)


def test_unknown_node_parameters_name_the_nearest_declared_one():
    assert unknown_parameters(['scenario', 'startup_timout', 'zzz']) == [
        "startup_timout (did you mean 'startup_timeout'?)", 'zzz']
    assert unknown_parameters(['scenario', 'mode']) == []


def test_validate_cli_names_the_misspelt_key_in_one_line_and_exits_2(tmp_path, s0_dict):
    exe = Path(sys.executable).with_name('hydrosync')
    if not exe.is_file():
        pytest.skip('the hydrosync entry point is not installed beside this interpreter')
    path = _misspelt_duration_file(tmp_path, s0_dict)
    proc = subprocess.run([str(exe), 'validate', str(path)], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert proc.stderr.splitlines() == [f"hydrosync: error: {path}: unknown key 'durration' (did you mean 'duration'?)"]
