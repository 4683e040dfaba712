"""Scenario loading: every shipped config loads; bad configs fail with one line naming the key."""
from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.engine.scenario import load_scenario, scenario_from_dict

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'


@pytest.mark.parametrize('path', sorted(SCENARIOS.glob('*.yaml')), ids=lambda p: p.name)
def test_every_shipped_scenario_loads(path: Path):
    sc = load_scenario(path)
    assert sc.n_steps > 0
    assert sc.topology.n == sc.plant.initial_positions.shape[0]


def test_base_inheritance_overrides_only_what_it_names():
    s0 = load_scenario(SCENARIOS / 's0_step_disturbances.yaml')
    s2 = load_scenario(SCENARIOS / 's2_p3_both.yaml')
    assert s2.perturbation.mass == 1.3 and s2.perturbation.damping == 0.7
    assert s2.dt == s0.dt and s2.disturbance_config == s0.disturbance_config


def test_resolved_config_round_trips(s0_dict):
    sc = scenario_from_dict(s0_dict, 's0')
    again = scenario_from_dict(yaml.safe_load(sc.resolved_yaml()), 'resolved')
    assert again.resolved() == sc.resolved()


def test_yaml_exponent_floats_are_numbers(tmp_path):
    text = (SCENARIOS / 's3_nonideal.yaml').read_text().replace('1.0e-3', '1e-3')
    target = tmp_path / 's3.yaml'
    target.write_text(text.replace('base: s0_step_disturbances.yaml', f'base: {SCENARIOS / "s0_step_disturbances.yaml"}'))
    assert load_scenario(target).sensor.noise_position == 1e-3


def _mutations():
    """(id, mutate(data), text that must appear in the error)."""
    def set_(path, value):
        def f(d):
            node = d
            for k in path[:-1]:
                node = node[k]
            node[path[-1]] = value
        return f

    def delete(path):
        def f(d):
            node = d
            for k in path[:-1]:
                node = node[k]
            del node[path[-1]]
        return f

    return [
        ('unknown top-level key', set_(['durration'], 5.0), "bad.yaml: unknown key 'durration' (did you mean 'duration'?)"),
        ('missing duration', delete(['duration']), 'duration: missing required key'),
        ('duration is a string', set_(['duration'], 'long'), 'duration: must be a number'),
        ('negative dt', set_(['dt'], -0.001), 'dt: must be > 0'),
        ('nan duration', set_(['duration'], math.nan), 'duration: must be a finite number'),
        ('unknown plant kind', set_(['plant', 'kind'], 'rocket'), 'plant.kind: must be one of'),
        ('unknown plant parameter', set_(['plant', 'params'], {'mas': 1.0}), "'mas'"),
        ('plant parameter wrong type', set_(['plant', 'params'], {'mass': 'heavy'}), "'mass'"),
        ('wrong number of initial positions', set_(['plant', 'initial_positions'], [0.1, 0.2]), 'plant.initial_positions: must have 3 rows'),
        ('unknown controller', set_(['controller', 'name'], 'magic'), "controller.name: unknown controller 'magic'"),
        ('unknown controller parameter', set_(['controller', 'params'], {'gain_typo': 1.0}), "'gain_typo'"),
        ('disconnected graph', set_(['topology'], {'adjacency': [[0, 0, 0], [0, 0, 0], [0, 0, 0]], 'pinning': [1, 0, 0]}),
         'followers 2, 3 cannot be reached'),
        ('no pinned follower', set_(['topology'], {'preset': 'chain', 'n': 3, 'pinned': []}), 'no follower is pinned'),
        ('adjacency not square', set_(['topology'], {'adjacency': [[0, 1], [1, 0]], 'pinning': [1, 1, 1]}), 'adjacency must be 3x3'),
        ('negative delay', set_(['nonideal'], {'delay_steps': -1}), 'nonideal.delay_steps: must be >= 0'),
        ('negative noise', set_(['nonideal'], {'noise_position': -0.1}), 'nonideal.noise_position: must be >= 0'),
        ('zero saturation', set_(['nonideal'], {'saturation': 0.0}), 'nonideal.saturation: must be > 0'),
        ('unknown integrator', set_(['integrator', 'method'], 'euler_forward'), 'integrator.method: must be one of'),
        ('bad neighbour rule', set_(['neighbour_data'], 'yesterday'), 'neighbour_data: must be one of'),
        ('disturbance levels mismatch', set_(['disturbance', 'levels'], [0.0, 1.0]), 'disturbance.levels: must have 6 rows'),
        ('reference kind unknown', set_(['reference'], {'kind': 'square'}), 'reference.kind: must be one of'),
        ('metrics follower out of range', set_(['metrics', 'follower'], 7), 'metrics.follower: must be <= 3'),
        ('huge topology', set_(['topology'], {'preset': 'chain', 'n': 10**9}), 'topology.n: must be <= 1000'),
        ('too many steps', set_(['dt'], 1e-9), 'steps; at most'),
    ]


