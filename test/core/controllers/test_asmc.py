"""ASMC (spec 4.5): adaptive switching gain with boundary layer, dead zone, leakage and bounds."""
from __future__ import annotations

import numpy as np
import pytest

from hydro_sync_nodes.core.controllers import make_controller
from hydro_sync_nodes.core.plants import NormalizedCylinder
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

DT = 1e-3
LEADER = LeaderSample(np.zeros(1), np.zeros(1), np.zeros(1))


def drive(params: dict, x_values) -> tuple[object, list]:
    ctl = make_controller('asmc', params, LocalGraph(0, {}, 1.0), NormalizedCylinder())
    outs = []
    for k, x in enumerate(x_values):
        outs.append(ctl.step(ControlInput(k * DT, DT, AgentState(np.array([x]), np.zeros(1), np.full(1, np.nan)),
                                          {}, LEADER)))
    return ctl, outs


def test_gain_integrates_gamma_times_abs_s() -> None:
    ctl, outs = drive({'leakage': 0.0}, [0.5] * 100)  # s = 0.8 * 0.5 = 0.4
    assert ctl.K_hat[0] == pytest.approx(1.2 + 2.0 * 0.4 * 100 * DT, rel=1e-12)
    # the command uses the gain before its update and the boundary layer saturates at |s| > phi
    assert outs[0].u[0] == pytest.approx(-1.2 - 0.5 * 0.0 + 0.0)


def test_dead_zone_stops_adaptation_inside_the_boundary_layer() -> None:
    ctl, _ = drive({'dead_zone': True, 'leakage': 0.0}, [0.05] * 100)  # |s| = 0.04 < phi = 0.05
    assert ctl.K_hat[0] == 1.2
    ctl, _ = drive({'dead_zone': True}, [0.1] * 100)  # |s| = 0.08 > phi
    assert ctl.K_hat[0] > 1.2


def test_leakage_pulls_the_gain_back_to_its_initial_value() -> None:
    ctl, _ = drive({'leakage': 5.0}, [1.0] * 2000 + [0.0] * 3000)
    assert ctl.K_hat[0] == pytest.approx(1.2, abs=1e-4)


def test_upper_bound_caps_the_gain() -> None:
    ctl, outs = drive({'K_max': 1.5}, [2.0] * 2000)
    assert ctl.K_hat[0] == 1.5
    assert max(o.diagnostics['K_hat/cylinder'] for o in outs) == 1.5


def test_adaptive_gain_keeps_sliding_where_the_initial_gain_is_too_small(position_loop) -> None:
    step = lambda t: 2.0 if t >= 2.0 else 0.0  # noqa: E731 - exceeds K0 = 1.2
    adaptive = position_loop('asmc', {'leakage': 0.0}, horizon=8.0, disturbance=step, keep_diagnostics=True)
    frozen = position_loop('asmc', {'gamma_K': 0.0}, horizon=8.0, disturbance=step)
    late = adaptive.t >= 7.0
    assert np.abs(adaptive.error[late]).max() < 0.1
    assert np.abs(frozen.error[late]).max() > 0.5
    k_hat = np.array([row[0]['K_hat/cylinder'] for row in adaptive.diagnostics])
    assert np.all(np.diff(k_hat) >= 0.0) and k_hat[-1] > 2.0
