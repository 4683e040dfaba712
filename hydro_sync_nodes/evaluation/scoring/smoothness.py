"""Is a distributed law smooth on its graph? The checks of the topology study, per run.

For one run (a :class:`~hydro_sync_nodes.engine.runlog.RunLog`), per follower ``i`` with the input
``u_i`` that reached the plant and the tracking error ``e_i = x_i - x_0``:

- ``finite``: the run completed and every logged input and state is finite;
- ``tv``: total variation of ``u_i`` per second, ``sum_k |u_{k+1} - u_k| / T``;
- ``tv_ratio``: ``tv_i`` over the mean ``tv`` of the pinned followers (the followers closest to the
  leader); a law whose switching reaches the next follower grows it along a chain;
- ``envelope_ratio``: ``max |u_i|`` over the last quarter of the run over ``max |u_i|`` over the
  second quarter (a growing envelope means chattering that builds up over time);
- ``st1``: the initial-convergence time of the scenario's ``metrics`` (``eps``, ``t_w``, ``t_d``);
  NaN if the follower never settles before ``t_d``.

:data:`LIMITS` are the pass rules: ``finite``, ``tv_ratio <= 3``, ``envelope_ratio <= 1.5``,
``st1`` finite.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...core import metrics
from ...engine.runlog import RunLog

__all__ = ['LIMITS', 'FollowerSmoothness', 'RunSmoothness', 'smoothness']

LIMITS = {'tv_ratio': 3.0, 'envelope_ratio': 1.5}
"""Largest ``tv_ratio`` and ``envelope_ratio`` a follower may have."""


@dataclass(frozen=True)
class FollowerSmoothness:
    tv: float
    tv_ratio: float
    envelope_ratio: float
    energy: float
    st1: float


@dataclass(frozen=True)
class RunSmoothness:
    """The checks of one run; ``failures`` names each failed rule (empty: the run passes)."""

    finite: bool
    followers: tuple[FollowerSmoothness, ...]
    failures: tuple[str, ...]

    @property
    def passed(self) -> bool:
        return not self.failures

    def worst(self, name: str) -> float:
        """The largest value of check ``name`` over the followers (NaN counts as largest)."""
        values = [getattr(f, name) for f in self.followers]
        return math.inf if any(math.isnan(v) for v in values) else max(values)


def smoothness(log: RunLog, pinning: np.ndarray, eps: float, t_w: float, t_d: float) -> RunSmoothness:
    """The checks of the module docstring for ``log``, whose followers have leader weights ``pinning``."""
    t = log.t
    n = len(log.followers)
    finite = log.metadata.get('status', 'completed').split(':')[0] in ('completed', 'degraded') and all(
        np.isfinite(f.applied_input).all() and np.isfinite(f.true_position).all() for f in log.followers)
    K = t.shape[0]
    duration = K * log.dt
    q2, q4 = slice(K // 4, K // 2), slice(3 * K // 4, K)
    tv, env, energy, st1 = [], [], [], []
    for f in log.followers:
        u = np.abs(f.applied_input) if f.applied_input.size else np.zeros((K, 1))
        du = np.abs(np.diff(f.applied_input, axis=0)).sum() if K > 1 else 0.0
        tv.append(float(du) / duration)
        second = float(u[q2].max()) if K >= 4 else math.nan
        env.append(float(u[q4].max()) / second if second > 0.0 else (1.0 if float(u[q4].max()) == 0.0 else math.inf))
        energy.append(float((f.applied_input ** 2).sum() * log.dt))
        e = f.true_position - log.reference_position
        try:
            st1.append(float(metrics.st1(t, e if e.shape[1] > 1 else e[:, 0], t_d, eps, t_w)))
        except Exception:  # noqa: BLE001 - a record the metric refuses (non-finite) did not settle
            st1.append(math.nan)
    pinned = [i for i in range(n) if pinning[i] > 0.0]
    base = float(np.mean([tv[i] for i in pinned])) if pinned else math.nan
    followers = tuple(FollowerSmoothness(tv[i], tv[i] / base if base > 0.0 else (1.0 if tv[i] == 0.0 else math.inf),
                                         env[i], energy[i], st1[i]) for i in range(n))
    failures = []
    if not finite:
        failures.append('not finite')
    for name, limit in LIMITS.items():
        bad = [i + 1 for i, f in enumerate(followers) if not getattr(f, name) <= limit]
        if bad:
            failures.append(f'{name} > {limit:g} at follower(s) {bad}')
    unsettled = [i + 1 for i, f in enumerate(followers) if math.isnan(f.st1)]
    if unsettled:
        failures.append(f'ST1 NaN at follower(s) {unsettled}')
    return RunSmoothness(finite, followers, tuple(failures))
