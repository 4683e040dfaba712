"""Fixed-time reaching SMC (spec 4.4) and its settling bound."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hydro_sync_nodes.core.controllers import make_controller, make_params
from hydro_sync_nodes.core.controllers.fixed_time_smc import fixed_time_bound
from hydro_sync_nodes.core.plants import NormalizedCylinder
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph


def test_bound_follows_polyakov_formula() -> None:
    p = make_params('fixed_time_smc', {})
    assert fixed_time_bound(p) == pytest.approx(1.0 / (3.0 * 0.5) + 1.0 / (3.0 * 0.5))
    assert fixed_time_bound(p, input_scale=2.0) == pytest.approx(fixed_time_bound(p) / 2.0)
    ctl = make_controller('fixed_time_smc', p, LocalGraph(0, {}, 1.0), NormalizedCylinder())
    assert ctl.reaching_time_bound() == pytest.approx(4.0 / 3.0)


@pytest.mark.parametrize('x0', [0.05, 1.0, 20.0, -300.0])
def test_surface_is_reached_within_the_fixed_time_bound_from_any_start(x0: float) -> None:
    ctl = make_controller('fixed_time_smc', None, LocalGraph(0, {}, 1.0), NormalizedCylinder())
    bound = ctl.reaching_time_bound()
    dt = 1e-4
    x, v = x0, 0.0
    leader = LeaderSample(np.zeros(1), np.zeros(1), np.zeros(1))
    s = math.inf
    for k in range(int(round(bound / dt))):
        out = ctl.step(ControlInput(k * dt, dt, AgentState(np.array([x]), np.array([v]), np.full(1, np.nan)), {},
                                    leader))
        s = out.diagnostics['s/cylinder']
        v += dt * (-0.5 * v + out.u[0])
        x += dt * v
    assert abs(s) < 1e-3 * max(1.0, abs(0.8 * x0))
