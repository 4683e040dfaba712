"""Non-idealities between controller and plant (spec 6.1, S3).

Per sample the order is: delay buffer -> measurement noise -> controller -> saturation ->
rate limit -> plant. :class:`Sensor` implements the first two, :class:`Actuator` the last two;
the offline engine and the plant node both use these classes, so both see the same numbers.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ['Actuator', 'ActuatorSpec', 'LaneSensor', 'Sensor', 'SensorSpec']


@dataclass(frozen=True)
class SensorSpec:
    """Measurement chain of one follower.

    Attributes:
        delay_steps: N_d, whole samples of sensing/communication delay (>= 0).
        noise_position: standard deviation of additive Gaussian position noise (>= 0).
        noise_velocity: standard deviation of additive Gaussian velocity noise (>= 0).
        noise_extra: standard deviation of noise on extra states such as pressures (>= 0).
    """

    delay_steps: int = 0
    noise_position: float = 0.0
    noise_velocity: float = 0.0
    noise_extra: float = 0.0

    def validate(self) -> None:
        if isinstance(self.delay_steps, bool) or not isinstance(self.delay_steps, int) or self.delay_steps < 0:
            raise ConfigError(f'delay_steps must be an integer >= 0, got {self.delay_steps!r}')
        for name in ('noise_position', 'noise_velocity', 'noise_extra'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f'{name} must be a finite number >= 0, got {v!r}')

    @property
    def noisy(self) -> bool:
        return self.noise_position > 0.0 or self.noise_velocity > 0.0 or self.noise_extra > 0.0


class Sensor:
    """Delays then corrupts the true measurement ``(position, velocity, extra)`` of one follower.

    Until ``delay_steps`` samples have been taken, the delayed output repeats the first sample.
    The noise generator is seeded with ``(seed, follower_index)`` so runs are reproducible and
    followers get independent streams.
    """

    def __init__(self, spec: SensorSpec, seed: int, follower_index: int) -> None:
        spec.validate()
        self.spec = spec
        self._seed = (int(seed), int(follower_index))
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self._seed)
        self._buffer: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque()

    def measure(
        self, position: np.ndarray, velocity: np.ndarray, extra: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Push the true sample of this step and return the measured one."""
        spec = self.spec
        if spec.delay_steps:
            sample = (position.copy(), velocity.copy(), extra.copy())
            if not self._buffer:
                self._buffer.extend([sample] * spec.delay_steps)
            self._buffer.append(sample)
            position, velocity, extra = self._buffer.popleft()
        if spec.noisy:
            z_pos, z_vel, z_extra = self._normal_draws(position.shape, extra.shape)
            position = position + spec.noise_position * z_pos
            velocity = velocity + spec.noise_velocity * z_vel
            if extra.size:
                extra = extra + spec.noise_extra * z_extra
        return position, velocity, extra

    def _normal_draws(self, shape: tuple[int, ...], extra_shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
        """Standard normal draws of one step: position, velocity, then extra (none if it is empty)."""
        rng = self._rng
        z_pos, z_vel = rng.standard_normal(shape), rng.standard_normal(shape)
        return z_pos, z_vel, rng.standard_normal(extra_shape) if extra_shape[0] else z_vel[:0]


class LaneSensor(Sensor):
    """The :class:`Sensor` of many followers at once (lanes: the last axis of every value).

    Lane ``l`` draws its noise from its own generator, seeded ``keys[l] = (seed, follower_index)``
    as that follower's sensor in a run made alone would, in the same order; the draws are taken a
    block of steps at a time.
    """

    BLOCK = 1024
    """Steps of noise drawn per generator call."""

    def __init__(self, spec: SensorSpec, keys: list[tuple[int, int]]) -> None:
        self._lanes = [Sensor(spec, seed, index) for seed, index in keys]
        super().__init__(spec, *keys[0])

    def reset(self) -> None:
        super().reset()
        for lane in self._lanes:
            lane.reset()
        self._block: np.ndarray | None = None
        self._row = 0

    def _normal_draws(self, shape: tuple[int, ...], extra_shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
        n, m = shape[0], extra_shape[0]
        if self._block is None or self._row == self._block.shape[0]:
            width = 2 * n + m
            self._block = np.stack([lane._rng.standard_normal((self.BLOCK, width)) for lane in self._lanes], axis=-1)
            self._row = 0
        z = self._block[self._row]
        self._row += 1
        return z[:n], z[n:2 * n], z[2 * n:]


@dataclass(frozen=True)
class ActuatorSpec:
    """Actuator limits of one follower.

    Attributes:
        saturation: |u| <= saturation (inf = none).
        rate_limit: |du/dt| <= rate_limit [1/s] (inf = none); applied after saturation.
    """

    saturation: float = math.inf
    rate_limit: float = math.inf

    def validate(self) -> None:
        for name in ('saturation', 'rate_limit'):
            v = getattr(self, name)
            if math.isnan(v) or v <= 0.0:
                raise ConfigError(f'{name} must be > 0 (use .inf for none), got {v!r}')


class Actuator:
    """Saturation then rate limit of the commanded input; the previous applied input starts at 0."""

    def __init__(self, spec: ActuatorSpec, n_inputs: int) -> None:
        spec.validate()
        self.spec = spec
        self.n_inputs = n_inputs
        self.reset()

    def reset(self) -> None:
        self._last = np.zeros(self.n_inputs)

    def hold(self, u: np.ndarray) -> None:
        """Make ``u`` the previous applied input (the plant held it instead of this step's output)."""
        self._last = np.array(u, dtype=float)

    def apply(self, u: np.ndarray, dt: float) -> np.ndarray:
        """Input that reaches the plant this step."""
        spec = self.spec
        out = np.array(u, dtype=float)
        if spec.saturation != math.inf:
            out = np.clip(out, -spec.saturation, spec.saturation)
        if spec.rate_limit != math.inf:
            step = spec.rate_limit * dt
            out = np.clip(out, self._last - step, self._last + step)
        self._last = out
        return out.copy()
