"""The tables and figures of ``hydrosync score``: per-follower rows, cross-bag groups, CSV, Markdown, text.

:func:`score_bags` scores bags with the settings each bag records (or the ones given) and returns
:class:`ScoreTables`, whose methods give every output of the command as text (or write the
figures). For example::

    tables = score_bags(['runs/s0', 'runs/s0_pid'])
    print(tables.text())
    Path('scores.csv').write_text(tables.csv())
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from ...core import metrics
from ...core.errors import ConfigError
from ...core.metrics.table import names_in
from ..tables.cells import csv_table, md_table, mean_std_text, sig
from ..tables.rows import Row
from .group import CrossBagTable, group_definitions, group_metrics, group_runs, rank_directions, run_row
from .score import RunScore, ScoreSettings, format_details, format_table, score_trace
from .trace import RunTrace

__all__ = ['FOLLOWER_COLUMNS', 'GROUP_ID_COLUMNS', 'TEXT_GROUP_METRICS', 'ScoreTables', 'ScoredBag', 'cross_rows',
           'definitions', 'follower_columns', 'follower_rows', 'format_cross', 'groups_csv_path', 'score_bags',
           'text_group_metrics', 'to_markdown', 'write_plots', 'write_text']

_FOLLOWER_ID_COLUMNS = ('bag', 'scenario', 'controller', 'seed', 'status', 'follower', 'evaluated', 'n_samples')


def follower_columns() -> tuple[str, ...]:
    """Columns of the per-follower CSV and Markdown (one row per bag and follower), in order: the row's
    key, then the metric table's ``follower`` view."""
    return (*_FOLLOWER_ID_COLUMNS, *names_in('follower'))


def text_group_metrics() -> tuple[str, ...]:
    """Metrics of the cross-bag table in the text output (the ``cross_bag_text`` view; all of the
    cross-bag metrics go to CSV, Markdown and JSON)."""
    return names_in('cross_bag_text')


#: The built-in :func:`follower_columns`.
FOLLOWER_COLUMNS: tuple[str, ...] = (*_FOLLOWER_ID_COLUMNS, *names_in('follower', builtin=True))
#: Leading columns of the cross-bag CSV (``<stem>_groups.csv``); the metric columns follow.
GROUP_ID_COLUMNS: tuple[str, ...] = ('stat', 'scenario', 'controller', 'seed', 'n', 'bag')
#: The built-in :func:`text_group_metrics`.
TEXT_GROUP_METRICS: tuple[str, ...] = names_in('cross_bag_text', builtin=True)


def definitions() -> dict[str, str]:
    """Every metric definition: the metric table's and the cross-bag statistics."""
    return {**metrics.table.definitions(), **group_definitions()}


@dataclass(frozen=True)
class ScoredBag:
    """One scored bag: the path it was read from, its trace and its scores."""

    bag: Path
    trace: RunTrace
    score: RunScore


def score_bags(
    bags: Sequence[str | Path],
    *,
    followers: Sequence[int] | None = None,
    eps: float | None = None,
    t_w: float | None = None,
    t_d: float | None = None,
    st2_variant: str = 'first_entry',
    group: bool = False,
) -> ScoreTables:
    """Score every bag and build the tables.

    Args:
        bags: bag directories or ``.mcap`` files.
        followers: 1-based followers to score (default: every one).
        eps: tolerance band [position unit]; t_w: dwell window [s]; t_d: disturbance instant [s].
            Each defaults to the value the bag records (the scenario's ``metrics``), else the
            ``core.metrics`` default.
        st2_variant: one of ``metrics.ST2_VARIANTS``.
        group: build the cross-bag table also for a single bag.

    Raises:
        ConfigError: a bag cannot be read or scored (nothing is returned then).
    """
    from .bagtrace import trace_from_bag

    scored = []
    for bag in bags:
        trace = trace_from_bag(bag)
        cfg = trace.metrics_config
        settings = ScoreSettings(
            eps=eps if eps is not None else float(cfg.get('eps', metrics.DEFAULT_EPS)),
            t_w=t_w if t_w is not None else float(cfg.get('t_w', metrics.DEFAULT_T_W)),
            t_d=t_d if t_d is not None else float(cfg.get('t_d', metrics.DEFAULT_T_D)),
            st2_variant=st2_variant,
        )
        chosen = list(followers) if followers else None
        scored.append(ScoredBag(Path(bag), trace, score_trace(trace, settings, chosen)))
    scores = [s.score for s in scored]
    cross = group_runs(run_row(s) for s in scores) if len(scores) > 1 or group else None
    return ScoreTables(tuple(scored), cross)


