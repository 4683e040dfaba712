"""Fixed-step integrators for :class:`~hydro_sync_nodes.core.plants.base.Plant` models.

The input ``u`` and disturbance ``d`` are held constant over one call (zero-order hold).
A call advances ``dt`` seconds in ``substeps`` equal sub-steps, projecting after each.
"""
from __future__ import annotations

from typing import Literal

import numpy as np

from .errors import ConfigError
from .plants.base import Plant

__all__ = ['METHODS', 'integrate', 'rk4_step', 'semi_implicit_euler_step']

Method = Literal['semi_implicit_euler', 'rk4']
METHODS: tuple[str, ...] = ('semi_implicit_euler', 'rk4')


def semi_implicit_euler_step(
    plant: Plant, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray, h: float
) -> np.ndarray:
    """One symplectic Euler step: velocities and extra states first, then positions with the new velocities."""
    n = plant.n_joints
    dx = plant.derivatives(t, x, u, d)
    x_new = x + h * dx
    x_new[:n] = x[:n] + h * x_new[n : 2 * n]
    return x_new


def rk4_step(plant: Plant, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray, h: float) -> np.ndarray:
    """One classical Runge-Kutta 4 step."""
    k1 = plant.derivatives(t, x, u, d)
    k2 = plant.derivatives(t + 0.5 * h, x + 0.5 * h * k1, u, d)
    k3 = plant.derivatives(t + 0.5 * h, x + 0.5 * h * k2, u, d)
    k4 = plant.derivatives(t + h, x + h * k3, u, d)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


_STEPPERS = {'semi_implicit_euler': semi_implicit_euler_step, 'rk4': rk4_step}


def integrate(
    plant: Plant,
    t: float,
    x: np.ndarray,
    u: np.ndarray,
    d: np.ndarray,
    dt: float,
    method: str = 'semi_implicit_euler',
    substeps: int = 1,
) -> np.ndarray:
    """Advance the plant state from ``t`` to ``t + dt``.

    Args:
        plant: the model.
        t: start time [s].
        x: state at ``t``, (n_states,); not modified.
        u: input held over the interval, (n_inputs,).
        d: disturbance held over the interval, (n_joints,).
        dt: interval [s], > 0.
        method: ``'semi_implicit_euler'`` or ``'rk4'``.
        substeps: number of equal sub-steps, >= 1.

    Returns:
        The state at ``t + dt``, (n_states,).
    """
    try:
        stepper = _STEPPERS[method]
    except KeyError:
        raise ConfigError(f'unknown integration method {method!r}; expected one of {METHODS}') from None
    if substeps < 1:
        raise ConfigError(f'substeps must be >= 1, got {substeps}')
    h = dt / substeps
    x = np.asarray(x, dtype=float)  # every stepper returns a new array: the caller's x is never written
    if substeps == 1:
        return plant.project(stepper(plant, t, x, u, d, h))
    for k in range(substeps):
        x = plant.project(stepper(plant, t + k * h, x, u, d, h))
    return x
