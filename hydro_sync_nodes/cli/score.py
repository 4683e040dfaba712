"""``hydrosync score BAG...``: the paper's metrics for recorded runs, tables, cross-bag groups and figures."""
from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from ..core import metrics
from ..core.errors import ConfigError
from .common import EXIT_BAD_INPUT, EXIT_OK, error

if TYPE_CHECKING:
    from ..evaluation.group import CrossBagTable
    from ..evaluation.score import RunScore
    from ..evaluation.trace import RunTrace

#: Columns of ``--csv`` / ``--md`` (one row per bag and follower), in order.
FOLLOWER_COLUMNS: tuple[str, ...] = (
    'bag', 'scenario', 'controller', 'seed', 'status', 'follower', 'evaluated', 'n_samples',
    'rmse', 'st1', 'st2', 'st2_max', 'energy_u2', 'energy_l2', 'peak_error', 'peak_time',
    'saturation_limit', 'saturation_share', 'clipped_share', 'chattering', 'chattering_command', 'events',
    'sync_max', 'sync_rms', 'pressure_peak', 'time_at_supply', 'time_at_tank', 'time_at_pressure_limit',
    'injection_times', 'st2_per_injection', 'peak_per_injection', 'chattering_per_channel',
)
#: Leading columns of the cross-bag CSV (``<stem>_groups.csv``); the metric columns follow.
GROUP_ID_COLUMNS: tuple[str, ...] = ('stat', 'scenario', 'controller', 'seed', 'n', 'bag')
#: Metrics of the cross-bag table in the text output (all of them go to CSV, Markdown and JSON).
TEXT_GROUP_METRICS: tuple[str, ...] = ('rmse', 'st1', 'st2', 'st2_max', 'energy_u2', 'peak_error', 'sync_rms',
                                       'chattering')


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'score',
        help='score recorded bags (RMSE, ST1, ST2, energy, peak and sync errors, saturation, chattering)',
        description='Score one or more bags from `hydrosync sim` or `hydrosync run`. The band, dwell window '
        'and disturbance instant default to the values recorded in the bag (the scenario\'s metrics section). '
        'With several bags a cross-bag table follows: one row per run, mean and std over the seeds of each '
        '(scenario, controller) group, and the rank of each group within its scenario (1 = best).',
    )
    p.add_argument('bags', nargs='*', type=Path, metavar='BAG', help='bag directory or .mcap file')
    p.add_argument('--json', type=Path, metavar='FILE', help='write the scores (and definitions) as JSON')
    p.add_argument('--csv', type=Path, metavar='FILE',
                   help='write one row per (bag, follower); the cross-bag table goes to FILE_groups.csv')
    p.add_argument('--md', type=Path, metavar='FILE', help='write the tables as Markdown')
    p.add_argument('--plot', type=Path, metavar='DIR', help='write PNG figures of every bag into DIR')
    p.add_argument('--group', action='store_true',
                   help='print only the cross-bag table (also for a single bag), not the per-bag tables')
    p.add_argument('--follower', type=int, action='append', metavar='I',
                   help='score only follower I (1-based; repeatable)')
    p.add_argument('--td', type=float, metavar='T', help='disturbance instant for ST1/ST2 [s]')
    p.add_argument('--eps', type=float, metavar='E', help='tolerance band [same unit as the positions]')
    p.add_argument('--tw', type=float, metavar='W', help='dwell window [s]')
    p.add_argument('--st2-variant', choices=metrics.ST2_VARIANTS, default='first_entry',
                   help='ST2 measured from the injection instant (first_entry) or the first exit from the band')
    p.add_argument('--explain', action='store_true', help='print the metric definitions and exit')
    p.set_defaults(func=run)


def definitions() -> dict[str, str]:
    """Every metric definition: the core metrics and the cross-bag statistics."""
    from ..evaluation.group import GROUP_DEFINITIONS

    return {**metrics.METRIC_DEFINITIONS, **GROUP_DEFINITIONS}


