"""PID baseline (spec 4.3): the three anti-windup strategies, clamps and the tracking time constant."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.controllers import make_controller, make_params
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.plants import NormalizedCylinder
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

DT = 1e-3
LEADER = LeaderSample(np.zeros(1), np.zeros(1), np.zeros(1))


def make(params: dict):
    return make_controller('pid', params, LocalGraph(0, {}, 1.0), NormalizedCylinder())


def step(ctl, x: float, v: float = 0.0, t: float = 0.0):
    return ctl.step(ControlInput(t, DT, AgentState(np.array([x]), np.array([v]), np.full(1, np.nan)), {}, LEADER))


def saturate_then_reverse(strategy: str) -> tuple[np.ndarray, object]:
    """2 s of a large error that saturates the output, then the error changes sign."""
    ctl = make({'antiwindup': strategy, 'u_limit': 2.0, 'Kd': 0.0})
    u = [float(step(ctl, -1.0, t=k * DT).u[0]) for k in range(2000)]  # x below the reference: push up
    u += [float(step(ctl, 0.02, t=(2000 + k) * DT).u[0]) for k in range(3000)]  # now slightly above
    return np.array(u), ctl


def first_unsaturated(u: np.ndarray, start: int) -> float:
    idx = np.nonzero(np.abs(u[start:]) < 2.0 - 1e-12)[0]
    return math.inf if idx.size == 0 else idx[0] * DT


def test_back_calculation_unwinds_after_saturation() -> None:
    u_none, ctl_none = saturate_then_reverse('none')
    u_back, ctl_back = saturate_then_reverse('back_calculation')
    assert np.all(u_none[:2000] == 2.0) and np.all(u_back[:2000] == 2.0)
    # without anti-windup the integral wound up to about Ki * 1 * 2 s = 20 and keeps the valve saturated
    assert ctl_none.i_term[0] > 10.0
    assert first_unsaturated(u_none, 2000) > 1.0
    # back-calculation held the integral near the limit, so the output leaves saturation at once
    assert abs(ctl_back.i_term[0]) < 2.0
    assert first_unsaturated(u_back, 2000) < 0.01


def test_conditional_integration_freezes_the_integral_while_pushing_into_saturation() -> None:
    u_cond, ctl = saturate_then_reverse('conditional_integration')
    assert first_unsaturated(u_cond, 2000) < 0.01
    ctl.reset()
    for k in range(500):
        step(ctl, -1.0, t=k * DT)
    assert ctl.i_term[0] == 0.0  # Kp * 1 = 40 > u_limit from the first step: never integrated


def test_integral_clamp_bounds_the_integral_term() -> None:
    ctl = make({'antiwindup': 'none', 'i_clamp': 0.5})
    for k in range(3000):
        step(ctl, -1.0, t=k * DT)
    assert ctl.i_term[0] == 0.5


def test_default_tracking_time_constant_follows_the_gains() -> None:
    assert make_params('pid', {}).tracking_time() == pytest.approx(math.sqrt(12.0 / 10.0))
    assert make_params('pid', {'Kd': 0.0}).tracking_time() == pytest.approx(40.0 / 10.0)
    assert make_params('pid', {'tracking_time_constant': 0.3}).tracking_time() == 0.3
    assert math.isinf(make_params('pid', {'Ki': 0.0}).tracking_time())


def test_without_saturation_all_strategies_coincide(position_loop) -> None:
    runs = [position_loop('pid', {'antiwindup': s}, horizon=2.0) for s in ('none', 'back_calculation',
                                                                          'conditional_integration')]
    assert np.array_equal(runs[0].u, runs[1].u)
    assert np.array_equal(runs[0].u, runs[2].u)


def test_first_step_is_the_pd_law_and_the_integral_follows() -> None:
    ctl = make({})
    out = step(ctl, 0.1, v=0.2)
    assert out.u[0] == pytest.approx(-(40.0 * 0.1 + 12.0 * 0.2))
    assert ctl.i_term[0] == pytest.approx(-10.0 * 0.1 * DT)


@settings(max_examples=60, deadline=None)
@given(errors=st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=60),
       strategy=st.sampled_from(['none', 'back_calculation', 'conditional_integration']),
       limit=st.floats(0.1, 10.0))
def test_saturated_output_stays_in_bounds(errors, strategy, limit) -> None:
    ctl = make({'antiwindup': strategy, 'u_limit': limit, 'feedforward': True})
    for k, e in enumerate(errors):
        u = step(ctl, e, v=-e, t=k * DT).u[0]
        assert -limit <= u <= limit


def test_invalid_gains_are_rejected_with_the_parameter_named() -> None:
    with pytest.raises(ConfigError, match='Kp'):
        make_params('pid', {'Kp': -1.0})
    with pytest.raises(ConfigError, match='antiwindup'):
        make_params('pid', {'antiwindup': 'clamp'})
    with pytest.raises(ConfigError, match='u_limit'):
        make_params('pid', {'u_limit': float('nan')})


@pytest.mark.parametrize('strategy', ['none', 'conditional_integration'])
def test_a_pure_integral_law_builds_and_integrates(strategy) -> None:
    """Kp = Kd = 0 gives a zero tracking time, which only back-calculation would use (and refuses)."""
    ctl = make({'Kp': 0.0, 'Kd': 0.0, 'Ki': 10.0, 'antiwindup': strategy})
    step(ctl, 0.1)
    out = step(ctl, 0.1)
    assert out.u[0] == pytest.approx(-10.0 * 0.1 * DT)


def test_antiwindup_acts_at_the_actuator_saturation_when_u_limit_is_zero():
    from hydro_sync_nodes.core.controllers import make_controller
    from hydro_sync_nodes.core.nonideal import Actuator, ActuatorSpec
    from hydro_sync_nodes.core.plants import NormalizedCylinder
    from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

    local, plant = LocalGraph(0, {}, 1.0), NormalizedCylinder()
    leader = LeaderSample(np.zeros(1), np.zeros(1), np.zeros(1))

    def integral(actuator):
        ctl = make_controller('pid', {'antiwindup': 'conditional_integration'}, local, plant, actuator)
        for k in range(200):  # a large error: |u| far above 1, the integral pushes further into saturation
            ctl.step(ControlInput(k * 1e-3, 1e-3, AgentState(np.array([-1.0]), np.zeros(1), np.zeros(0)), {}, leader))
        return ctl.i_term[0]

    assert integral(Actuator(ActuatorSpec(saturation=1.0), 1)) == 0.0  # held from the first saturated step
    assert integral(Actuator(ActuatorSpec(), 1)) == pytest.approx(10.0 * 1.0 * 200 * 1e-3)  # unbounded: integrates
    assert integral(None) == integral(Actuator(ActuatorSpec(), 1))
