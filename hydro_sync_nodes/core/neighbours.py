"""A follower's local estimate of its neighbours' accelerations, from what they share.

Neighbours share their measured position and velocity only. The consensus laws need the
neighbours' accelerations for their equivalent control (spec 1.2:
``eps_i'' = d_i x_i'' - sum_j a_ij x_j'' - b_i x_0''``). A pinned follower may use the leader's
``x_0''`` for every neighbour (each law's ``accel_source: leader``, spec 2.3 and 3.4 default
[A]); otherwise it uses this estimate, one of:

- ``zero`` (default): ``a_hat = 0``; the neighbours' accelerations then act as a bounded
  disturbance that the switching gain has to cover. Stable on every graph of the topology study.
- ``filtered_difference``: ``gain`` times the difference quotient of the neighbour's velocity
  stream, low-passed: ``a <- a + h / (T + h) * ((v - v_prev) / h - a)`` with ``h`` the time
  between the two samples' steps and ``T`` the ``time_constant``; 0 until a second sample has
  arrived; held while no newer sample arrives (a lost or late message). It tracks better on
  short chains, but its lag closes a loop through the neighbours that long chains cannot
  carry (docs/conventions.md).

Values are floats for one run or lane arrays (:mod:`hydro_sync_nodes.core.lanes`); per-joint
vectors are ``(n_joints,)`` or ``(n_joints, lanes)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ['ESTIMATES', 'NeighbourAcceleration', 'NeighbourAccelerationSpec']

ESTIMATES = ('filtered_difference', 'zero')


@dataclass(frozen=True)
class NeighbourAccelerationSpec:
    """How a follower estimates a neighbour's acceleration.

    Attributes:
        estimate: ``'zero'`` or ``'filtered_difference'``.
        time_constant: low-pass time constant ``T`` of ``filtered_difference`` [s], > 0.
        gain: factor on the ``filtered_difference`` estimate, in (0, 1].
    """

    estimate: str = 'zero'
    time_constant: float = 0.02
    gain: float = 1.0

    def validate(self) -> None:
        if self.estimate not in ESTIMATES:
            raise ConfigError(f'neighbour_acceleration.estimate must be one of {ESTIMATES}, got {self.estimate!r}')
        if not (self.time_constant > 0.0 and math.isfinite(self.time_constant)):
            raise ConfigError(f'neighbour_acceleration.time_constant must be a finite number > 0 s, '
                              f'got {self.time_constant}')
        if not 0.0 < self.gain <= 1.0:
            raise ConfigError(f'neighbour_acceleration.gain must be in (0, 1], got {self.gain}')


class NeighbourAcceleration:
    """One follower's estimates of its neighbours' accelerations.

    Args:
        spec: the estimate and its time constant.
        dt: control period [s].
        neighbours: the 0-based neighbours.
        n_joints: joints per arm.
    """

    def __init__(self, spec: NeighbourAccelerationSpec, dt: float, neighbours: tuple[int, ...], n_joints: int) -> None:
        spec.validate()
        self.spec = spec
        self.dt = float(dt)
        self.neighbours = neighbours
        self.n_joints = n_joints
        self.reset()

    def reset(self) -> None:
        self._last: dict[int, tuple[int, np.ndarray]] = {}
        self._estimate: dict[int, np.ndarray] = {}

    def update(self, j: int, step: int, velocity: np.ndarray) -> np.ndarray:
        """The estimate of neighbour ``j``'s acceleration once its velocity sent at ``step`` is known."""
        if self.spec.estimate == 'zero':
            return np.zeros_like(velocity)
        last = self._last.get(j)
        if last is None:
            self._last[j] = (step, velocity)
            estimate = self._estimate[j] = np.zeros_like(velocity)
            return estimate
        last_step, last_velocity = last
        if step <= last_step:  # the same (or an older) sample again: hold
            return self._estimate[j]
        h = (step - last_step) * self.dt
        gain = h / (self.spec.time_constant + h)
        previous = self._estimate[j]
        estimate = previous + gain * ((velocity - last_velocity) / h - previous)
        self._last[j] = (step, velocity)
        self._estimate[j] = estimate
        return estimate if self.spec.gain == 1.0 else self.spec.gain * estimate