def run(args: argparse.Namespace) -> int:
    from ..evaluation.bagtrace import trace_from_bag
    from ..evaluation.group import group_runs, run_row
    from ..evaluation.score import ScoreSettings, format_details, format_table, score_trace

    if args.explain:
        for name, text in definitions().items():
            print(f'{name}:\n  {text}\n')
        return EXIT_OK
    if not args.bags:
        error('score needs at least one BAG (or --explain)')
        return EXIT_BAD_INPUT
    for flag, value, strict in (('eps', args.eps, True), ('tw', args.tw, False), ('td', args.td, False)):
        if value is not None and (not math.isfinite(value) or value < 0 or (strict and value == 0)):
            error(f'--{flag} must be a finite number {"> 0" if strict else ">= 0"}, got {value}')
            return EXIT_BAD_INPUT
    if args.plot is not None and args.plot.exists() and not args.plot.is_dir():
        raise ConfigError(f'--plot {args.plot}: exists and is not a directory')
    scored: list[tuple[Path, RunTrace, RunScore]] = []
    for bag in args.bags:
        trace = trace_from_bag(bag)
        cfg = trace.metrics_config
        settings = ScoreSettings(
            eps=args.eps if args.eps is not None else float(cfg.get('eps', metrics.DEFAULT_EPS)),
            t_w=args.tw if args.tw is not None else float(cfg.get('t_w', metrics.DEFAULT_T_W)),
            t_d=args.td if args.td is not None else float(cfg.get('t_d', metrics.DEFAULT_T_D)),
            st2_variant=args.st2_variant,
        )
        scored.append((bag, trace, score_trace(trace, settings, args.follower)))
    scores = [s for _, _, s in scored]
    cross = group_runs(run_row(s) for s in scores) if len(scores) > 1 or args.group else None
    if not args.group:
        for score in scores:
            print(format_table(score))
            details = format_details(score)
            if details:
                print(details)
            print()
    if cross is not None:
        print(format_cross(cross))
    if args.json:
        payload: dict[str, Any] = {'definitions': definitions(), 'runs': [s.to_dict() for s in scores]}
        if cross is not None:
            payload['cross_bag'] = cross.to_dict()
        _write(args.json, json.dumps(payload, indent=2, allow_nan=False) + '\n')
        print(f'scores written to {args.json}', file=sys.stderr)
    if args.csv:
        _write(args.csv, to_csv(FOLLOWER_COLUMNS, follower_rows(scores)))
        written = [args.csv]
        if cross is not None:
            path = args.csv.with_name(f'{args.csv.stem}_groups{args.csv.suffix or ".csv"}')
            _write(path, to_csv((*GROUP_ID_COLUMNS, *cross_metrics()), cross_rows(cross)))
            written.append(path)
        print(f'CSV written to {", ".join(map(str, written))}', file=sys.stderr)
    if args.md:
        _write(args.md, to_markdown(scores, cross))
        print(f'Markdown written to {args.md}', file=sys.stderr)
    if args.plot is not None:
        paths = write_plots(args.plot, scored)
        print(f'{len(paths)} figures written to {args.plot}', file=sys.stderr)
    return EXIT_OK


def _write(path: Path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding='utf-8')
    except OSError as exc:
        raise ConfigError(f'cannot write {path}: {exc.strerror or exc}') from None


# --------------------------------------------------------------------------------------------
# rows and cells
# --------------------------------------------------------------------------------------------


def cross_metrics() -> tuple[str, ...]:
    from ..evaluation.group import GROUP_METRICS

    return GROUP_METRICS


def follower_rows(scores: Sequence[RunScore]) -> list[dict[str, Any]]:
    """One dict per (bag, follower) with the :data:`FOLLOWER_COLUMNS` (None: not applicable)."""
    rows = []
    for score in scores:
        for i, s in score.followers.items():
            d = score.details.get(i)
            row: dict[str, Any] = {
                'bag': score.source, 'scenario': score.scenario, 'controller': score.controller, 'seed': score.seed,
                'status': score.status, 'follower': i, 'evaluated': int(i == score.evaluated),
                'n_samples': s.n_samples,
            }
            for k in ('rmse', 'st1', 'st2', 'st2_max', 'energy_u2', 'energy_l2', 'peak_error', 'peak_time'):
                row[k] = float(getattr(s, k))
            row.update(d.scalars() if d is not None else {})
            row['sync_max'] = score.sync.max_error if score.sync is not None else None
            row['sync_rms'] = score.sync.rms_error if score.sync is not None else None
            row['injection_times'] = list(s.injection_times)
            row['st2_per_injection'] = list(s.st2_per_injection)
            row['peak_per_injection'] = [p.value for p in d.peak_per_injection] if d is not None else []
            row['chattering_per_channel'] = list(d.chattering.per_channel) if d is not None else []
            rows.append({k: row.get(k) for k in FOLLOWER_COLUMNS})
    return rows