@dataclass(frozen=True)
class ScoreTables:
    """Scored bags and, with several bags (or on request), their cross-bag table."""

    scored: tuple[ScoredBag, ...]
    cross: CrossBagTable | None

    @property
    def scores(self) -> list[RunScore]:
        return [s.score for s in self.scored]

    def text(self, *, per_bag: bool = True) -> str:
        """The plain-text output: per bag its table and details (``per_bag``), then the cross-bag table."""
        parts = []
        if per_bag:
            for score in self.scores:
                parts.append(format_table(score) + '\n')
                details = format_details(score)
                if details:
                    parts.append(details + '\n')
                parts.append('\n')
        if self.cross is not None:
            parts.append(format_cross(self.cross) + '\n')
            measured = measured_bags(self.scores)
            if measured:
                parts.append(measured + '\n')
        return ''.join(parts)

    def json(self) -> str:
        """Every run's scores, the definitions and the cross-bag table (NaN as null)."""
        payload: dict[str, Any] = {'definitions': definitions(), 'runs': [s.to_dict() for s in self.scores]}
        if self.cross is not None:
            payload['cross_bag'] = self.cross.to_dict()
        return json.dumps(payload, indent=2, allow_nan=False) + '\n'

    def csv(self) -> str:
        """One row per (bag, follower), :func:`follower_columns`."""
        return csv_table(follower_columns(), follower_rows(self.scores))

    def groups_csv(self) -> str | None:
        """The cross-bag table (None without one): :data:`GROUP_ID_COLUMNS`, then the group metrics."""
        if self.cross is None:
            return None
        return csv_table((*GROUP_ID_COLUMNS, *group_metrics()), cross_rows(self.cross))

    def markdown(self) -> str:
        return to_markdown(self.scores, self.cross)

    def plots(self, out_dir: str | Path) -> list[Path]:
        """Write the figures of every bag into ``out_dir`` (see :func:`write_plots`)."""
        return write_plots(Path(out_dir), self.scored)


def groups_csv_path(path: str | Path) -> Path:
    """Where the cross-bag CSV of per-follower CSV ``path`` goes: ``<stem>_groups<suffix>``."""
    p = Path(path)
    return p.with_name(f'{p.stem}_groups{p.suffix or ".csv"}')


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8), creating the parent directory.

    Raises:
        ConfigError: the file cannot be written.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding='utf-8')
    except OSError as exc:
        raise ConfigError(f'cannot write {path}: {exc.strerror or exc}') from None


# --------------------------------------------------------------------------------------------
# rows
# --------------------------------------------------------------------------------------------


def follower_rows(scores: Sequence[RunScore]) -> list[Row]:
    """One row per (bag, follower) with the :func:`follower_columns` (None: not applicable), then, for
    a run of several followers, a ``mean`` and a ``worst`` row of its primary metrics."""
    columns = follower_columns()[6:]  # after the bag, scenario, controller, seed, status and follower of a Row
    rows = []
    for score in scores:
        for i, s in score.followers.items():
            d = score.details.get(i)
            values: dict[str, Any] = {'evaluated': int(i == score.evaluated), 'n_samples': s.n_samples,
                                      'settled_at_td': s.settled_at_td, 'st2_reason': s.st2_reason}
            for k in ('rmse', 'rmse_transient', 'rmse_recovery', 'st1', 'st2', 'st2_max', 'energy_u2', 'energy_l2',
                      'peak_error', 'peak_time'):
                values[k] = float(getattr(s, k))
            check = score.reaching.get(i)
            if check is not None:
                values.update(reaching_time=check.reaching_time, reaching_bound=check.reaching_bound,
                              reaching_bound_nominal=check.reaching_bound_nominal)
            values.update(d.scalars() if d is not None else {})
            if score.realtime:  # realtime runs: the run's late share, this follower's centred steps
                values['late_share'] = score.realtime['late_share']
                centred = score.realtime['centred']
                values['centred_steps'] = centred[i - 1] if i <= len(centred) else None
            values['sync_max'] = score.sync.max_error if score.sync is not None else None
            values['sync_rms'] = score.sync.rms_error if score.sync is not None else None
            values['injection_times'] = list(s.injection_times)
            values['st2_per_injection'] = list(s.st2_per_injection)
            values['peak_per_injection'] = [p.value for p in d.peak_per_injection] if d is not None else []
            values['chattering_per_channel'] = list(d.chattering.per_channel) if d is not None else []
            values.update(score.computed.get(i, {}))
            rows.append(Row(score.source, score.scenario, score.controller, score.seed, score.status, i,
                            {k: values.get(k) for k in columns}))
        if len(score.followers) > 1:
            for label, stats in (('mean', score.mean), ('worst', score.worst)):
                values = {k: stats.get(k) for k in columns if k in stats}
                rows.append(Row(score.source, score.scenario, score.controller, score.seed, score.status, label,
                                {k: values.get(k) for k in columns}))
    return rows


