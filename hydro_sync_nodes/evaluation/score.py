"""Scores of a run: the paper's metrics per follower, their mean, and synchronization between followers."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core import metrics
from ..core.errors import ConfigError
from .trace import RunTrace

__all__ = ['PRIMARY_KEYS', 'RunScore', 'ScoreSettings', 'score_trace']

PRIMARY_KEYS = ('rmse', 'st1', 'st2', 'energy_u2', 'energy_l2', 'peak_error')


@dataclass(frozen=True)
class ScoreSettings:
    """Metric settings (spec 5): band ``eps``, dwell ``t_w`` [s], disturbance instant ``t_d`` [s]."""

    eps: float = metrics.DEFAULT_EPS
    t_w: float = metrics.DEFAULT_T_W
    t_d: float = metrics.DEFAULT_T_D
    st2_variant: str = 'first_entry'

    def to_dict(self) -> dict[str, Any]:
        return {'eps': self.eps, 't_w': self.t_w, 't_d': self.t_d, 'st2_variant': self.st2_variant}


@dataclass
class RunScore:
    """Scores of one run.

    Attributes:
        followers: 1-based follower number -> :class:`metrics.FollowerScore`.
        mean: mean over followers of each primary metric (NaN if any follower's is NaN).
        sync: synchronization error between followers (None with a single follower).
        evaluated: the follower the paper's tables report (``metrics.follower`` of the config).
    """

    source: str
    scenario: str
    controller: str
    settings: ScoreSettings
    followers: dict[int, metrics.FollowerScore]
    mean: dict[str, float]
    sync: metrics.SyncScore | None
    evaluated: int = 1
    status: str = 'completed'
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            'source': self.source,
            'scenario': self.scenario,
            'controller': self.controller,
            'status': self.status,
            'settings': self.settings.to_dict(),
            'evaluated_follower': self.evaluated,
            'followers': {str(i): s.to_dict() for i, s in self.followers.items()},
            'mean': {k: _json_float(v) for k, v in self.mean.items()},
            'sync': self.sync.to_dict() if self.sync is not None else None,
            **({'extra': self.extra} if self.extra else {}),
        }


def _json_float(v: float) -> float | None:
    return None if v is None or not math.isfinite(v) else float(v)


def score_trace(
    trace: RunTrace, settings: ScoreSettings | None = None, followers: list[int] | None = None
) -> RunScore:
    """Score every follower (or the 1-based ``followers`` given) of a run."""
    settings = settings or ScoreSettings()
    n = len(trace.followers)
    if n == 0:
        raise ConfigError(f'{trace.source}: the run has no followers')
    if len(trace.t) < 2:
        raise ConfigError(f'{trace.source}: the run has {len(trace.t)} samples; at least 2 are needed to score it')
    chosen = followers or list(range(1, n + 1))
    for i in chosen:
        if not 1 <= i <= n:
            raise ConfigError(f'{trace.source}: follower {i} does not exist (the run has followers 1..{n})')
    injections = tuple(t for t in trace.injection_times if t >= 0)
    dt = trace.dt
    scores: dict[int, metrics.FollowerScore] = {}
    for i in chosen:
        f = trace.followers[i - 1]
        e = f.position - trace.reference
        e = e[:, 0] if e.shape[1] == 1 else e
        u = f.applied_input
        u = u[:, 0] if u.shape[1] == 1 else u
        scores[i] = metrics.score_follower(
            trace.t, e, u, dt, t_d=settings.t_d, eps=settings.eps, t_w=settings.t_w,
            injection_times=injections, st2_variant=settings.st2_variant,
        )
    mean = {k: float(np.mean([getattr(s, k) for s in scores.values()])) for k in PRIMARY_KEYS}
    sync = None
    if n >= 2:
        positions = np.stack([f.position for f in trace.followers])
        if positions.shape[2] == 1:
            positions = positions[:, :, 0]
        sync = metrics.sync_error(positions)
    evaluated = int(trace.metrics_config.get('follower', 1) or 1)
    return RunScore(
        source=trace.source,
        scenario=trace.metadata.get('scenario', '?'),
        controller=trace.metadata.get('controller', '?'),
        settings=settings,
        followers=scores,
        mean=mean,
        sync=sync,
        evaluated=evaluated if evaluated in scores else chosen[0],
        status=trace.metadata.get('status', 'completed'),
    )


def format_table(score: RunScore) -> str:
    """Plain-text table: one row per follower and a mean row."""
    head = f'{"follower":>8}  {"RMSE":>9}  {"ST1 [s]":>8}  {"ST2 [s]":>8}  {"E=∫u²dt":>10}  {"‖u‖L2":>8}  {"peak|e|":>9}'
    lines = [f'{score.scenario} / {score.controller}  ({score.source})', head, '-' * len(head)]

    def fmt(v: float, width: int, prec: int) -> str:
        return f'{"NaN":>{width}}' if v is None or not math.isfinite(v) else f'{v:>{width}.{prec}f}'

    def row(label: str, vals: dict[str, float]) -> str:
        return (f'{label:>8}  {fmt(vals["rmse"], 9, 5)}  {fmt(vals["st1"], 8, 3)}  {fmt(vals["st2"], 8, 3)}  '
                f'{fmt(vals["energy_u2"], 10, 3)}  {fmt(vals["energy_l2"], 8, 3)}  {fmt(vals["peak_error"], 9, 5)}')

    for i, s in score.followers.items():
        mark = '*' if i == score.evaluated else ' '
        lines.append(row(f'{mark}{i}', {k: getattr(s, k) for k in PRIMARY_KEYS}))
    if len(score.followers) > 1:
        lines.append(row('mean', score.mean))
    if score.sync is not None:
        lines.append(f'sync error between followers: max {score.sync.max_error:.5f}, rms {score.sync.rms_error:.5f}')
    lines.append(f'* evaluated follower (paper tables); eps={score.settings.eps:g}, T_w={score.settings.t_w:g} s, '
                 f't_d={score.settings.t_d:g} s')
    if score.status != 'completed':
        lines.append(f'run status: {score.status}')
    return '\n'.join(lines)