def cross_rows(cross: CrossBagTable) -> list[dict[str, Any]]:
    """Rows of the cross-bag CSV: per group its runs, then ``mean``, ``std`` and rank rows."""
    from ..evaluation.group import GROUP_METRICS

    out = []
    for g in cross.groups:
        members = [r for r in cross.rows if (r.scenario, r.controller) == (g.scenario, g.controller)]
        for r in members:
            out.append({'stat': 'run', 'scenario': r.scenario, 'controller': r.controller, 'seed': r.seed, 'n': 1,
                        'bag': r.source, **r.values})
        seeds = ';'.join(g.seeds)
        for stat, values in (('mean', g.mean), ('std', g.std)):
            out.append({'stat': stat, 'scenario': g.scenario, 'controller': g.controller, 'seed': seeds, 'n': g.n,
                        'bag': '', **values})
        out.append({'stat': 'rank_lower_is_better', 'scenario': g.scenario, 'controller': g.controller,
                    'seed': seeds, 'n': g.n, 'bag': '', **{k: g.ranks.get(k) for k in GROUP_METRICS}})
    return out


def csv_cell(value: Any) -> str:
    """Repr-stable CSV text: floats as ``repr`` (shortest round trip), NaN as ``nan``, None as empty,
    lists joined with ``;``."""
    if value is None:
        return ''
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, float):
        return 'nan' if math.isnan(value) else repr(value)
    if isinstance(value, (list, tuple)):
        return ';'.join(csv_cell(v) for v in value)
    return str(value)