@pytest.mark.parametrize('name,mutate,needle', _mutations(), ids=[m[0] for m in _mutations()])
def test_bad_config_is_rejected_with_one_line_naming_the_key(s0_dict, name, mutate, needle):
    data = copy.deepcopy(s0_dict)
    mutate(data)
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(data, 'bad.yaml')
    message = str(info.value)
    assert '\n' not in message
    assert message.startswith('bad.yaml: ') or 'bad.yaml' in message
    assert needle in message, message


BAD_FILES = {
    'not_yaml.yaml': 'name: [unclosed\n',
    'a_list.yaml': '- 1\n- 2\n',
    'empty.yaml': '',
    'base_loop.yaml': 'base: base_loop.yaml\nname: x\n',
    'missing_base.yaml': 'base: nowhere.yaml\nname: x\n',
}


@pytest.mark.parametrize('filename', sorted(BAD_FILES))
def test_validate_cli_exits_2_with_one_line(tmp_path, filename):
    path = tmp_path / filename
    path.write_text(BAD_FILES[filename])
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'validate', str(path)],
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('hydrosync: error: '), proc.stderr
    assert 'Traceback' not in proc.stderr


def test_validate_cli_accepts_shipped_configs():
    files = [str(p) for p in sorted(SCENARIOS.glob('*.yaml'))]
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'validate', *files],
                          capture_output=True, text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(': ok') == len(files)


def test_merge_config_replaces_a_mapping_of_another_kind_or_topology_form():
    from hydro_sync_nodes.engine.scenario import merge_config

    base = {'topology': {'adjacency': [[0, 1], [1, 0]], 'pinning': [1, 0]},
            'disturbance': {'kind': 'steps', 'times': [1.0], 'levels': [0, 1]}, 'dt': 0.001}
    over = {'topology': {'preset': 'chain', 'n': 2}, 'disturbance': {'kind': 'none'}, 'dt': 0.002}
    merged = merge_config(base, over)
    assert merged == {'topology': {'preset': 'chain', 'n': 2}, 'disturbance': {'kind': 'none'}, 'dt': 0.002}
    # the same form or kind merges key by key
    same = merge_config(base, {'topology': {'pinning': [1, 1]}, 'disturbance': {'times': [2.0]}})
    assert same['topology'] == {'adjacency': [[0, 1], [1, 0]], 'pinning': [1, 1]}
    assert same['disturbance'] == {'kind': 'steps', 'times': [2.0], 'levels': [0, 1]}
    assert merge_config({'topology': {'preset': 'chain', 'n': 3}}, {'topology': {'n': 5}}) == \
        {'topology': {'preset': 'chain', 'n': 5}}
    over['topology']['n'] = 9  # nothing of the override is shared with the result
    assert merged['topology']['n'] == 2