def cross_rows(cross: CrossBagTable) -> list[Row]:
    """Rows of the cross-bag CSV: per group its runs, then ``mean``, ``std`` and rank rows."""
    out = []
    for g in cross.groups:
        out.extend(Row(r.bag, r.scenario, r.controller, r.seed, values=r.values) for r in cross.members(g))
        seeds = ';'.join(g.seeds)
        for stat, values in (('mean', g.mean), ('std', g.std)):
            out.append(Row('', g.scenario, g.controller, seeds, values=values, stat=stat, n=g.n))
        out.append(Row('', g.scenario, g.controller, seeds, values={k: g.ranks.get(k) for k in group_metrics()},
                       stat='rank_lower_is_better', n=g.n))
    return out


# --------------------------------------------------------------------------------------------
# Markdown and text
# --------------------------------------------------------------------------------------------


def measured_bags(scores: Sequence[RunScore]) -> str:
    """The line naming the bags scored from their measured states (empty if none)."""
    bags = [s.source for s in scores if s.measured]
    return (f'measured (no plant_state: states from joint_states, input = command): {", ".join(bags)}'
            if bags else '')


def to_markdown(scores: Sequence[RunScore], cross: CrossBagTable | None) -> str:
    """The per-follower table, per-pair synchronization, and the cross-bag tables when present."""
    lines = ['# hydrosync score', '', '## Scores per bag and follower', '',
             'Definitions: `hydrosync score --explain`. NaN: undefined (e.g. never settled); –: not applicable.', '']
    rows = follower_rows(scores)
    added = tuple(c for c in follower_columns() if c not in FOLLOWER_COLUMNS)  # metrics of other packages
    ident = FOLLOWER_COLUMNS[:FOLLOWER_COLUMNS.index('rmse')]
    paper = (*FOLLOWER_COLUMNS[FOLLOWER_COLUMNS.index('rmse'):FOLLOWER_COLUMNS.index('saturation_limit')], *added)
    rest = FOLLOWER_COLUMNS[FOLLOWER_COLUMNS.index('saturation_limit'):FOLLOWER_COLUMNS.index('injection_times')]
    lists = FOLLOWER_COLUMNS[FOLLOWER_COLUMNS.index('injection_times'):]
    lines += md_table((*ident, *paper), [[r[c] for c in (*ident, *paper)] for r in rows])
    lines += ['', '## Actuator, events, synchronization and pressures per bag and follower', '']
    lines += md_table(('bag', 'follower', *rest), [[r[c] for c in ('bag', 'follower', *rest)] for r in rows])
    lines += ['', '## Per injection and per input channel', '']
    lines += md_table(('bag', 'follower', *lists), [[r[c] for c in ('bag', 'follower', *lists)] for r in rows])
    pairs = [(s.source, i, j, mx, rms) for s in scores for i, j, mx, rms in s.sync_pairs()]
    if pairs:
        lines += ['', '## Synchronization per follower pair', '']
        lines += md_table(('bag', 'pair', 'max', 'rms'), [(b, f'{i}-{j}', mx, rms) for b, i, j, mx, rms in pairs])
    if cross is not None:
        keys = group_metrics()
        lines += ['', '## Runs', '']
        lines += md_table(('scenario', 'controller', 'seed', 'bag', *keys),
                          [(r.scenario, r.controller, r.seed, r.bag, *(r.values[k] for k in keys))
                           for r in cross.rows])
        measured = measured_bags(scores)
        if measured:
            lines += ['', measured + '.']
        lines += ['', '## Groups: mean ± std over seeds', '']
        lines += md_table(('scenario', 'controller', 'n', *keys),
                          [(g.scenario, g.controller, g.n,
                            *(mean_std_text(g.mean[k], g.std[k]) for k in keys)) for g in cross.groups])
        ranked = rank_directions()
        lines += ['', '## Ranks within each scenario', '',
                  f'Rank 1 = best group mean; {_better(ranked)}; NaN ranks last.', '']
        lines += md_table(('scenario', 'controller', *(f'{k} ({d})' for k, d in ranked.items())),
                          [(g.scenario, g.controller, *(g.ranks[k] for k in ranked)) for g in cross.groups])
    return '\n'.join(lines) + '\n'