def to_csv(columns: Sequence[str], rows: Sequence[dict[str, Any]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator='\n')
    writer.writerow(columns)
    for row in rows:
        writer.writerow([csv_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def md_cell(value: Any) -> str:
    """Markdown text: floats to 6 significant digits, NaN as ``NaN``, None as ``–``."""
    if value is None:
        return '–'
    if isinstance(value, bool):
        return 'yes' if value else ''
    if isinstance(value, float):
        return 'NaN' if math.isnan(value) else format(value, '.6g')
    if isinstance(value, (list, tuple)):
        return ', '.join(md_cell(v) for v in value) or '–'
    return str(value).replace('|', '\\|')


def _md_table(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    lines += ['| ' + ' | '.join(md_cell(v) for v in row) + ' |' for row in rows]
    return lines


def to_markdown(scores: Sequence[RunScore], cross: CrossBagTable | None) -> str:
    """The per-follower table, per-pair synchronization, and the cross-bag tables when present."""
    from ..evaluation.group import GROUP_METRICS, RANK_DIRECTIONS

    lines = ['# hydrosync score', '', '## Scores per bag and follower', '',
             'Definitions: `hydrosync score --explain`. NaN: undefined (e.g. never settled); –: not applicable.', '']
    rows = follower_rows(scores)
    ident = FOLLOWER_COLUMNS[:FOLLOWER_COLUMNS.index('rmse')]
    paper = FOLLOWER_COLUMNS[FOLLOWER_COLUMNS.index('rmse'):FOLLOWER_COLUMNS.index('saturation_limit')]
    rest = FOLLOWER_COLUMNS[FOLLOWER_COLUMNS.index('saturation_limit'):FOLLOWER_COLUMNS.index('injection_times')]
    lists = FOLLOWER_COLUMNS[FOLLOWER_COLUMNS.index('injection_times'):]
    lines += _md_table((*ident, *paper), [[r[c] for c in (*ident, *paper)] for r in rows])
    lines += ['', '## Actuator, events, synchronization and pressures per bag and follower', '']
    lines += _md_table(('bag', 'follower', *rest), [[r[c] for c in ('bag', 'follower', *rest)] for r in rows])
    lines += ['', '## Per injection and per input channel', '']
    lines += _md_table(('bag', 'follower', *lists), [[r[c] for c in ('bag', 'follower', *lists)] for r in rows])
    pairs = [(s.source, i, j, mx, rms) for s in scores for i, j, mx, rms in s.sync_pairs()]
    if pairs:
        lines += ['', '## Synchronization per follower pair', '']
        lines += _md_table(('bag', 'pair', 'max', 'rms'), [(b, f'{i}-{j}', mx, rms) for b, i, j, mx, rms in pairs])
    if cross is not None:
        lines += ['', '## Runs', '']
        lines += _md_table(('scenario', 'controller', 'seed', 'bag', *GROUP_METRICS),
                           [(r.scenario, r.controller, r.seed, r.source, *(r.values[k] for k in GROUP_METRICS))
                            for r in cross.rows])
        lines += ['', '## Groups: mean ± std over seeds', '']
        lines += _md_table(('scenario', 'controller', 'n', *GROUP_METRICS),
                           [(g.scenario, g.controller, g.n,
                             *(_mean_std_text(g.mean[k], g.std[k]) for k in GROUP_METRICS)) for g in cross.groups])
        ranked = tuple(RANK_DIRECTIONS)
        lines += ['', '## Ranks within each scenario', '',
                  'Rank 1 = best group mean; lower is better for every ranked metric; NaN ranks last.', '']
        lines += _md_table(('scenario', 'controller', *(f'{k} ({RANK_DIRECTIONS[k]})' for k in ranked)),
                           [(g.scenario, g.controller, *(g.ranks[k] for k in ranked)) for g in cross.groups])
    return '\n'.join(lines) + '\n'


def _mean_std_text(mean: float, std: float) -> str:
    if math.isnan(mean):
        return 'NaN'
    return format(mean, '.6g') if math.isnan(std) else f'{mean:.6g} ± {std:.3g}'


def format_cross(cross: CrossBagTable) -> str:
    """Plain-text cross-bag table: runs, then per group mean ± std and ranks (1 = best, lower is better)."""
    from ..evaluation.group import RANK_DIRECTIONS

    keys = TEXT_GROUP_METRICS
    width = 11
    head = f'{"scenario":<10} {"controller":<10} {"seed":>6}  ' + ' '.join(f'{k:>{width}}' for k in keys)
    lines = ['cross-bag table (evaluated follower of each run)', head, '-' * len(head)]

    def num(v: float) -> str:
        return 'NaN' if not math.isfinite(v) else f'{v:.5g}'

    for g in cross.groups:
        for r in cross.rows:
            if (r.scenario, r.controller) == (g.scenario, g.controller):
                lines.append(f'{r.scenario:<10} {r.controller:<10} {r.seed:>6}  '
                             + ' '.join(f'{num(r.values[k]):>{width}}' for k in keys))
        lines.append(f'{g.scenario:<10} {g.controller:<10} {"mean":>6}  '
                     + ' '.join(f'{num(g.mean[k]):>{width}}' for k in keys))
        if g.n > 1:
            lines.append(f'{"":<10} {"":<10} {"std":>6}  ' + ' '.join(f'{num(g.std[k]):>{width}}' for k in keys))
        ranks = [f'#{g.ranks[k]}' if k in g.ranks else '' for k in keys]
        lines.append(f'{"":<10} {"":<10} {"rank":>6}  ' + ' '.join(f'{c:>{width}}' for c in ranks))
    directions = sorted({d for d in RANK_DIRECTIONS.values()})
    lines.append(f'mean and sample std (ddof 1) over the seeds of each (scenario, controller); rank of the mean '
                 f'within the scenario, 1 = best, {"/".join(directions)} is better for every ranked metric')
    return '\n'.join(lines)


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------


def write_plots(out_dir: Path, scored: Sequence[tuple[Path, RunTrace, RunScore]]) -> list[Path]:
    """Figures of every bag and, with several bags, the overlay of the follower-1 errors."""
    from ..evaluation.plots import plot_error_overlay, plot_run
    from ..evaluation.score import plant_units, scenario_config

    paths: list[Path] = []
    stems: dict[str, int] = {}
    kinds = []
    for bag, trace, score in scored:
        name = bag.stem if bag.suffix == '.mcap' else bag.name
        stems[name] = stems.get(name, 0) + 1
        stem = name if stems[name] == 1 else f'{name}_{stems[name]}'
        kind = str((scenario_config(trace) or {}).get('plant', {}).get('kind', ''))
        kinds.append(kind)
        paths += plot_run(out_dir, stem, trace, score, kind)
    if len(scored) > 1:
        series = {}
        for bag, trace, score in scored:
            label = f'{score.scenario} / {score.controller} / seed {score.seed}'
            if label in series:
                label = f'{label} ({bag})'
            series[label] = (trace.t, trace.followers[0].position - trace.reference)
        injections = {tuple(t for t in tr.injection_times if t >= 0) for _, tr, _ in scored}
        unit = plant_units(kinds[0])[0] if len(set(kinds)) == 1 else ''
        paths.append(plot_error_overlay(out_dir / 'overlay_errors.png', series, eps=scored[0][2].settings.eps,
                                        injections=injections.pop() if len(injections) == 1 else (), unit=unit))
    return paths
