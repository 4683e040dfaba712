"""Seed groups: runs that differ only in their seed, with the mean and sample std of their values.

One implementation serves the comparison (:func:`summarize`, groups by gain set, scenario and
controller) and the cross-bag table of ``hydrosync score`` (:func:`~.group.group_runs`, groups by
scenario and controller). :class:`ComparisonResult` holds a comparison's rows and reads its
summary back.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ...core.errors import ConfigError
from .cells import is_finite, to_float
from .rows import WALL_COLUMN, Row, metric_fields

__all__ = ['BOOTSTRAP_RESAMPLES', 'COMPARISON_KEY', 'ComparisonResult', 'SeedGroup', 'bootstrap_ci', 'group_by',
           'mean_std', 'merge_results', 'seed_groups', 'separated', 'summarize']

#: Resamples of the bootstrap confidence intervals (fixed stream: the intervals are reproducible).
BOOTSTRAP_RESAMPLES = 4000

#: Columns that make a comparison's seed group.
COMPARISON_KEY = ('gains', 'scenario', 'controller')


def mean_std(values: Sequence[Any]) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof 1) of ``values``.

    Both are NaN if any value is NaN (or not a number) or there is none; the std is NaN with a
    single value.
    """
    vals = np.array([to_float(v) for v in values], dtype=float)
    if vals.size == 0 or np.any(np.isnan(vals)):
        return math.nan, math.nan
    mean = float(np.mean(vals))
    std = float(np.std(vals, ddof=1)) if vals.size >= 2 else math.nan
    return mean, std


