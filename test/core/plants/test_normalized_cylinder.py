"""Normalized position-stage cylinder (spec 3.2) against its exact linear solution."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.integrators import integrate
from hydro_sync_nodes.core.plants import NormalizedCylinder, NormalizedCylinderParams
from hydro_sync_nodes.core.types import PositionModel


def exact_solution(
    m: float, c: float, gain: float, u: float, d: float, x0: float, v0: float, t: float
) -> tuple[float, float]:
    """Closed-form ``(x, v)`` of ``m dv/dt = -c v + gain u + d`` with ``c > 0``."""
    tau = m / c
    v_inf = (gain * u + d) / c
    decay = math.exp(-t / tau)
    v = v_inf + (v0 - v_inf) * decay
    x = x0 + v_inf * t + (v0 - v_inf) * tau * (1.0 - decay)
    return x, v


def simulate(plant: NormalizedCylinder, x0: np.ndarray, u: float, d: float, t_end: float,
             dt: float, method: str) -> np.ndarray:
    x = x0
    for k in range(round(t_end / dt)):
        x = integrate(plant, k * dt, x, np.array([u]), np.array([d]), dt, method)
    return x


@settings(max_examples=25, deadline=None)
@given(
    m=st.floats(0.5, 2.0),
    c=st.floats(0.1, 2.0),
    b_u=st.floats(0.2, 3.0),
    p_v=st.floats(-0.5, 0.9),
    u=st.floats(-5.0, 5.0),
    d=st.floats(-2.0, 2.0),
    x0=st.floats(-1.0, 1.0),
    v0=st.floats(-1.0, 1.0),
)
def test_rk4_matches_exact_linear_solution_for_constant_input(
    m: float, c: float, b_u: float, p_v: float, u: float, d: float, x0: float, v0: float
) -> None:
    plant = NormalizedCylinder(NormalizedCylinderParams(mass=m, damping=c, b_u=b_u, p_v=p_v))
    gain = b_u * math.sqrt(1.0 - p_v)
    x_ref, v_ref = exact_solution(m, c, gain, u, d, x0, v0, 1.0)
    x = simulate(plant, plant.initial_state(x0, v0), u, d, 1.0, 1e-3, 'rk4')
    assert x[0] == pytest.approx(x_ref, rel=1e-8, abs=1e-9)
    assert x[1] == pytest.approx(v_ref, rel=1e-8, abs=1e-9)


def test_semi_implicit_euler_converges_to_exact_solution_at_first_order() -> None:
    plant = NormalizedCylinder()
    x0 = plant.initial_state(0.2, 0.0)
    x_ref, v_ref = exact_solution(1.0, 0.5, 1.0, 0.7, 0.1, 0.2, 0.0, 2.0)
    errors = []
    for dt in (2e-3, 1e-3):
        x = simulate(plant, x0, 0.7, 0.1, 2.0, dt, 'semi_implicit_euler')
        errors.append(abs(x[0] - x_ref) + abs(x[1] - v_ref))
    assert errors[1] < 1e-3
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.05)


def test_zero_damping_gives_constant_acceleration() -> None:
    plant = NormalizedCylinder(NormalizedCylinderParams(mass=2.0, damping=0.0))
    x = simulate(plant, plant.initial_state(0.0, 0.5), 1.0, 0.2, 1.0, 1e-2, 'rk4')
    acc = (1.0 + 0.2) / 2.0
    assert x[0] == pytest.approx(0.5 + 0.5 * acc, rel=1e-12)
    assert x[1] == pytest.approx(0.5 + acc, rel=1e-12)


def test_position_model_is_the_plant_model_with_valve_pressure_factor() -> None:
    plant = NormalizedCylinder(NormalizedCylinderParams(mass=1.3, damping=0.35, b_u=2.0, p_v=0.36))
    assert plant.sigma == pytest.approx(0.8)
    assert plant.position_model() == PositionModel(mass=1.3, damping=0.35, gain=pytest.approx(1.6))
    dx = plant.derivatives(0.0, np.array([0.0, 1.0]), np.array([1.0]), np.array([0.5]))
    assert dx[1] == pytest.approx((-0.35 + 1.6 + 0.5) / 1.3)


def test_derivatives_do_not_modify_their_arguments() -> None:
    plant = NormalizedCylinder()
    x, u, d = np.array([0.1, 0.2]), np.array([0.3]), np.array([0.4])
    plant.derivatives(0.0, x, u, d)
    assert x.tolist() == [0.1, 0.2] and u.tolist() == [0.3] and d.tolist() == [0.4]


def test_valve_pressure_at_or_above_supply_is_rejected() -> None:
    with pytest.raises(ConfigError, match="'p_v'"):
        NormalizedCylinderParams(p_v=1.0)
