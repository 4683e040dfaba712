"""Batch mode: every lane equals the run the per-step engine makes of it alone, bit for bit."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.core.controllers import CONTROLLERS, make_params
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.engine.batch import batch_key, check_batchable, simulate_batch
from hydro_sync_nodes.engine.runlog import RunLog
from hydro_sync_nodes.engine.scenario import ControllerSpec, load_scenario, scenario_from_dict
from hydro_sync_nodes.engine.simulate import simulate

SCENARIOS = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'

LANE_CONTROLLERS = tuple(name for name, cls in CONTROLLERS.items() if cls.lane_form and 'position' in cls.stages)
ARRAYS = ('measured_position', 'measured_velocity', 'measured_extra', 'command',
          'diagnostics', 'true_position', 'true_velocity', 'applied_input', 'internals')


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal in every bit (``-0.0`` is not ``0.0``), any NaN equal to any NaN."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return False
    nan = np.isnan(a)
    return bool(np.array_equal(nan, np.isnan(b)) and np.array_equal(a.view(np.int64)[~nan], b.view(np.int64)[~nan]))


def assert_same_run(batch: RunLog, alone: RunLog) -> None:
    for name in ('t', 'reference_position', 'reference_velocity', 'reference_acceleration'):
        assert same_bits(getattr(batch, name), getattr(alone, name)), name
    assert len(batch.followers) == len(alone.followers)
    for fb, fa in zip(batch.followers, alone.followers):
        for name in ('joint_names', 'input_names', 'diagnostic_names', 'internal_names', 'extra_names'):
            assert getattr(fb, name) == getattr(fa, name), name
        for name in ('leader_estimate_position', 'leader_estimate_velocity'):
            b, a = getattr(fb, name), getattr(fa, name)
            assert (b is None) == (a is None), name
            assert b is None or same_bits(b, a), name
        for name in ARRAYS:
            b, a = getattr(fb, name), getattr(fa, name)
            assert b.shape == a.shape, name
            assert same_bits(b, a), f'{name}: largest difference {np.nanmax(np.abs(b - a))}'
    assert batch.metadata == alone.metadata
    assert batch.extra == alone.extra


def _variants(s0_dict: dict, controller: str) -> list[dict]:
    """S0, S1, S2-P3 and a shifted start, each 0.4 s with the disturbances moved into that window."""
    base = copy.deepcopy(s0_dict)
    base.update(duration=0.4, controller={'name': controller},
                metrics={'follower': 1, 'eps': 0.025, 't_w': 0.05, 't_d': 0.1})
    base['disturbance'] = {'kind': 'steps', 'times': [0.1, 0.25], 'levels': [0.0, 0.8, -1.0]}
    s1 = copy.deepcopy(base)
    s1.update(name='S1', disturbance={'kind': 'sinusoid', 'amplitude': [2.0], 'omega': 2.0, 'start': 0.1})
    p3 = copy.deepcopy(base)
    p3.update(name='S2-P3', perturbation={'mass': 1.3, 'damping': 0.7})
    shifted = copy.deepcopy(base)
    shifted['name'] = 'shifted'
    shifted['plant']['initial_positions'] = [-0.3, 0.05, 0.4]
    shifted['reference'] = {'kind': 'sinusoid', 'amplitude': 0.5, 'omega': 2.0}
    return [base, s1, p3, shifted]


def test_every_law_with_a_lane_form_is_covered():
    assert set(LANE_CONTROLLERS) == set(GAIN_SETS) >= {'ftsmc', 'smc', 'etasmc', 'pid', 'fixed_time_smc', 'dobc', 'asmc'}


def test_a_law_without_a_lane_form_runs_alone(s0_dict):
    class Unlaned(type(CONTROLLERS['pid'])):
        lane_form = False

    scenario = scenario_from_dict({**s0_dict, 'controller': {'name': 'pid'}})
    original = CONTROLLERS['pid']
    CONTROLLERS._items['pid'] = Unlaned
    try:
        with pytest.raises(ConfigError, match="controller 'pid' has no lane form"):
            batch_key(scenario)
    finally:
        CONTROLLERS._items['pid'] = original


@pytest.mark.parametrize('controller', LANE_CONTROLLERS)
def test_each_lane_equals_its_run_alone(s0_dict, controller):
    scenarios = [scenario_from_dict(d) for d in _variants(s0_dict, controller)]
    for lane, sc in zip(simulate_batch(scenarios), scenarios):
        assert_same_run(lane, simulate(sc))


@pytest.mark.parametrize('controller', LANE_CONTROLLERS)
def test_noisy_delayed_saturated_lanes_equal_their_runs_alone(s0_dict, controller):
    data = copy.deepcopy(s0_dict)
    data.update(duration=0.4, controller={'name': controller},
                nonideal={'saturation': 1.0, 'rate_limit': 50.0, 'noise_position': 1e-3, 'noise_velocity': 1e-2,
                          'delay_steps': 5})
    scenarios = [scenario_from_dict({**data, 'seed': seed}) for seed in (1, 2, 7)]
    logs = simulate_batch(scenarios)
    for lane, sc in zip(logs, scenarios):
        assert_same_run(lane, simulate(sc))
    assert not np.array_equal(logs[0].followers[0].measured_position, logs[1].followers[0].measured_position)


def test_the_comparison_scenarios_batch_by_structure():
    s0, s1, s3 = (load_scenario(SCENARIOS / f) for f in ('s0_step_disturbances.yaml', 's1_continuous_disturbance.yaml',
                                                         's3_nonideal.yaml'))
    assert batch_key(s0) == batch_key(s1) == batch_key(s3) == batch_key(s0.replace(seed=4, name='other'))
    with pytest.raises(ConfigError, match=r"'controller' differs"):
        check_batchable([s0, s3.replace(controller=ControllerSpec('smc', make_params('smc')))])


def test_lanes_with_different_sensors_and_actuators_equal_their_runs_alone(s0_dict):
    """S0-like lanes beside noisy, delayed, saturated ones (and other delays) in one batch."""
    base = _variants(s0_dict, 'ftsmc')[0]
    nonideal = [{}, {'saturation': 1.0, 'rate_limit': 50.0, 'noise_position': 1e-3, 'noise_velocity': 1e-2,
                     'delay_steps': 5},
                {'delay_steps': 2}, {'noise_velocity': 2e-2}, {'rate_limit': 20.0}]
    scenarios = [scenario_from_dict({**base, 'seed': k, 'nonideal': ni}) for k, ni in enumerate(nonideal)]
    for lane, sc in zip(simulate_batch(scenarios), scenarios):
        assert_same_run(lane, simulate(sc))


@pytest.mark.filterwarnings('ignore:overflow encountered')
def test_a_diverging_lane_is_cut_like_its_run_alone_and_the_others_run_on(s0_dict):
    data = copy.deepcopy(s0_dict)
    data.update(duration=0.6)
    unstable = {**copy.deepcopy(data), 'name': 'unstable', 'perturbation': {'mass': 1e-4, 'damping': 1.0}}
    scenarios = [scenario_from_dict(data), scenario_from_dict(unstable)]
    stable, diverged = simulate_batch(scenarios)
    assert diverged.metadata['status'].startswith('diverged: follower 1 state became non-finite')
    assert len(diverged.t) < len(stable.t) == 600
    for lane, sc in zip((stable, diverged), scenarios):
        assert_same_run(lane, simulate(sc))


def test_what_cannot_form_a_batch_is_refused_in_one_line(s0_dict):
    a = scenario_from_dict(s0_dict)
    with pytest.raises(ConfigError, match=r"'controller' differs"):
        check_batchable([a, scenario_from_dict({**s0_dict, 'controller': {'name': 'smc'}})])
    with pytest.raises(ConfigError, match='at least one'):
        simulate_batch([])
    faulty = copy.deepcopy(s0_dict)
    faulty['links'] = [{'from': 1, 'to': 2, 'drop': 0.1}]
    with pytest.raises(ConfigError, match='link faults'):
        simulate_batch([scenario_from_dict(faulty)])
    arm = load_scenario(SCENARIOS / 'a0_angle_stage.yaml')
    with pytest.raises(ConfigError, match='cannot run as lanes'):
        simulate_batch([arm])


@pytest.mark.parametrize('controller', ('ftsmc', 'asmc'))
@pytest.mark.parametrize('neighbour_data', ('previous_step', 'same_step'))
def test_lanes_equal_their_runs_on_a_chain_and_with_same_step_data(s0_dict, controller, neighbour_data):
    """A chain (followers differ in neighbours and pinning: one controller per follower) and a ring
    of 4 (every follower alike: one controller for all), with either neighbour-data rule."""
    for topology, n in (({'preset': 'chain', 'n': 3, 'pinned': [1]}, 3), ({'preset': 'ring', 'n': 4}, 4)):
        data = copy.deepcopy(s0_dict)
        data.update(duration=0.3, topology=topology, neighbour_data=neighbour_data,
                    controller={'name': controller, 'params': {'error': 'consensus'} if controller == 'asmc' else {}},
                    metrics={'follower': 1, 'eps': 0.025, 't_w': 0.05, 't_d': 0.1})
        data['plant']['initial_positions'] = [0.1 * (i + 1) for i in range(n)]
        data['plant']['initial_velocities'] = [0.0] * n
        scenarios = [scenario_from_dict({**data, 'seed': seed, 'perturbation': {'mass': m, 'damping': 1.0}})
                     for seed, m in ((0, 1.0), (1, 1.4))]
        for lane, sc in zip(simulate_batch(scenarios), scenarios):
            assert_same_run(lane, simulate(sc))


@pytest.mark.parametrize('controller, params', [
    ('pid', {'u_limit': 0.6, 'i_clamp': 0.3}),  # conditional integration while saturated
    ('pid', {'antiwindup': 'back_calculation', 'u_limit': 0.6, 'error': 'consensus', 'feedforward': True}),
    ('asmc', {'dead_zone': True, 'leakage': 0.5, 'K_max': 1.5, 'K_min': 1.0}),
    ('etasmc', {'delta_s': 0.01, 'min_inter_event': 0.003, 'max_hold': 0.02}),
    ('fixed_time_smc', {'alpha': 0.5, 'beta': 2.0}),  # exponents numpy computes by sqrt and square
    ('ftsmc', {'use_do': True, 'sigma_a': 0.5, 'switch': 'sat', 'gamma': 0.5, 'accel_source': 'estimate'}),
    ('smc', {'switch': 'sign', 'error': 'consensus', 'accel_source': 'estimate'}),
    ('dobc', {'error': 'consensus', 'feedforward': False}),
])
def test_lanes_equal_their_runs_alone_with_other_options(s0_dict, controller, params):
    data = _variants(s0_dict, controller)
    for d in data:
        d['controller'] = {'name': controller, 'params': params}
    scenarios = [scenario_from_dict(d) for d in data]
    for lane, sc in zip(simulate_batch(scenarios), scenarios):
        assert_same_run(lane, simulate(sc))


GAIN_SETS = {  # per controller: lanes with other gains, limits switched on in some lanes only
    'ftsmc': [{}, {'lambda1': 3.0, 'K2': 2.0, 'gamma_a': 10.0}, {'sigma_a': 0.5, 'gamma': 0.5}],
    'smc': [{}, {'K': 2.0, 'lam': 1.6}, {'K': 0.6, 'lam': 0.4}],
    'etasmc': [{}, {'K0': 2.0, 'gamma_K': 1.0, 'lam': 1.2}, {'max_hold': 0.02, 'min_inter_event': 0.003}],
    'pid': [{}, {'Kp': 20.0, 'Ki': 0.0, 'Kd': 6.0}, {'u_limit': 0.6, 'i_clamp': 0.3}],
    'fixed_time_smc': [{}, {'k1': 2.0, 'k2': 0.5, 'lam': 1.6}, {'alpha': 0.7, 'beta': 2.0}],
    'dobc': [{}, {'lam': 1.6, 'k_s': 2.5, 'L': 40.0}, {'L': 5.0}],
    'asmc': [{}, {'K0': 2.0, 'gamma_K': 1.0, 'lam': 1.2}, {'K_max': 1.4, 'leakage': 0.5, 'K_min': 1.0}],
    'nominal': [{}, {'kp': 30.0, 'kd': 8.0}, {'kp': 10.0}],
}


@pytest.mark.parametrize('controller', LANE_CONTROLLERS)
def test_lanes_with_other_gains_equal_their_runs_alone(s0_dict, controller):
    base = _variants(s0_dict, controller)[0]
    scenarios = [scenario_from_dict({**base, 'controller': {'name': controller, 'params': gains}})
                 for gains in GAIN_SETS[controller]]
    scenarios.append(scenario_from_dict({**base, 'name': 'S3', 'seed': 3,
                                         'controller': {'name': controller, 'params': GAIN_SETS[controller][1]},
                                         'nonideal': {'noise_position': 1e-3, 'delay_steps': 5, 'saturation': 1.0}}))
    check_batchable(scenarios)
    for lane, sc in zip(simulate_batch(scenarios), scenarios):
        assert_same_run(lane, simulate(sc))
    with pytest.raises(ConfigError, match=r"'controller' differs"):  # an option is structure
        option = {'ftsmc': {'switch': 'sat'}, 'pid': {'antiwindup': 'none'},
                  'nominal': {'accel_source': 'estimate'}}.get(controller, {'error': 'consensus'})
        check_batchable([scenarios[0], scenario_from_dict({**base, 'controller': {'name': controller, 'params': option}})])


def test_commands_outside_the_input_range_are_held_per_lane_as_alone(s0_dict, monkeypatch):
    """With a valve range of 2 commands are rejected (held) lane by lane, more of them with stiffer gains."""
    from hydro_sync_nodes.core.plants.normalized_cylinder import NormalizedCylinder

    monkeypatch.setattr(NormalizedCylinder, 'input_range', property(lambda self: 2.0))
    base = _variants(s0_dict, 'pid')[0]
    scenarios = [scenario_from_dict({**base, 'controller': {'name': 'pid', 'params': {'Kp': kp}}})
                 for kp in (1.0, 40.0, 80.0)]
    logs = simulate_batch(scenarios)
    for lane, sc in zip(logs, scenarios):
        assert_same_run(lane, simulate(sc))
    faults = [log.metadata.get('faults', '') for log in logs]
    assert len(set(faults)) >= 2 and logs[2].metadata['status'].startswith('degraded: follower 1: ')


@pytest.mark.parametrize('topology', [{'preset': 'all_to_all', 'n': 3, 'pinned': 'all'},
                                      {'preset': 'chain', 'n': 3, 'pinned': 'first'}])
def test_lanes_with_formation_offsets_equal_their_runs_alone(s0_dict, topology):
    variants = _variants(s0_dict, 'ftsmc')[:2]
    for d in variants:
        d.update(topology=topology, offsets=[0.1, [-0.05], 0.2])
    scenarios = [scenario_from_dict(d) for d in variants]
    for lane, sc in zip(simulate_batch(scenarios), scenarios):
        assert_same_run(lane, simulate(sc))
