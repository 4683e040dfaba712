"""Faults on the communication links between neighbouring followers, applied in the application layer.

A link ``j -> i`` carries follower j's shared state to follower i. Its faults are decided in
advance, per step and deterministically from the scenario seed, so that the offline engine and
a lockstep distributed run see exactly the same deliveries:

- ``drop``: each step's message is lost with this probability (independently per step);
- ``delay_steps``: a message arrives this many control steps later than the neighbour-data rule
  would deliver it;
- ``outages``: ``[start, end)`` time windows [s] in which every message sent is lost (bursts).

Follower i uses, for step k, the newest message of j that has arrived by then (keep last): the
one sent at step ``source(k)`` (see :meth:`LinkSchedule.source`), or no data at all before the
first delivery (the controllers then leave that neighbour out and renormalize by the remaining
weights, as for any missing neighbour).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError

__all__ = ['LinkFault', 'LinkSchedule']


@dataclass(frozen=True)
class LinkFault:
    """Faults of one directed link ``source -> target`` (0-based follower indices)."""

    source: int
    target: int
    drop: float = 0.0
    delay_steps: int = 0
    outages: tuple[tuple[float, float], ...] = field(default_factory=tuple)

    def validate(self) -> None:
        if not (0.0 <= self.drop < 1.0):
            raise ConfigError(f'drop must be in [0, 1), got {self.drop}')
        if isinstance(self.delay_steps, bool) or not isinstance(self.delay_steps, int) or self.delay_steps < 0:
            raise ConfigError(f'delay_steps must be an integer >= 0, got {self.delay_steps!r}')
        for start, end in self.outages:
            if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
                raise ConfigError(f'an outage must be [start, end) with 0 <= start < end, got [{start}, {end}]')


class LinkSchedule:
    """Which sent step of neighbour j follower i uses at each step k, for one link.

    Args:
        fault: the link's faults (``None``: a perfect link).
        n_steps: steps of the run.
        lag: the neighbour-data rule, 0 (``same_step``) or 1 (``previous_step``).
        dt: control period [s] (for the outage windows).
        seed: the scenario seed.
    """

    def __init__(self, fault: LinkFault | None, n_steps: int, lag: int, dt: float, seed: int) -> None:
        self.lag = lag
        self.perfect = fault is None or (fault.drop == 0.0 and fault.delay_steps == 0 and not fault.outages)
        self.delay = 0 if fault is None else fault.delay_steps
        if self.perfect:
            self._source = None
            self.delivered = None
            return
        assert fault is not None
        k = np.arange(n_steps)
        rng = np.random.default_rng((int(seed), 0x11A4, fault.source, fault.target))
        delivered = rng.random(n_steps) >= fault.drop
        t = k * dt
        for start, end in fault.outages:
            delivered &= ~((t >= start - 1e-12) & (t < end - 1e-12))
        self.delivered = delivered
        # newest delivered sent step m <= k - lag - delay, for every k (-1: nothing yet)
        newest = np.where(delivered, k, -1)
        newest = np.maximum.accumulate(newest) if n_steps else newest
        shift = lag + self.delay
        source = np.full(n_steps, -1, dtype=np.int64)
        if shift < n_steps:
            source[shift:] = newest[: n_steps - shift]
        self._source = source

    def source(self, k: int) -> int | None:
        """The neighbour's step whose shared state follower i uses at step ``k``; ``None`` if none yet."""
        if self._source is None:
            m = k - self.lag
            return m if m >= 0 else None
        m = int(self._source[k]) if k < self._source.shape[0] else int(self._source[-1])
        return m if m >= 0 else None

    @property
    def dropped(self) -> int:
        """Messages this link loses over the run (drops and outages)."""
        return 0 if self.delivered is None else int(np.count_nonzero(~self.delivered))