def bootstrap_ci(values: Sequence[Any], level: float = 0.95, resamples: int = BOOTSTRAP_RESAMPLES,
                 seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``values`` at ``level`` (NaN, NaN) if any value is
    NaN or there are fewer than 2. The resampling stream is fixed by ``seed``."""
    vals = np.array([to_float(v) for v in values], dtype=float)
    if vals.size < 2 or np.any(np.isnan(vals)):
        return math.nan, math.nan
    idx = np.random.default_rng(seed).integers(0, vals.size, size=(resamples, vals.size))
    means = vals[idx].mean(axis=1)
    tail = 50.0 * (1.0 - level)
    lo, hi = np.percentile(means, [tail, 100.0 - tail])
    return float(lo), float(hi)


def separated(a: tuple[float, float], b: tuple[float, float]) -> int:
    """-1 if interval ``a`` lies wholly below ``b``, 1 if above, 0 if they overlap (or one is NaN)."""
    if any(math.isnan(v) for v in (*a, *b)):
        return 0
    return -1 if a[1] < b[0] else (1 if a[0] > b[1] else 0)


def group_by(rows: Iterable[Row], key: Sequence[str]) -> list[tuple[tuple[Any, ...], list[Row]]]:
    """Rows by the values of the ``key`` columns: groups in order of first appearance, rows in order."""
    out: dict[tuple[Any, ...], list[Row]] = {}
    for r in rows:
        out.setdefault(tuple(r[k] for k in key), []).append(r)
    return list(out.items())


@dataclass(frozen=True)
class SeedGroup:
    """Rows of one key, with the mean and sample std of each column (see :func:`mean_std`)."""

    key: tuple[Any, ...]
    members: tuple[Row, ...]
    mean: dict[str, float]
    std: dict[str, float]

    @property
    def n(self) -> int:
        return len(self.members)


def seed_groups(rows: Iterable[Row], key: Sequence[str], columns: Sequence[str], *,
                sort_by: str | None = None) -> list[SeedGroup]:
    """Rows grouped by ``key`` (order of first appearance), with statistics of ``columns``.

    Members keep the row order, or are sorted by column ``sort_by``.
    """
    out = []
    for k, members in group_by(rows, key):
        if sort_by is not None:
            members = sorted(members, key=lambda r: r[sort_by])
        stats = {c: mean_std([r.get(c) for r in members]) for c in columns}
        out.append(SeedGroup(k, tuple(members), {c: s[0] for c, s in stats.items()},
                             {c: s[1] for c, s in stats.items()}))
    return out


def summarize(run_rows: Sequence[Row | Mapping[str, Any]]) -> list[Row]:
    """Per-run rows of a comparison, each seed group sorted by seed and followed, when it has more
    than one run, by its ``mean`` and ``std`` rows and the bounds of the bootstrap 95 % interval of
    the mean (``ci_low``, ``ci_high``) (``seed``: ``'first-last'``)."""
    rows = [r if isinstance(r, Row) else Row.from_mapping(r) for r in run_rows]
    out: list[Row] = []
    columns = (*metric_fields(), WALL_COLUMN.name)
    for g in seed_groups(rows, COMPARISON_KEY, columns, sort_by='seed'):
        out.extend(g.members)
        if g.n < 2:
            continue
        gains, scenario, controller = g.key
        seeds = f'{g.members[0].seed}-{g.members[-1].seed}'
        statuses = sorted({r.status for r in g.members})
        status = statuses[0] if len(statuses) == 1 else 'mixed: ' + ', '.join(statuses)
        cis = {c: bootstrap_ci([r.get(c) for r in g.members]) for c in columns}
        for stat, values in (('mean', g.mean), ('std', g.std), ('ci_low', {c: v[0] for c, v in cis.items()}),
                             ('ci_high', {c: v[1] for c, v in cis.items()})):
            out.append(Row('', scenario, controller, seeds, status, values=dict(values), gains=gains, stat=stat,
                           n=g.n))
    return out


@dataclass
class ComparisonResult:
    """Rows of a comparison and what was skipped.

    Attributes:
        rows: per-run rows (``stat = 'run'``) followed, per seed group, by ``mean`` and ``std`` rows.
        skipped: ``{gains, scenario, controller, reason}`` of every combination not run.
        info: name, config source, command, jobs, total wall time, scenarios, gain sets.
    """

    rows: list[Row]
    skipped: list[dict[str, str]]
    info: dict[str, Any]

    def runs(self) -> list[Row]:
        return [r for r in self.rows if r.stat == 'run']

    def summary(self) -> list[Row]:
        """One row per (gains, scenario, controller): the run itself, or the mean row (``std`` and
        ``finite`` set)."""
        out = []
        columns = metric_fields()
        for _, group in group_by(self.rows, COMPARISON_KEY):
            runs = [r for r in group if r.stat == 'run']
            if len(runs) == 1:
                out.append(runs[0])
                continue
            mean = next(r for r in group if r.stat == 'mean')
            std = next(r for r in group if r.stat == 'std')
            low = next((r for r in group if r.stat == 'ci_low'), None)
            high = next((r for r in group if r.stat == 'ci_high'), None)
            finite = {k: sum(1 for r in runs if is_finite(r.get(k))) for k in columns}
            out.append(Row(mean.bag, mean.scenario, mean.controller, mean.seed, mean.status, mean.follower,
                           mean.values, mean.gains, mean.stat, mean.n, std=std, finite=finite, ci_low=low,
                           ci_high=high))
        return out

    def lookup(self, gains: str, scenario: str, controller: str) -> Row | None:
        for r in self.summary():
            if (r.gains, r.scenario, r.controller) == (gains, scenario, controller):
                return r
        return None


def merge_results(results: Sequence[ComparisonResult]) -> ComparisonResult:
    """One result from several (e.g. two gain sets run separately); a repeated row key is refused."""
    if len(results) == 1:
        return results[0]
    rows, skipped, seen = [], [], set()
    for res in results:
        for r in res.rows:
            key = (r.gains, r.scenario, r.controller, str(r.seed), r.stat)
            if key in seen:
                raise ConfigError(f'results overlap: {key[0]} {key[1]} {key[2]} seed {key[3]} appears twice')
            seen.add(key)
            rows.append(r)
        skipped.extend(res.skipped)
    info = dict(results[0].info)
    info['wall_time_s'] = sum(float(r.info.get('wall_time_s') or 0.0) for r in results)
    if all(r.info.get('cpu_time_s') is not None for r in results):
        info['cpu_time_s'] = sum(float(r.info['cpu_time_s']) for r in results)
    info['n_runs'] = sum(int(r.info.get('n_runs') or 0) for r in results)
    info['gain_sets'] = [g for r in results for g in r.info.get('gain_sets', [])]
    names = {s['name'] for s in info.get('scenarios', [])}
    for r in results[1:]:
        for s in r.info.get('scenarios', []):
            if s['name'] not in names:
                info.setdefault('scenarios', []).append(s)
                names.add(s['name'])
    return ComparisonResult(rows, skipped, info)
