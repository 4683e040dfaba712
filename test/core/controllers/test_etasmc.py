"""ETASMC (spec 4.2): event trigger, zero-order hold, gain update at events; delta_s = 0 is ASMC."""
from __future__ import annotations

import numpy as np
import pytest

from hydro_sync_nodes.core.controllers import make_controller
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.plants import NormalizedCylinder
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

STEP = lambda t: 0.8 if t >= 1.0 else 0.0  # noqa: E731


@pytest.mark.parametrize('options', [{}, {'dead_zone': True, 'leakage': 0.5, 'K_max': 3.0}, {'error': 'consensus'}])
def test_etasmc_with_zero_threshold_equals_asmc_bit_for_bit(position_loop, options) -> None:
    asmc = position_loop('asmc', options, horizon=3.0, disturbance=STEP, keep_diagnostics=True)
    eta = position_loop('etasmc', {**options, 'delta_s': 0.0}, horizon=3.0, disturbance=STEP, keep_diagnostics=True)
    assert np.array_equal(asmc.u, eta.u)
    assert np.array_equal(asmc.error, eta.error)
    for row_a, row_e in zip(asmc.diagnostics, eta.diagnostics):
        for da, de in zip(row_a, row_e):
            assert all(de[key] == value for key, value in da.items())
            assert de['event'] == 1.0
    assert eta.diagnostics[-1][0]['events'] == 3000.0


def test_default_threshold_fires_fewer_events_and_holds_the_command(position_loop) -> None:
    run = position_loop('etasmc', None, horizon=3.0, disturbance=STEP, keep_diagnostics=True)
    flags = np.array([row[0]['event'] for row in run.diagnostics])
    counts = np.array([row[0]['events'] for row in run.diagnostics])
    assert flags[0] == 1.0
    assert np.array_equal(np.cumsum(flags), counts)
    assert 10 < counts[-1] < 0.5 * len(flags)
    held = flags[1:] == 0.0
    assert np.all(run.u[1:, 0][held] == run.u[:-1, 0][held])
    # the gain only changes at events
    k_hat = np.array([row[0]['K_hat/cylinder'] for row in run.diagnostics])
    changed = np.nonzero(np.diff(k_hat))[0] + 1  # steps whose K_hat differs from the previous step
    assert np.all(flags[changed - 1] == 1.0)


def _single_follower(params: dict) -> tuple:
    ctl = make_controller('etasmc', params, LocalGraph(0, {}, 1.0), NormalizedCylinder())
    leader = LeaderSample(np.zeros(1), np.zeros(1), np.zeros(1))

    def step(t: float, x: float, v: float, dt: float = 1e-3):
        return ctl.step(ControlInput(t, dt, AgentState(np.array([x]), np.array([v]), np.full(1, np.nan)), {}, leader))

    return ctl, step


def test_min_inter_event_time_spaces_events() -> None:
    _, step = _single_follower({'delta_s': 0.0, 'min_inter_event': 0.005})
    flags = [step(k * 1e-3, 0.1 * np.sin(k), 0.0).diagnostics['event'] for k in range(50)]
    fired = np.nonzero(flags)[0]
    assert np.all(np.diff(fired) == 5)


def test_max_hold_forces_an_event_when_s_does_not_move() -> None:
    _, step = _single_follower({'delta_s': 1.0, 'max_hold': 0.01})
    flags = [step(k * 1e-3, 0.05, 0.0).diagnostics['event'] for k in range(45)]
    assert np.nonzero(flags)[0].tolist() == [0, 10, 20, 30, 40]


def test_gain_update_uses_the_time_held_since_the_previous_event() -> None:
    ctl, step = _single_follower({'delta_s': 1.0, 'max_hold': 0.01, 'gamma_K': 2.0, 'leakage': 0.0})
    for k in range(11):
        step(k * 1e-3, 0.05, 0.0)  # s = 0.8 * 0.05 = 0.04 throughout
    # events at k = 0 (held time 1 ms) and k = 10 (held time 10 ms)
    assert ctl.K_hat[0] == pytest.approx(1.2 + 2.0 * 0.04 * (0.001 + 0.010), rel=1e-12)


def test_invalid_trigger_parameters_are_rejected() -> None:
    from hydro_sync_nodes.core.controllers import make_params

    with pytest.raises(ConfigError, match='delta_s'):
        make_params('etasmc', {'delta_s': -0.1})
    with pytest.raises(ConfigError, match='max_hold'):
        make_params('etasmc', {'max_hold': 0.001, 'min_inter_event': 0.01})
