"""Small closed loops shared by the controller tests (no engine: each test owns time)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import pytest

from hydro_sync_nodes.core.controllers import make_controller
from hydro_sync_nodes.core.integrators import rk4_step
from hydro_sync_nodes.core.plants import ExcavatorArm, NormalizedCylinder
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

ALL_TO_ALL = np.ones((3, 3)) - np.eye(3)
CHAIN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
SPEC_X0 = (0.20, -0.15, 0.10)  # spec 3.3 follower initial positions


def local_graphs(adjacency: np.ndarray, pinning: tuple[float, ...]) -> list[LocalGraph]:
    n = len(pinning)
    return [
        LocalGraph(i, {j: float(adjacency[i, j]) for j in range(n) if adjacency[i, j] > 0.0}, float(pinning[i]))
        for i in range(n)
    ]


def sine_leader(t: float) -> LeaderSample:
    """Spec 3.3 leader ``x_0 = sin t``."""
    return LeaderSample(np.array([math.sin(t)]), np.array([math.cos(t)]), np.array([-math.sin(t)]))


@dataclass
class PositionRun:
    t: np.ndarray  # (K,) time of the state after each step [s]
    error: np.ndarray  # (K, N) x_i - x_0 after each step
    u: np.ndarray  # (K, N) commands
    diagnostics: list[list[dict[str, float]]]  # [k][i]
    controllers: list[Any]


def run_position(
    name: str,
    params: dict[str, Any] | None = None,
    *,
    horizon: float = 10.0,
    dt: float = 1e-3,
    adjacency: np.ndarray = ALL_TO_ALL,
    pinning: tuple[float, ...] = (1.0, 1.0, 1.0),
    x0: tuple[float, ...] = SPEC_X0,
    disturbance: Callable[[float], float] | float = 0.0,
    mass: float = 1.0,
    damping: float = 0.5,
    keep_diagnostics: bool = False,
) -> PositionRun:
    """Followers on ``m dv/dt = -c v + u + d`` (semi-implicit Euler, spec 3.2) tracking ``sin t``.

    Controllers see the exact nominal normalized cylinder (m 1, c 0.5); ``mass``/``damping``
    perturb only the simulated plant. Neighbour data is from the same step.
    """
    nominal = NormalizedCylinder()
    graphs = local_graphs(adjacency, pinning)
    n = len(pinning)
    ctrls = [make_controller(name, params, g, nominal) for g in graphs]
    x = np.array(x0, dtype=float)
    v = np.zeros(n)
    acc = [np.full(1, np.nan) for _ in range(n)]
    steps = int(round(horizon / dt))
    err = np.empty((steps, n))
    u_log = np.empty((steps, n))
    diags: list[list[dict[str, float]]] = []
    for k in range(steps):
        t = k * dt
        leader = sine_leader(t)
        states = [AgentState(np.array([x[i]]), np.array([v[i]]), acc[i]) for i in range(n)]
        u = np.empty(n)
        row = []
        for i, (c, g) in enumerate(zip(ctrls, graphs)):
            inp = ControlInput(t, dt, states[i], {j: states[j] for j in g.neighbour_weights},
                               leader if g.pinned else None)
            out = c.step(inp)
            u[i] = out.u[0]
            acc[i] = np.asarray(out.acceleration, dtype=float)
            if keep_diagnostics:
                row.append(dict(out.diagnostics))
        d = disturbance(t) if callable(disturbance) else disturbance
        v = v + dt * (-damping * v + u + d) / mass
        x = x + dt * v
        err[k] = x - math.sin(t + dt)
        u_log[k] = u
        if keep_diagnostics:
            diags.append(row)
    return PositionRun(np.arange(1, steps + 1) * dt, err, u_log, diags, ctrls)


@pytest.fixture
def position_loop() -> Callable[..., PositionRun]:
    return run_position


@dataclass
class ArcRun:
    t: np.ndarray
    error: np.ndarray  # (K, 3) q - q_d at the measurement of each step [rad]
    u: np.ndarray  # (K, 3) [V]
    pressures: np.ndarray  # (K, 6) [Pa]
    theta_hat: np.ndarray  # (K, 5) physical units
    theta_o_hat: np.ndarray  # (K, 4)
    controller: Any


def arc_reference(t: float, omega: float = math.pi) -> LeaderSample:
    """Spec 10.1 desired trajectory ``q_d = q_c + 0.25 sin(omega t)``."""
    qc = np.array([0.9, 0.5, -0.6])
    s, c = math.sin(omega * t), math.cos(omega * t)
    return LeaderSample(qc + 0.25 * s, np.full(3, 0.25 * omega * c), np.full(3, -0.25 * omega * omega * s))


def run_arc(params: dict[str, Any] | None = None, *, horizon: float = 3.0, dt: float = 1e-4) -> ArcRun:
    """Spec 11.7 recipe: RK4 plant at ``dt``, controller at the same rate, ``q(0) = q_d(0)``."""
    arm = ExcavatorArm()
    ctl = make_controller('arc', params, LocalGraph(0, {}, 1.0), arm)
    r0 = arc_reference(0.0)
    x = arm.initial_state(r0.position, r0.velocity)
    steps = int(round(horizon / dt))
    out_e = np.empty((steps, 3))
    out_u = np.empty((steps, 3))
    out_p = np.empty((steps, 6))
    out_th = np.empty((steps, 5))
    out_tho = np.empty((steps, 4))
    nan3 = np.full(3, np.nan)
    zero3 = np.zeros(3)
    for k in range(steps):
        t = k * dt
        ref = arc_reference(t)
        inp = ControlInput(t, dt, AgentState(x[:3].copy(), x[3:6].copy(), nan3), {}, ref, x[6:].copy())
        out = ctl.step(inp)
        out_e[k] = x[:3] - ref.position
        out_u[k] = out.u
        out_p[k] = x[6:]
        out_th[k] = ctl.theta_hat
        out_tho[k] = ctl.theta_o
        x = arm.project(rk4_step(arm, t, x, out.u, zero3, dt))
        assert np.all(np.isfinite(x)), f'plant state became non-finite at t = {t}'
    return ArcRun(np.arange(steps) * dt, out_e, out_u, out_p, out_th, out_tho, ctl)


@pytest.fixture
def arc_loop() -> Callable[..., ArcRun]:
    return run_arc


@pytest.fixture(scope='session')
def arc_nominal_run() -> ArcRun:
    """One 3 s run of the spec 11.7 simulation, shared by the ARC closed-loop tests."""
    return run_arc(horizon=3.0)
