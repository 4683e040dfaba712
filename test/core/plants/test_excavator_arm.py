"""3-DOF hydraulic arm (spec 8-10): rigid-body structure, cylinder kinematics, hydraulics."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.integrators import integrate
from hydro_sync_nodes.core.plants import ExcavatorArm, ExcavatorArmParams

ARM = ExcavatorArm()
Q_C = np.array([0.9, 0.5, -0.6])

poses = st.tuples(st.floats(-np.pi, np.pi), st.floats(-1.5, 1.5), st.floats(-2.5, 0.5)).map(np.array)
near_centre = st.tuples(*(st.floats(-0.3, 0.3) for _ in range(3))).map(lambda dq: Q_C + np.array(dq))
rates = st.tuples(*(st.floats(-2.0, 2.0) for _ in range(3))).map(np.array)
payloads = st.floats(0.0, 50.0)


def potential_energy(p: ExcavatorArmParams, q: np.ndarray, m_l: float) -> float:
    """``U = g [(m2/2 + m3 + mL) l2 sin q2 + (m3/2 + mL) l3 sin(q2 + q3)]``."""
    _, m2, m3 = p.link_masses
    _, l2, l3 = p.lengths
    return p.g * ((m2 / 2 + m3 + m_l) * l2 * np.sin(q[1]) + (m3 / 2 + m_l) * l3 * np.sin(q[1] + q[2]))


def mass_matrix(q: np.ndarray, m_l: float) -> np.ndarray:
    return ARM.rigid_body(q, np.zeros(3), m_l)[0]


@settings(max_examples=60, deadline=None)
@given(q=poses, m_l=payloads)
def test_mass_matrix_is_symmetric_positive_definite(q: np.ndarray, m_l: float) -> None:
    m = mass_matrix(q, m_l)
    assert np.array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0.0


@settings(max_examples=60, deadline=None)
@given(q=poses, qd=rates, m_l=payloads)
def test_mass_matrix_rate_minus_twice_coriolis_is_skew_symmetric(
    q: np.ndarray, qd: np.ndarray, m_l: float
) -> None:
    h = 1e-6
    m_dot = (mass_matrix(q + h * qd, m_l) - mass_matrix(q - h * qd, m_l)) / (2.0 * h)
    n = m_dot - 2.0 * ARM.rigid_body(q, qd, m_l)[1]
    assert np.allclose(n + n.T, 0.0, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(q=poses, qd=rates, m_l=payloads)
def test_coriolis_matrix_reproduces_christoffel_symbols_of_the_mass_matrix(
    q: np.ndarray, qd: np.ndarray, m_l: float
) -> None:
    h = 1e-6
    dm = [(mass_matrix(q + h * e, m_l) - mass_matrix(q - h * e, m_l)) / (2.0 * h) for e in np.eye(3)]
    expected = np.array(
        [sum((dm[i][k, j] - 0.5 * dm[k][i, j]) * qd[i] * qd[j] for i in range(3) for j in range(3)) for k in range(3)]
    )
    assert np.allclose(ARM.rigid_body(q, qd, m_l)[1] @ qd, expected, atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(q=poses, m_l=payloads)
def test_gravity_is_the_gradient_of_the_potential_energy(q: np.ndarray, m_l: float) -> None:
    h = 1e-6
    grad = [
        (potential_energy(ARM.params, q + h * e, m_l) - potential_energy(ARM.params, q - h * e, m_l)) / (2 * h)
        for e in np.eye(3)
    ]
    assert np.allclose(ARM.rigid_body(q, np.zeros(3), m_l)[2], grad, atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(q=poses, qd=rates, m_l=payloads)
def test_payload_split_reproduces_rigid_body_at_any_payload(q: np.ndarray, qd: np.ndarray, m_l: float) -> None:
    mc, cc, gc, ml, cl, gl = ARM.rigid_body_split(q, qd)
    m, c, g = ARM.rigid_body(q, qd, m_l)
    assert np.allclose(mc + ml * m_l, m, rtol=1e-12, atol=1e-10)
    assert np.allclose(cc + cl * m_l, c, rtol=1e-12, atol=1e-10)
    assert np.allclose(gc + gl * m_l, g, rtol=1e-12, atol=1e-10)


def test_rigid_body_defaults_to_the_configured_payload() -> None:
    q, qd = Q_C, np.array([0.3, -0.2, 0.5])
    for a, b in zip(ARM.rigid_body(q, qd), ARM.rigid_body(q, qd, 20.0)):
        assert np.array_equal(a, b)


@settings(max_examples=40, deadline=None)
@given(q=near_centre)
def test_cylinder_jacobian_matches_finite_difference_of_displacement(q: np.ndarray) -> None:
    h = 1e-6
    _, jac = ARM.cylinder_kinematics(q)
    fd = [
        (ARM.cylinder_kinematics(q + h * e)[0][j] - ARM.cylinder_kinematics(q - h * e)[0][j]) / (2 * h)
        for j, e in enumerate(np.eye(3))
    ]
    assert np.allclose(jac, fd, atol=1e-8)


def test_cylinders_are_centred_at_the_centre_pose_with_the_spec_moment_arms() -> None:
    x, jac = ARM.cylinder_kinematics(Q_C)
    assert np.allclose(x, 0.0, atol=1e-15)
    assert np.allclose(jac, [0.111, 0.203, 0.134], atol=1e-3)  # spec 9 table
    stroke = ARM.cylinder_kinematics(Q_C + 0.25)[0] - ARM.cylinder_kinematics(Q_C - 0.25)[0]
    assert np.allclose(stroke / 2, [0.028, 0.051, 0.034], atol=1.5e-3)
    v1, v2 = ARM.chamber_volumes(x)
    assert np.array_equal(v1, ARM.params.vh1) and np.array_equal(v2, ARM.params.vh2)


@settings(max_examples=40, deadline=None)
@given(q=near_centre, qd=rates, pressures=st.lists(st.floats(0.0, 6.9e6), min_size=6, max_size=6),
       u=st.lists(st.floats(-12.0, 12.0), min_size=3, max_size=3),
       d=st.lists(st.floats(-100.0, 100.0), min_size=3, max_size=3))
def test_derivatives_match_the_matrix_form_of_spec_8_and_10(
    q: np.ndarray, qd: np.ndarray, pressures: list[float], u: list[float], d: list[float]
) -> None:
    arm = ExcavatorArm(ExcavatorArmParams(damping=[5.0, 8.0, 3.0], coulomb=[20.0, 30.0, 10.0]))
    p = arm.params
    p1, p2, u, d = np.array(pressures[:3]), np.array(pressures[3:]), np.array(u), np.array(d)
    dx = arm.derivatives(0.0, np.concatenate((q, qd, p1, p2)), u, d)
    m, c, g = arm.rigid_body(q, qd)
    xc, jac = arm.cylinder_kinematics(q)
    torque = jac * (p.a1 * p1 - p.a2 * p2) - arm.friction(qd) + d
    q1, q2 = arm.orifice_flows(p1, p2, u)
    v1, v2 = arm.chamber_volumes(xc)
    assert np.array_equal(dx[:3], qd)
    assert np.allclose(dx[3:6], np.linalg.solve(m, torque - c @ qd - g), rtol=1e-9, atol=1e-9)
    assert np.allclose(dx[6:9], p.beta_e * (q1 - p.a1 * jac * qd) / v1, rtol=1e-9, atol=1e-3)
    assert np.allclose(dx[9:12], p.beta_e * (p.a2 * jac * qd - q2) / v2, rtol=1e-9, atol=1e-3)


def test_orifice_flows_follow_the_critically_centred_valve_model() -> None:
    p = ARM.params
    p1, p2 = np.array([1e6, 2e6, 3e6]), np.array([4e6, 5e6, 6e6])
    q1, q2 = ARM.orifice_flows(p1, p2, np.array([2.0, -3.0, 20.0]))
    assert q1 == pytest.approx(p.kq1 * np.sqrt([p.p_s - 1e6, 2e6 - p.p_r, p.p_s - 3e6]) * [2.0, -3.0, 10.0])
    assert q2 == pytest.approx(p.kq2 * np.sqrt([4e6 - p.p_r, p.p_s - 5e6, 6e6 - p.p_r]) * [2.0, -3.0, 10.0])
    q1_raw, _ = ARM.orifice_flows(p1, p2, np.array([2.0, -3.0, 20.0]), saturate=False)
    assert q1_raw[2] == pytest.approx(2.0 * q1[2])
    # no flow across a zero pressure drop, never a NaN from a negative one
    q1, q2 = ARM.orifice_flows(np.full(3, 8e6), np.full(3, -1.0), np.ones(3))
    assert np.array_equal(q1, np.zeros(3)) and np.array_equal(q2, np.zeros(3))


@settings(max_examples=8, deadline=None)
@given(commands=st.lists(st.lists(st.floats(-12.0, 12.0), min_size=3, max_size=3), min_size=4, max_size=4))
def test_pressures_stay_within_tank_and_supply_under_random_valve_commands(commands: list[list[float]]) -> None:
    p = ARM.params
    x = ARM.initial_state(Q_C, np.zeros(3))
    dt = 1e-3
    for k in range(200):
        x = integrate(ARM, k * dt, x, np.array(commands[k // 50]), np.zeros(3), dt, 'rk4', 5)
        assert np.all(np.isfinite(x))
        assert np.all(x[6:] >= p.p_r) and np.all(x[6:] <= p.p_s)


@settings(max_examples=30, deadline=None)
@given(q=near_centre, qd=rates)
def test_initial_state_balances_the_load_with_zero_acceleration(q: np.ndarray, qd: np.ndarray) -> None:
    arm = ExcavatorArm(ExcavatorArmParams(damping=[5.0, 8.0, 3.0]))
    x0 = arm.initial_state(q, qd)
    dx = arm.derivatives(0.0, x0, np.zeros(3), np.zeros(3))
    assert np.allclose(dx[3:6], 0.0, atol=1e-9)


@pytest.mark.parametrize('sign', [1.0, -1.0])
def test_initial_pressures_hold_steady_flow_for_the_matching_command(sign: float) -> None:
    p = ARM.params
    qd = sign * np.array([0.25 * np.pi, 0.25 * np.pi, 0.25 * np.pi])  # spec 10.1 trajectory rate at t = 0
    x0 = ARM.initial_state(Q_C, qd)
    p1, p2 = x0[6:9], x0[9:]
    assert np.all(p1 > p.p_r) and np.all(p1 < p.p_s)
    _, jac = ARM.cylinder_kinematics(Q_C)
    drop = p.p_s - p1 if sign > 0 else p1 - p.p_r
    u = p.a1 * jac * qd / (p.kq1 * np.sqrt(drop))
    dx = ARM.derivatives(0.0, x0, u, np.zeros(3))
    assert np.allclose(dx[3:6], 0.0, atol=1e-9)
    assert np.allclose(dx[6:], 0.0, atol=1e-2)  # Pa/s against MPa pressures
    if sign > 0:  # exactly the spec 10.1 formula
        rho2 = (p.a2 * p.kq1 / (p.a1 * p.kq2)) ** 2
        _, c, g = ARM.rigid_body(Q_C, qd)
        load = (c @ qd + g) / jac
        assert np.allclose(p1, (load + p.a2 * (p.p_r + rho2 * p.p_s)) / (p.a1 + p.a2 * rho2))
        assert np.allclose(p2, p.p_r + rho2 * (p.p_s - p1))


def test_project_clamps_only_the_pressures() -> None:
    p = ARM.params
    x = ARM.initial_state(Q_C, np.zeros(3))
    assert ARM.project(x) is x
    bad = x.copy()
    bad[6], bad[11], bad[0] = -10.0, 1e8, 7.0
    out = ARM.project(bad)
    assert out[6] == p.p_r and out[11] == p.p_s and out[0] == 7.0
    assert bad[6] == -10.0  # input untouched


def test_internals_are_pressures_and_cylinder_positions() -> None:
    x = ARM.initial_state(Q_C + 0.1, np.zeros(3))
    values = dict(zip(ARM.internal_names, ARM.internals(x, np.zeros(3))))
    assert values['p1/swing'] == x[6] and values['p2/stick'] == x[11]
    assert values['x/boom'] == pytest.approx(ARM.cylinder_kinematics(x[:3])[0][1])


def test_chamber_volumes_are_floored_at_the_dead_volume() -> None:
    v1, v2 = ARM.chamber_volumes(np.array([-1.0, 0.0, 1.0]))
    assert v1[0] == pytest.approx(0.01 * ARM.params.vh1[0])
    assert v2[2] == pytest.approx(0.01 * ARM.params.vh2[2])


def test_perturbed_scales_link_masses_payload_and_friction() -> None:
    base = ExcavatorArm(ExcavatorArmParams(damping=[1.0, 2.0, 3.0], coulomb=[10.0, 0.0, 5.0]))
    arm = base.perturbed(mass=1.3, damping=0.7)
    assert np.allclose(arm.params.link_masses, 1.3 * np.array([22.98, 24.94, 19.68]))
    assert arm.params.payload == pytest.approx(26.0)
    assert np.allclose(arm.params.damping, [0.7, 1.4, 2.1])
    assert np.allclose(arm.params.coulomb, [7.0, 0.0, 3.5])
    assert np.array_equal(arm.params.lengths, base.params.lengths)


def test_dead_centre_mounting_is_rejected() -> None:
    with pytest.raises(ConfigError, match='q_centre'):
        ExcavatorArmParams(q_centre=[0.9, 0.5, -np.pi / 2 - 0.6])
