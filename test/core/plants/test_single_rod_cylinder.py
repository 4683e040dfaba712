"""Valve-controlled single-rod cylinder: orifice steady state, equilibria, limits, linear model."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.integrators import integrate
from hydro_sync_nodes.core.plants import SingleRodCylinder, SingleRodCylinderParams

LONG_STROKE = {'x_min': -0.25, 'x_max': 0.8}


def orifice_steady_velocity(p: SingleRodCylinderParams, u: float) -> float:
    """Steady rod velocity under a constant command ``u != 0`` (no Coulomb friction).

    Flow continuity ``Q1 = A1 v``, ``Q2 = A2 v`` fixes the square-root pressure drops,
    ``|drop_1| = (A1 v / (kq1 u))^2`` and ``|drop_2| = (A2 v / (kq2 u))^2``; the force balance
    ``A1 P1 - A2 P2 = c v + F_L`` is then a quadratic in ``v``.
    """
    s = p.a1 * (p.a1 / (p.kq1 * u)) ** 2 + p.a2 * (p.a2 / (p.kq2 * u)) ** 2
    if u > 0:  # P1 = Ps - drop_1, P2 = Pr + drop_2:  s v^2 + c v - (A1 Ps - A2 Pr - F_L) = 0
        rest = p.a1 * p.p_s - p.a2 * p.p_r - p.load_force
        return (-p.damping + math.sqrt(p.damping**2 + 4.0 * s * rest)) / (2.0 * s)
    # P1 = Pr + drop_1, P2 = Ps - drop_2:  s v^2 - c v - (A2 Ps - A1 Pr + F_L) = 0, v < 0
    rest = p.a2 * p.p_s - p.a1 * p.p_r + p.load_force
    return (p.damping - math.sqrt(p.damping**2 + 4.0 * s * rest)) / (2.0 * s)


def run(plant: SingleRodCylinder, x: np.ndarray, u: float, t_end: float, dt: float = 1e-3,
        substeps: int = 10) -> np.ndarray:
    for k in range(round(t_end / dt)):
        x = integrate(plant, k * dt, x, np.array([u]), np.zeros(1), dt, 'rk4', substeps)
    return x


@pytest.mark.parametrize('damping', [2000.0, 0.0])
@pytest.mark.parametrize('u', [2.0, -2.0, 10.0, -7.0])
def test_steady_velocity_under_constant_command_matches_orifice_equation(damping: float, u: float) -> None:
    plant = SingleRodCylinder(SingleRodCylinderParams(damping=damping, **LONG_STROKE))
    x = run(plant, plant.initial_state(-0.2 if u > 0 else 0.75, 0.0), u, 0.8)
    assert x[1] == pytest.approx(orifice_steady_velocity(plant.params, u), rel=1e-6)


def test_steady_velocity_with_load_force_matches_orifice_equation() -> None:
    plant = SingleRodCylinder(SingleRodCylinderParams(load_force=200.0 * 9.81, **LONG_STROKE))
    x = run(plant, plant.initial_state(-0.2, 0.0), 3.0, 0.8)
    assert x[1] == pytest.approx(orifice_steady_velocity(plant.params, 3.0), rel=1e-6)


@pytest.mark.parametrize(('u', 'direction'), [(1.0, 'extend'), (0.3, 'extend'), (-1.0, 'retract')])
def test_position_model_predicts_simulated_steady_velocity(u: float, direction: str) -> None:
    plant = SingleRodCylinder()
    model = plant.position_model(direction)
    x = run(plant, plant.initial_state(-0.15 if u > 0 else 0.15, 0.0), u, 1.0)
    predicted = model.gain * u / model.damping
    assert x[1] == pytest.approx(predicted, rel=0.02)


def test_position_model_is_a_first_order_lag_at_the_hydraulic_corner() -> None:
    plant = SingleRodCylinder()
    lin = plant.linearization()
    model = plant.position_model()
    assert model.mass == 200.0
    assert model.mass / model.damping == pytest.approx(1.0 / lin.natural_frequency)
    p = plant.params
    k_h = p.beta_e * (p.a1**2 / p.vh1 + p.a2**2 / p.vh2)
    assert lin.stiffness == pytest.approx(k_h)
    # both orifices give the same gain at the balanced pressures
    assert lin.velocity_gain == pytest.approx(p.kq2 * math.sqrt(lin.p2 - p.p_r) / p.a2)
    mean = plant.position_model('mean')
    assert mean.gain / mean.damping == pytest.approx(0.5 * (lin.velocity_gain + lin.velocity_gain_retract))
    with pytest.raises(ConfigError, match="'sideways'"):
        plant.position_model('sideways')


@pytest.mark.parametrize('load', [0.0, 1962.0, -800.0])
def test_initial_state_at_rest_is_an_equilibrium(load: float) -> None:
    plant = SingleRodCylinder(SingleRodCylinderParams(load_force=load))
    x0 = plant.initial_state(0.05, 0.0)
    p = plant.params
    assert p.a1 * x0[2] - p.a2 * x0[3] == pytest.approx(load, abs=1e-6)
    assert np.allclose(plant.derivatives(0.0, x0, np.zeros(1), np.zeros(1)), 0.0, atol=1e-9)


@pytest.mark.parametrize('v0', [0.08, -0.05])
def test_initial_pressures_hold_steady_flow_for_the_matching_command(v0: float) -> None:
    plant = SingleRodCylinder(SingleRodCylinderParams(load_force=500.0, coulomb=100.0))
    p = plant.params
    x0 = plant.initial_state(0.0, v0)
    drop = p.p_s - x0[2] if v0 > 0 else x0[2] - p.p_r
    u = p.a1 * v0 / (p.kq1 * math.sqrt(drop))  # makes Q1 = A1 v0
    dx = plant.derivatives(0.0, x0, np.array([u]), np.zeros(1))
    assert dx[0] == v0
    assert abs(dx[1]) < 1e-9
    assert np.allclose(dx[2:], 0.0, atol=1e-3)  # Pa/s, against pressures of ~1e6 Pa


@settings(max_examples=10, deadline=None)
@given(commands=st.lists(st.floats(-15.0, 15.0), min_size=5, max_size=5),
       disturbance=st.floats(-3000.0, 3000.0))
def test_pressures_stay_within_tank_and_supply_under_random_commands(
    commands: list[float], disturbance: float
) -> None:
    plant = SingleRodCylinder()
    p = plant.params
    x = plant.initial_state(0.0, 0.0)
    dt = 1e-3
    for k in range(250):
        u = np.array([commands[k // 50]])
        x = integrate(plant, k * dt, x, u, np.array([disturbance]), dt, 'rk4', 5)
        assert np.all(np.isfinite(x))
        assert p.p_r <= x[2] <= p.p_s and p.p_r <= x[3] <= p.p_s
        assert p.x_min <= x[0] <= p.x_max


def test_end_stop_holds_the_rod_and_the_driving_chamber_reaches_supply() -> None:
    plant = SingleRodCylinder()
    p = plant.params
    x = run(plant, plant.initial_state(0.15, 0.0), 5.0, 1.5)
    assert x[0] == p.x_max
    assert x[1] == 0.0
    assert x[2] == pytest.approx(p.p_s, rel=1e-3)
    assert x[3] == pytest.approx(p.p_r, abs=1e3)
    # reversing the valve leaves the stop
    x = run(plant, x, -2.0, 0.2)
    assert x[0] < p.x_max and x[1] < 0.0


def test_project_clamps_position_velocity_and_pressures() -> None:
    plant = SingleRodCylinder()
    p = plant.params
    inside = np.array([0.0, 0.1, 1e6, 2e6])
    assert plant.project(inside) is inside
    out = plant.project(np.array([-0.3, -0.2, -5.0, 7e6]))
    assert out.tolist() == [p.x_min, 0.0, p.p_r, p.p_s]
    out = plant.project(np.array([0.3, -0.2, 1e6, 1e6]))
    assert out.tolist() == [p.x_max, -0.2, 1e6, 1e6]


def test_valve_command_is_saturated() -> None:
    plant = SingleRodCylinder()
    x0 = plant.initial_state(0.0, 0.0)
    for big, limit in ((25.0, 10.0), (-25.0, -10.0)):
        assert np.array_equal(
            plant.derivatives(0.0, x0, np.array([big]), np.zeros(1)),
            plant.derivatives(0.0, x0, np.array([limit]), np.zeros(1)),
        )
    internals = plant.internals(x0, np.array([25.0]))
    assert internals.tolist() == [x0[2], x0[3], *plant.orifice_flows(x0[2], x0[3], 10.0)]


def test_stroke_must_keep_chamber_volumes_positive() -> None:
    with pytest.raises(ConfigError, match="'x_min'"):
        SingleRodCylinderParams(x_min=-0.3)
    with pytest.raises(ConfigError, match="'load_force'"):
        SingleRodCylinderParams(load_force=2.0e4)


def test_initial_position_outside_the_stroke_is_rejected() -> None:
    with pytest.raises(ConfigError, match='0.5'):
        SingleRodCylinder().initial_state(0.5, 0.0)
