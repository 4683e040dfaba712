"""Cross-bag tables: one row per scored run, groups by (scenario, controller), mean/std over seeds, ranks.

A run's row holds the mean over its followers of each metric (or, on request, one follower's
values) and the run's synchronization error: the metric table's ``cross_bag`` view
(:func:`group_metrics`). Groups are ranked within their scenario: rank 1 is the best group mean of
a metric, in the direction the table gives (:func:`rank_directions`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

from ...core.metrics.table import computed_in, directions, names_in
from ..tables.cells import to_float
from ..tables.rows import Row
from ..tables.summary import seed_groups
from .score import RunScore

__all__ = ['GROUP_DEFINITIONS', 'GROUP_METRICS', 'RANK_DIRECTIONS', 'CrossBagTable', 'GroupSummary', 'RunRow',
           'group_definitions', 'group_metrics', 'group_runs', 'rank_directions', 'rank_values', 'run_row']


def group_metrics() -> tuple[str, ...]:
    """Metric columns of a run row, in order (the metric table's ``cross_bag`` view)."""
    return names_in('cross_bag')


def rank_directions() -> dict[str, str]:
    """Direction in which each ranked metric of a run row is better; the others are not ranked."""
    return directions('cross_bag')


def _words(names: Sequence[str]) -> str:
    return ' and '.join(names) if len(names) < 3 else ', '.join(names[:-1]) + ' and ' + names[-1]


def group_definitions(*, builtin: bool = False) -> dict[str, str]:
    """What the cross-bag statistics mean (merged into the metric definitions of ``hydrosync score``);
    ``builtin``: of the built-in metrics only."""
    ranked = directions('cross_bag', builtin=builtin)
    better = '; '.join(f'{way} is better for {_words([k for k, d in ranked.items() if d == way])}'
                       for way in ('lower', 'higher') if way in ranked.values()) or 'no metric is ranked'
    unranked = [k for k in names_in('cross_bag', builtin=builtin) if k not in ranked]
    return {
        'group_mean': (
            'Cross-bag mean of a metric over the runs of one (scenario, controller) group, i.e. over its '
            'seeds; each run contributes the mean over its followers (or the chosen follower\'s value; '
            'sync_*: the run). NaN if any run\'s value is NaN or not applicable.'
        ),
        'group_std': (
            'Sample standard deviation (ddof = 1) of a metric over the runs of a group; NaN with a '
            'single run or when the mean is NaN.'
        ),
        'rank': (
            f'Rank of a group mean among the groups of the same scenario, 1 = best. {better[0].upper()}{better[1:]} '
            '(the ranked metrics); ties share a rank (1, 1, 3) and NaN ranks last.'
            + (f' {_words(unranked)} {"is" if len(unranked) == 1 else "are"} not ranked.' if unranked else '')
        ),
    }


#: The built-in :func:`group_metrics`.
GROUP_METRICS: tuple[str, ...] = names_in('cross_bag', builtin=True)
#: The built-in :func:`rank_directions`.
RANK_DIRECTIONS: dict[str, str] = directions('cross_bag', builtin=True)
#: The built-in :func:`group_definitions`.
GROUP_DEFINITIONS: dict[str, str] = group_definitions(builtin=True)


#: The row of one scored run (a :class:`~.rows.Row`: ``bag`` is the path it was scored from).
RunRow = Row


@dataclass(frozen=True)
class GroupSummary:
    """Runs of one (scenario, controller): mean and sample std (ddof 1) over them, and ranks.

    Attributes:
        n: number of runs.
        seeds: their seeds, in row order.
        mean: per metric, NaN if any run's value is NaN.
        std: per metric, sample standard deviation; NaN with a single run or any NaN value.
        ranks: per ranked metric, the rank of ``mean`` among the groups of the same scenario.
    """

    scenario: str
    controller: str
    n: int
    seeds: tuple[str, ...]
    mean: dict[str, float]
    std: dict[str, float]
    ranks: dict[str, int]

    def to_dict(self) -> dict[str, Any]:
        return {'scenario': self.scenario, 'controller': self.controller, 'n': self.n, 'seeds': list(self.seeds),
                'mean': {k: _json(v) for k, v in self.mean.items()},
                'std': {k: _json(v) for k, v in self.std.items()}, 'ranks': dict(self.ranks)}


@dataclass(frozen=True)
class CrossBagTable:
    """Run rows (input order) and their groups (sorted by scenario, then controller)."""

    rows: tuple[Row, ...]
    groups: tuple[GroupSummary, ...]

    def members(self, group: GroupSummary) -> list[Row]:
        """The run rows of ``group``, in input order."""
        return [r for r in self.rows if (r.scenario, r.controller) == (group.scenario, group.controller)]

    def to_dict(self) -> dict[str, Any]:
        return {
            'metrics': list(group_metrics()),
            'rank_directions': {k: f'{d} is better' for k, d in rank_directions().items()},
            'rows': [{'source': r.bag, 'scenario': r.scenario, 'controller': r.controller, 'seed': r.seed,
                      'status': r.status, 'follower': r.follower, **{k: _json(v) for k, v in r.values.items()}}
                     for r in self.rows],
            'groups': [g.to_dict() for g in self.groups],
        }


def _json(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def run_row(score: RunScore, follower: int | None = None) -> Row:
    """The cross-bag row of a scored run: the mean over its scored followers of each metric (``follower``
    None; the row's ``follower`` is then None), or follower ``follower``'s values."""
    chosen = list(score.followers) if follower is None else [follower]
    keys = ('rmse', 'rmse_transient', 'rmse_recovery', 'st1', 'st2', 'st2_max', 'energy_u2', 'energy_l2',
            'peak_error')
    values = {k: _mean([to_float(getattr(score.followers[i], k)) for i in chosen]) for k in keys}
    values['sync_max'] = to_float(score.sync.max_error) if score.sync is not None else math.nan
    values['sync_rms'] = to_float(score.sync.rms_error) if score.sync is not None else math.nan
    for k in ('chattering', 'saturation_share', 'clipped_share', 'events'):
        values[k] = _mean([to_float(score.details[i].scalars().get(k)) if i in score.details else math.nan
                           for i in chosen])
    for metric in computed_in('cross_bag'):
        values[metric.name] = _mean([to_float(score.computed.get(i, {}).get(metric.name)) for i in chosen])
    return Row(score.source, score.scenario, score.controller, score.seed, score.status, follower,
               {k: values[k] for k in group_metrics()})


def _mean(values: Sequence[float]) -> float:
    return math.fsum(values) / len(values) if values else math.nan


def rank_values(values: Sequence[float], direction: str = 'lower') -> list[int]:
    """Competition ranks (1 = best; ties share the rank, e.g. 1, 1, 3); NaN ranks after every number."""
    if direction not in ('lower', 'higher'):
        raise ValueError(f"direction must be 'lower' or 'higher', got {direction!r}")
    sign = 1.0 if direction == 'lower' else -1.0
    keys = [(1, 0.0) if math.isnan(v) else (0, sign * v) for v in values]
    return [1 + sum(1 for other in keys if other < key) for key in keys]


def group_runs(rows: Iterable[Row]) -> CrossBagTable:
    """Group run rows by (scenario, controller), summarize each group and rank groups per scenario."""
    rows = tuple(rows)
    partial = sorted(seed_groups(rows, ('scenario', 'controller'), group_metrics()), key=lambda g: g.key)
    ranked = rank_directions()
    groups = []
    for scenario in sorted({g.key[0] for g in partial}):
        same = [g for g in partial if g.key[0] == scenario]
        ranks: list[dict[str, int]] = [{} for _ in same]
        for metric, direction in ranked.items():
            for slot, r in zip(ranks, rank_values([g.mean[metric] for g in same], direction)):
                slot[metric] = r
        for g, rk in zip(same, ranks):
            groups.append(GroupSummary(g.key[0], g.key[1], g.n, tuple(m.seed for m in g.members), g.mean, g.std, rk))
    return CrossBagTable(rows, tuple(groups))
