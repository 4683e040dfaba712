"""Non-idealities between controller and plant (spec 6.1, S3).

Per sample the order is: delay buffer -> measurement noise -> controller -> saturation ->
rate limit -> plant. :class:`Sensor` implements the first two, :class:`Actuator` the last two;
the offline engine and the plant node both use these classes, so both see the same numbers.
:class:`LaneSensor` and :class:`LaneActuator` do the same for the lanes of a batch
(:mod:`hydro_sync_nodes.engine.batch`), each lane with its own spec; every lane gives the bits
the one-run class gives (tested in ``test/engine/test_batch.py``).
"""
from __future__ import annotations

import math
from typing import Any
from collections import deque
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError

__all__ = ['Actuator', 'ActuatorSpec', 'LaneActuator', 'LaneSensor', 'Sensor', 'SensorSpec']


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
            rng = self._rng
            position = position + spec.noise_position * rng.standard_normal(position.shape)
            velocity = velocity + spec.noise_velocity * rng.standard_normal(velocity.shape)
            if extra.size:
                extra = extra + spec.noise_extra * rng.standard_normal(extra.shape)
        return position, velocity, extra


class LaneSensor:
    """:class:`Sensor` s of many followers at once (lanes: the last axis of every value).

    Lane ``l`` has its own spec ``specs[l]`` and noise generator, seeded ``keys[l] = (seed,
    follower_index)``, so that it reports exactly what that follower's :class:`Sensor` reports in
    a run made alone: the sample of ``delay_steps`` steps ago (the first sample until there is
    one), plus noise drawn in the same order. Draws are taken a block of steps at a time.
    """

    BLOCK = 1024
    """Steps of noise drawn per generator call."""

    def __init__(self, specs: list[SensorSpec], keys: list[tuple[int, int]]) -> None:
        for spec in specs:
            spec.validate()
        self.specs = specs
        self._keys = [(int(seed), int(index)) for seed, index in keys]
        delays = np.array([spec.delay_steps for spec in specs])
        self._depth = int(delays.max())
        self._by_delay = {int(d): np.flatnonzero(delays == d) for d in np.unique(delays)}
        noisy = np.array([spec.noisy for spec in specs])
        self._noisy: np.ndarray | bool | None = (True if noisy.all() else noisy) if noisy.any() else None
        self._sigma = tuple(np.array([getattr(spec, f) for spec in specs])
                            for f in ('noise_position', 'noise_velocity', 'noise_extra'))
        self.reset()

    def reset(self) -> None:
        self._rngs = [np.random.default_rng(key) for key in self._keys]
        self._buffer: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque(maxlen=self._depth + 1)
        self._block: np.ndarray | None = None
        self._row = 0

    def measure(
        self, position: np.ndarray, velocity: np.ndarray, extra: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Push the true sample of this step (every value (width, lanes)) and return the measured one."""
        if self._depth:
            sample = (position.copy(), velocity.copy(), extra.copy())
            if not self._buffer:
                self._buffer.extend([sample] * self._depth)
            self._buffer.append(sample)
            if len(self._by_delay) == 1:
                position, velocity, extra = self._buffer[0]
            else:  # lanes with delay d take the sample of d steps ago
                position, velocity, extra = (a.copy() for a in sample)
                for d, lanes in self._by_delay.items():
                    if d:
                        old = self._buffer[-1 - d]
                        position[:, lanes], velocity[:, lanes], extra[:, lanes] = (a[:, lanes] for a in old)
        noisy = self._noisy
        if noisy is not None:
            n, m = position.shape[0], extra.shape[0]
            z = self._draws(2 * n + m)
            sp, sv, sx = self._sigma
            position = np.where(noisy, position + sp * z[:n], position)
            velocity = np.where(noisy, velocity + sv * z[n:2 * n], velocity)
            if m:
                extra = np.where(noisy, extra + sx * z[2 * n:], extra)
        return position, velocity, extra

    def _draws(self, width: int) -> np.ndarray:
        """One step of standard normal draws, (width, lanes): a lane's position, velocity, then extra draws."""
        if self._block is None or self._row == self._block.shape[0]:
            self._block = np.stack([rng.standard_normal((self.BLOCK, width)) if spec.noisy
                                    else np.zeros((self.BLOCK, width)) for rng, spec in zip(self._rngs, self.specs)],
                                   axis=-1)
            self._row = 0
        z = self._block[self._row]
        self._row += 1
        return z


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
        self._shape: tuple[int, ...] = (n_inputs,)
        self._saturation = spec.saturation if spec.saturation != math.inf else None
        self._rate = spec.rate_limit if spec.rate_limit != math.inf else None
        self.reset()

    def reset(self) -> None:
        self._last = np.zeros(self._shape)

    @property
    def saturation(self) -> Any:
        """``|u|`` bound of the saturation, ``inf`` where there is none (a float, or one per lane)."""
        if self._saturation is None:
            return math.inf if len(self._shape) == 1 else np.full(self._shape[-1], math.inf)
        return self._saturation

    def hold(self, u: np.ndarray) -> None:
        """Make ``u`` the previous applied input (the plant held it instead of this step's output)."""
        self._last = np.array(u, dtype=float)

    def apply(self, u: np.ndarray, dt: float) -> np.ndarray:
        """Input that reaches the plant this step."""
        out = np.array(u, dtype=float)
        if self._saturation is not None:
            out = np.clip(out, -self._saturation, self._saturation)
        if self._rate is not None:
            step = self._rate * dt
            out = np.clip(out, self._last - step, self._last + step)
        self._last = out
        return out.copy()


class LaneActuator(Actuator):
    """:class:`Actuator` s of many followers at once: lane ``l`` saturates and rate-limits with
    ``specs[l]`` (an unbounded limit leaves its lanes as they are, bit for bit)."""

    def __init__(self, specs: list[ActuatorSpec], n_inputs: int, lanes: int) -> None:
        for spec in specs:
            spec.validate()
        self.specs = specs
        self.n_inputs = n_inputs
        self._shape = (n_inputs, lanes)
        saturation = np.array([spec.saturation for spec in specs])
        rate = np.array([spec.rate_limit for spec in specs])
        self._saturation = saturation if np.isfinite(saturation).any() else None
        self._rate = rate if np.isfinite(rate).any() else None
        self.reset()
