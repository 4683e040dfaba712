"""External disturbances acting on the follower joints (spec 6.1), per follower.

A disturbance is a callable ``d(t) -> (n_joints,)`` force/torque added to the plant input
side; each follower gets its own instance scaled by a per-follower gain.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError

__all__ = ['Disturbance', 'NoDisturbance', 'SinusoidDisturbance', 'StepDisturbance']


class Disturbance:
    """Base class. ``injection_times`` lists the instants where the disturbance changes abruptly."""

    n_joints: int
    injection_times: tuple[float, ...] = ()

    def value(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, t: float) -> np.ndarray:
        return self.value(t)


@dataclass(frozen=True)
class NoDisturbance(Disturbance):
    n_joints: int

    def value(self, t: float) -> np.ndarray:
        return np.zeros(self.n_joints)


@dataclass(frozen=True)
class StepDisturbance(Disturbance):
    """Piecewise-constant levels: ``levels[0]`` before ``times[0]``, ``levels[k]`` on ``[times[k-1], times[k])``.

    ``levels`` rows are per-joint vectors (len(times) + 1 rows); ``scale`` multiplies them.
    A single ``window`` disturbance (spec 2.4: active on [9, 12)) is levels [0, d, 0] with times [9, 12].
    """

    n_joints: int
    times: tuple[float, ...]
    levels: tuple[tuple[float, ...], ...]
    scale: float = 1.0
    _levels: np.ndarray = field(init=False, repr=False, compare=False)
    _times: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.levels) != len(self.times) + 1:
            raise ConfigError(
                f'step disturbance needs len(times) + 1 = {len(self.times) + 1} levels, got {len(self.levels)}'
            )
        if any(len(row) != self.n_joints for row in self.levels):
            raise ConfigError(f'every step disturbance level needs {self.n_joints} values (one per joint)')
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ConfigError(f'step disturbance times must be strictly increasing, got {list(self.times)}')
        lv = np.array(self.levels, dtype=float) * self.scale
        if not np.all(np.isfinite(lv)) or not all(math.isfinite(t) for t in self.times):
            raise ConfigError('step disturbance times and levels must be finite')
        object.__setattr__(self, '_levels', lv)
        object.__setattr__(self, '_times', np.array(self.times, dtype=float))

    @property
    def injection_times(self) -> tuple[float, ...]:  # type: ignore[override]
        return tuple(self.times)

    def value(self, t: float) -> np.ndarray:
        return self._levels[bisect_right(self.times, t)].copy()


@dataclass(frozen=True)
class SinusoidDisturbance(Disturbance):
    """``d(t) = scale * amplitude * sin(omega t + phase)`` for ``t >= start``, else 0 (spec S1, absolute time)."""

    n_joints: int
    amplitude: tuple[float, ...]
    omega: float
    start: float = 0.0
    phase: float = 0.0
    scale: float = 1.0
    _a: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.amplitude) != self.n_joints:
            raise ConfigError(f'sinusoid disturbance amplitude needs {self.n_joints} values, got {len(self.amplitude)}')
        if not all(math.isfinite(v) for v in (*self.amplitude, self.omega, self.start, self.phase, self.scale)):
            raise ConfigError('sinusoid disturbance parameters must be finite')
        object.__setattr__(self, '_a', np.array(self.amplitude, dtype=float) * self.scale)

    @property
    def injection_times(self) -> tuple[float, ...]:  # type: ignore[override]
        return (self.start,)

    def value(self, t: float) -> np.ndarray:
        if t < self.start:
            return np.zeros(self.n_joints)
        return self._a * math.sin(self.omega * t + self.phase)
