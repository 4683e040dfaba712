"""Liu two-link arm (spec 2.2): Euler-Lagrange structure and energy balance."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.integrators import integrate
from hydro_sync_nodes.core.plants import Plant, TwoLinkArm, TwoLinkArmParams

angles = st.floats(-np.pi, np.pi)
rates = st.floats(-3.0, 3.0)
pair = st.tuples(angles, angles).map(np.array)
rate_pair = st.tuples(rates, rates).map(np.array)
scale = st.floats(0.5, 2.0)


def fd_mass_matrix_rate(arm: TwoLinkArm, q: np.ndarray, qd: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """dM/dt along qd by central difference."""
    return (arm.mass_matrix(q + h * qd) - arm.mass_matrix(q - h * qd)) / (2.0 * h)


def christoffel_coriolis(mass_matrix, q: np.ndarray, qd: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """``c_k = sum_ij (dM_kj/dq_i - 0.5 dM_ij/dq_k) qd_i qd_j`` from finite differences of M."""
    n = q.size
    dm = np.empty((n, n, n))  # dm[i] = dM/dq_i
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        dm[i] = (mass_matrix(q + e) - mass_matrix(q - e)) / (2.0 * h)
    c = np.zeros(n)
    for k in range(n):
        for i in range(n):
            for j in range(n):
                c[k] += (dm[i][k, j] - 0.5 * dm[k][i, j]) * qd[i] * qd[j]
    return c


@settings(max_examples=60, deadline=None)
@given(q=pair, k=scale)
def test_mass_matrix_is_symmetric_positive_definite(q: np.ndarray, k: float) -> None:
    arm = TwoLinkArm().perturbed(mass=k)
    m = arm.mass_matrix(q)
    assert np.array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0.0


@settings(max_examples=60, deadline=None)
@given(q=pair, qd=rate_pair)
def test_mass_matrix_rate_minus_twice_coriolis_is_skew_symmetric(q: np.ndarray, qd: np.ndarray) -> None:
    arm = TwoLinkArm()
    n = fd_mass_matrix_rate(arm, q, qd) - 2.0 * arm.coriolis_matrix(q, qd)
    assert np.allclose(n + n.T, 0.0, atol=1e-7)


@settings(max_examples=40, deadline=None)
@given(q=pair, qd=rate_pair)
def test_coriolis_matrix_reproduces_christoffel_symbols_of_the_mass_matrix(q: np.ndarray, qd: np.ndarray) -> None:
    arm = TwoLinkArm()
    expected = christoffel_coriolis(arm.mass_matrix, q, qd)
    assert np.allclose(arm.coriolis_matrix(q, qd) @ qd, expected, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(q=pair)
def test_gravity_is_the_gradient_of_the_potential_energy(q: np.ndarray) -> None:
    arm = TwoLinkArm()
    h = 1e-6
    grad = [
        (arm.potential_energy(q + h * e) - arm.potential_energy(q - h * e)) / (2.0 * h) for e in np.eye(2)
    ]
    assert np.allclose(arm.gravity(q), grad, atol=1e-6)


@settings(max_examples=40, deadline=None)
@given(q=pair, qd=rate_pair, tau=rate_pair, d=rate_pair)
def test_derivatives_solve_the_euler_lagrange_equation(
    q: np.ndarray, qd: np.ndarray, tau: np.ndarray, d: np.ndarray
) -> None:
    arm = TwoLinkArm(TwoLinkArmParams(damping=[0.3, 0.7]))
    dx = arm.derivatives(0.0, np.concatenate((q, qd)), 10.0 * tau, d)
    rhs = 10.0 * tau + d - arm.coriolis_matrix(q, qd) @ qd - arm.gravity(q) - np.array([0.3, 0.7]) * qd
    assert np.allclose(dx[:2], qd)
    assert np.allclose(dx[2:], np.linalg.solve(arm.mass_matrix(q), rhs), rtol=1e-10, atol=1e-10)


def total_energy(arm: TwoLinkArm, x: np.ndarray) -> float:
    return arm.kinetic_energy(x[:2], x[2:]) + arm.potential_energy(x[:2])


def test_energy_change_equals_work_of_constant_torque_and_disturbance() -> None:
    arm = TwoLinkArm()
    tau = np.array([12.0, -4.0])
    d = np.array([2.0, 1.0])  # spec 2.4 disturbance level
    x = arm.initial_state(np.radians([-85.0, 3.0]), [0.5, -0.3])
    e0, q0 = total_energy(arm, x), x[:2].copy()
    dt = 1e-3
    for k in range(2000):
        x = integrate(arm, k * dt, x, tau, d, dt, 'rk4')
    work = float((tau + d) @ (x[:2] - q0))
    assert abs(work) > 1.0  # the check is not vacuous
    assert total_energy(arm, x) - e0 == pytest.approx(work, rel=1e-7, abs=1e-7)


class GravityCompensated(Plant):
    """The arm in closed loop with ``tau = G(q)`` evaluated inside the derivative (exact)."""

    def __init__(self, arm: TwoLinkArm) -> None:
        self.arm = arm
        self.joint_names = arm.joint_names
        self.state_names = arm.state_names
        self.input_names = arm.input_names
        self.internal_names = ()

    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        return self.arm.derivatives(t, x, self.arm.gravity(x[:2]), d)


def test_kinetic_energy_is_conserved_under_exact_gravity_compensation() -> None:
    arm = TwoLinkArm()
    plant = GravityCompensated(arm)
    x = arm.initial_state([-1.2, 0.4], [1.5, -2.0])
    ke0 = arm.kinetic_energy(x[:2], x[2:])
    dt = 1e-3
    for k in range(2000):
        x = integrate(plant, k * dt, x, np.zeros(2), np.zeros(2), dt, 'rk4')
    assert np.linalg.norm(x[:2] - [-1.2, 0.4]) > 0.5  # the arm really moved
    assert arm.kinetic_energy(x[:2], x[2:]) == pytest.approx(ke0, rel=1e-8)


def test_viscous_joint_damping_dissipates_energy() -> None:
    arm = TwoLinkArm(TwoLinkArmParams(damping=[0.5, 0.5]))
    x = arm.initial_state([-0.5, 0.5], [0.0, 0.0])
    energies = [total_energy(arm, x)]
    dt = 1e-3
    for k in range(1000):
        x = integrate(arm, k * dt, x, np.zeros(2), np.zeros(2), dt, 'rk4')
        energies.append(total_energy(arm, x))
    assert np.all(np.diff(energies) <= 1e-12)
    assert energies[-1] < energies[0] - 0.1


def test_perturbed_scales_all_inertial_parameters_and_the_damping() -> None:
    arm = TwoLinkArm(TwoLinkArmParams(damping=[1.0, 2.0])).perturbed(mass=1.3, damping=0.7)
    assert np.allclose(arm.params.p, 1.3 * np.array([2.90, 0.76, 0.87, 3.04, 0.87]))
    assert np.allclose(arm.params.damping, [0.7, 1.4])
    assert arm.params.g == 9.8