def _better(ranked: dict[str, str]) -> str:
    """``lower is better for every ranked metric``, naming those better higher when there are both."""
    ways = sorted(set(ranked.values()))
    if len(ways) <= 1:
        return f'{ways[0] if ways else "lower"} is better for every ranked metric'
    higher = [k for k, d in ranked.items() if d == 'higher']
    return f'lower is better for every ranked metric but {", ".join(higher)} (higher is better)'


def format_cross(cross: CrossBagTable) -> str:
    """Plain-text cross-bag table: runs, then per group mean ± std and ranks (1 = best)."""
    keys = text_group_metrics()
    width = 11
    head = f'{"scenario":<10} {"controller":<10} {"seed":>6}  ' + ' '.join(f'{k:>{width}}' for k in keys)
    lines = ['cross-bag table (mean over the followers of each run)', head, '-' * len(head)]

    def cells(values: dict[str, float]) -> str:
        return ' '.join(f'{sig(values[k], 5):>{width}}' for k in keys)

    for g in cross.groups:
        for r in cross.members(g):
            lines.append(f'{r.scenario:<10} {r.controller:<10} {r.seed:>6}  ' + cells(r.values))
        lines.append(f'{g.scenario:<10} {g.controller:<10} {"mean":>6}  ' + cells(g.mean))
        if g.n > 1:
            lines.append(f'{"":<10} {"":<10} {"std":>6}  ' + cells(g.std))
        ranks = [f'#{g.ranks[k]}' if k in g.ranks else '' for k in keys]
        lines.append(f'{"":<10} {"":<10} {"rank":>6}  ' + ' '.join(f'{c:>{width}}' for c in ranks))
    lines.append(f'mean and sample std (ddof 1) over the seeds of each (scenario, controller); rank of the mean '
                 f'within the scenario, 1 = best, {_better(rank_directions())}')
    return '\n'.join(lines)


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------


def write_plots(out_dir: Path, scored: Sequence[ScoredBag]) -> list[Path]:
    """Figures of every bag and, with several bags, the overlay of the follower-1 errors."""
    from .plots import plot_error_overlay, plot_run
    from .score import plant_units, scenario_config

    paths: list[Path] = []
    stems: dict[str, int] = {}
    kinds = []
    for s in scored:
        name = s.bag.stem if s.bag.suffix == '.mcap' else s.bag.name
        stems[name] = stems.get(name, 0) + 1
        stem = name if stems[name] == 1 else f'{name}_{stems[name]}'
        kind = str((scenario_config(s.trace) or {}).get('plant', {}).get('kind', ''))
        kinds.append(kind)
        paths += plot_run(out_dir, stem, s.trace, s.score, kind)
    if len(scored) > 1:
        series = {}
        for s in scored:
            label = f'{s.score.scenario} / {s.score.controller} / seed {s.score.seed}'
            if label in series:
                label = f'{label} ({s.bag})'
            series[label] = (s.trace.t, s.trace.followers[0].position - s.trace.reference)
        injections = {tuple(t for t in s.trace.injection_times if t >= 0) for s in scored}
        unit = plant_units(kinds[0])[0] if len(set(kinds)) == 1 else ''
        paths.append(plot_error_overlay(out_dir / 'overlay_errors.png', series, eps=scored[0].score.settings.eps,
                                        injections=injections.pop() if len(injections) == 1 else (), unit=unit))
    return paths
