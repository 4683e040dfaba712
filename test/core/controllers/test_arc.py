"""Observer-based ARC of the 3-DOF hydraulic arm (spec 11)."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.controllers import make_controller, make_params
from hydro_sync_nodes.core.controllers.arc import load_flow, valve_inversion
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.plants import ExcavatorArm, NormalizedCylinder
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

ARM = ExcavatorArm()
P_S = ARM.params.p_s
pressure = st.floats(0.0, P_S)
inner_pressure = st.floats(1e3, P_S - 1e3)  # keeps both orifice drops away from 0 (the guard is tested apart)
three = lambda s: st.tuples(s, s, s).map(np.array)  # noqa: E731


# ----------------------------------------------------------------------------- valve inversion


@settings(max_examples=100, deadline=None)
@given(p1=three(inner_pressure), p2=three(inner_pressure), x=three(st.floats(-0.05, 0.05)),
       u_target=three(st.floats(-9.9, 9.9)))
def test_valve_inversion_then_flow_model_reproduces_commanded_load_flow(p1, p2, x, u_target) -> None:
    v1, v2 = ARM.chamber_volumes(x)
    q_ld = load_flow(ARM, p1, p2, v1, v2, u_target)  # a reachable load-flow command
    u, u_unsat = valve_inversion(ARM, p1, p2, v1, v2, q_ld)
    assert np.array_equal(u, u_unsat)  # unsaturated
    assert np.allclose(load_flow(ARM, p1, p2, v1, v2, u), q_ld, rtol=1e-12, atol=1e-300)  # exact up to rounding
    assert np.all(np.sign(u) == np.sign(q_ld))


@settings(max_examples=100, deadline=None)
@given(p1=three(pressure), p2=three(pressure), q_ld=three(st.floats(-1.0, 1.0)))
def test_valve_inversion_is_saturated_and_finite_for_any_command(p1, p2, q_ld) -> None:
    v1, v2 = ARM.chamber_volumes(np.zeros(3))
    u, _ = valve_inversion(ARM, p1, p2, v1, v2, q_ld, u_limit=10.0)
    assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= 10.0)


def test_valve_inversion_guards_a_zero_denominator() -> None:
    v1, v2 = ARM.chamber_volumes(np.zeros(3))
    # extending with P1 = Ps and P2 = Pr: no pressure drop across either orifice
    u, u_unsat = valve_inversion(ARM, np.full(3, P_S), np.zeros(3), v1, v2, np.full(3, 1e-6))
    assert np.all(np.isfinite(u_unsat)) and np.all(u == 10.0)


# ----------------------------------------------------------------------------- projection


@settings(max_examples=25, deadline=None)
@given(
    samples=st.lists(
        st.tuples(three(st.floats(-1.0, 2.0)), three(st.floats(-20.0, 20.0)), three(pressure), three(pressure),
                  three(st.floats(-1.0, 2.0)), st.floats(1e-5, 1e-2)),
        min_size=1, max_size=12),
    gains=st.floats(1.0, 1e6),
)
def test_projection_keeps_estimates_in_bounds_under_adversarial_inputs(samples, gains) -> None:
    params = make_params('arc', {'Gamma': [gains] * 5, 'Gamma_o': [gains] * 4})
    ctl = make_controller('arc', params, LocalGraph(0, {}, 1.0), ARM)
    lo, hi = np.array(params.theta_min), np.array(params.theta_max)
    for k, (q, qd, p1, p2, qd_ref, dt) in enumerate(samples):
        inp = ControlInput(k * 0.01, dt, AgentState(q, qd, np.full(3, np.nan)), {},
                           LeaderSample(qd_ref, -qd, qd * 10.0), np.concatenate((p1, p2)))
        out = ctl.step(inp)
        assert np.all(np.abs(out.u) <= 10.0)
        assert np.all(ctl.theta_hat >= lo) and np.all(ctl.theta_hat <= hi)
        assert np.all(ctl.theta_o >= lo[:4]) and np.all(ctl.theta_o <= hi[:4])
        th = [out.diagnostics['theta_hat/m_L'], out.diagnostics['theta_hat/beta_e']]
        assert lo[0] <= th[0] <= hi[0] and lo[4] <= th[1] <= hi[4]


# ----------------------------------------------------------------------------- closed loop, spec 11.7


def test_closed_loop_tracks_in_the_milliradian_range(arc_nominal_run) -> None:
    run = arc_nominal_run
    peak = np.abs(run.error).max(axis=0)
    late = np.abs(run.error[run.t >= 2.5]).max(axis=0)
    # prototype (spec 11.7): peaks 3.6, 13.4, 5.2 mrad; <= 0.6 mrad after 4 s
    assert np.all(peak < 0.02)
    assert np.all(late < 2e-3)
    assert np.all(np.abs(run.u) <= 10.0)
    assert run.pressures.min() >= 0.0 and run.pressures.max() <= P_S


def test_payload_estimates_move_towards_the_true_payload(arc_nominal_run) -> None:
    run = arc_nominal_run
    m_hat, m_obs = run.theta_hat[:, 0], run.theta_o_hat[:, 0]
    assert m_hat[0] == 0.0 and m_obs[0] == 0.0
    assert abs(m_hat[-1] - 20.0) < 5.0
    assert abs(m_obs[-1] - 20.0) < 1.0
    assert np.all((run.theta_hat[:, 4] >= 1e8) & (run.theta_hat[:, 4] <= 5e8))


def test_bulk_modulus_adapted_in_pascal_barely_moves(arc_loop) -> None:
    run = arc_loop({'beta_scale': 1.0, 'Gamma': [1.0, 100.0, 20.0, 1.0, 3.0]}, horizon=0.2)
    assert abs(run.theta_hat[-1, 4] - 2e8) < 1.0  # spec 11.1 scaling note: Gamma_55 = 3 on Pa does nothing


def _bound_switches(beta: np.ndarray) -> int:
    side = np.where(beta <= 1e8, -1, np.where(beta >= 5e8, 1, 0))
    side = side[side != 0]
    return int(np.count_nonzero(side[1:] != side[:-1]))


def test_bulk_modulus_estimate_converges_without_chattering_between_its_bounds(arc_nominal_run, arc_loop) -> None:
    beta = arc_nominal_run.theta_hat[:, 4]
    t = arc_nominal_run.t
    assert _bound_switches(beta) == 0 and np.all(beta < 5e8)
    settled = (t >= 1.0) & (t < 2.1)  # before the second time the swing chamber reaches the 0 Pa clamp
    assert np.all(np.abs(beta[settled] / 2.7148e8 - 1.0) < 0.02)
    # the paper's printed Gamma_55 = 3 on the normalized estimate: bang-bang between the bounds
    paper = arc_loop({'Gamma': [1.0, 100.0, 20.0, 1.0, 3.0]}, horizon=0.5)
    assert _bound_switches(paper.theta_hat[:, 4]) > 100


# ----------------------------------------------------------------------------- interface


def test_arc_rejects_missing_pressures_and_other_stages() -> None:
    ctl = make_controller('arc', None, LocalGraph(0, {}, 1.0), ARM)
    x = ARM.initial_state([0.9, 0.5, -0.6], [0.0, 0.0, 0.0])
    inp = ControlInput(0.0, 1e-4, AgentState(x[:3], x[3:6], np.full(3, np.nan)), {},
                       LeaderSample(x[:3], np.zeros(3), np.zeros(3)))
    with pytest.raises(ConfigError, match='pressures'):
        ctl.step(inp)
    with pytest.raises(ConfigError, match='stage'):
        make_controller('arc', None, LocalGraph(0, {}, 1.0), NormalizedCylinder())
    with pytest.raises(ConfigError, match='pinned'):
        make_controller('arc', None, LocalGraph(0, {}, 0.0), ARM)


def test_gain_vectors_are_validated() -> None:
    with pytest.raises(ConfigError, match='Gamma_o.*fifth'):
        make_params('arc', {'Gamma_o': [100, 100, 100, 100, 0]})
    with pytest.raises(ConfigError, match='K2'):
        make_params('arc', {'K2': [310.0, -1.0, 240.0]})
    with pytest.raises(ConfigError, match='theta0'):
        make_params('arc', {'theta0': [60.0, 0.0, 0.0, 0.0, 2e8]})


def test_without_a_reference_the_arm_holds_its_pose_and_adaptation_freezes() -> None:
    ctl = make_controller('arc', None, LocalGraph(0, {}, 1.0), ARM)
    x = ARM.initial_state([0.9, 0.5, -0.6], [0.0, 0.0, 0.0])
    theta0 = ctl.theta_hat.copy()
    out = ctl.step(ControlInput(0.0, 1e-4, AgentState(x[:3], x[3:6], np.full(3, np.nan)), {}, None, x[6:]))
    assert np.all(np.isfinite(out.u))
    assert np.array_equal(ctl.theta_hat, theta0)
    assert all(out.diagnostics[f'z1/{j}'] == 0.0 for j in ARM.joint_names)
