"""Comparison results as files: ``results.csv``, ``results.json`` and ``results.md``.

Rows keep the order of the comparison (gain set, scenario, controller as configured, then seed),
so that two comparisons diff line by line. ``results.csv`` writes floats with ``repr`` (exact;
:mod:`.cells`), ``results.json`` with 6 significant digits (null for NaN), ``results.md`` one
summary table per (gain set, scenario) with the fixed decimals of each metric column.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ...core.errors import ConfigError
from ...core.metrics.table import METRICS, Metric, definitions, metrics_in
from .cells import column_number, csv_table, is_finite
from .rows import METRIC_FIELDS, PER_FOLLOWER_FIELDS, WALL_COLUMN, Row, metric_fields, per_follower_fields
from .summary import ComparisonResult

__all__ = ['COLUMN_HELP', 'COLUMN_LABELS', 'CSV_FIELDS', 'RESULTS_FORMAT', 'column_help', 'column_label',
           'csv_fields', 'format_csv', 'format_json', 'format_markdown', 'json_value', 'read_results', 'result_cell',
           'write_results']


def _csv_columns(metric_columns: Sequence[str], list_columns: Sequence[str]) -> tuple[str, ...]:
    return ('gains', 'scenario', 'controller', 'seed', 'stat', 'n', *metric_columns, WALL_COLUMN.name, 'status', 'bag',
            *list_columns)


def csv_fields() -> tuple[str, ...]:
    """Columns of ``results.csv``, in order: the row's key, the metric columns, wall time, status, bag, lists."""
    return _csv_columns(metric_fields(), per_follower_fields())


def _comparison_column(key: str) -> Metric | None:
    if key == WALL_COLUMN.name:
        return WALL_COLUMN
    metric = METRICS.get(key)
    return metric if metric is not None and 'comparison' in metric.views else None


def column_label(key: str) -> str:
    """Markdown label of comparison column ``key`` (the metric table's label; the key for another column)."""
    column = _comparison_column(key)
    return column.label if column is not None else key


def column_help(key: str) -> str | None:
    """What comparison column ``key`` means (``results.md``, ``results.json``): the metric table's help, else
    its definition; None for a column without either."""
    column = _comparison_column(key)
    return (column.help or column.definition or '') if column is not None else None


#: Columns of the built-in ``results.csv``, in order (:func:`csv_fields` adds the metrics of other packages).
CSV_FIELDS = _csv_columns(METRIC_FIELDS, PER_FOLLOWER_FIELDS)
#: Markdown label and meaning of each built-in metric column and the wall time (the metric table's).
COLUMN_LABELS = {m.name: m.label for m in (*metrics_in('comparison', builtin=True), WALL_COLUMN)}
COLUMN_HELP = {m.name: m.help for m in (*metrics_in('comparison', builtin=True), WALL_COLUMN)}
RESULTS_FORMAT = 'hydro_sync_comparison/1'
#: Significant digits of the floats of ``results.json``.
JSON_DIGITS = 6


def json_value(v: Any) -> Any:
    """Plain JSON data: floats to :data:`JSON_DIGITS` significant digits, non-finite as None."""
    if isinstance(v, float):
        if not math.isfinite(v):
            return None
        return float(f'{v:.{JSON_DIGITS}g}')
    if isinstance(v, (np.floating, np.integer)):
        return json_value(v.item())
    if isinstance(v, Mapping):
        return {str(k): json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_value(x) for x in v]
    return v


def _csv_row(row: Row, columns: Sequence[str]) -> dict[str, Any]:
    """The row's ``results.csv`` cells: ``events`` NaN (a law without events) is not applicable."""
    out = {k: row.get(k, '') for k in columns}
    if isinstance(out['events'], float) and math.isnan(out['events']):
        out['events'] = None
    return out


def format_csv(result: ComparisonResult) -> str:
    columns = csv_fields()
    return csv_table(columns, [_csv_row(r, columns) for r in result.rows])


def format_json(result: ComparisonResult) -> str:
    columns = csv_fields()
    payload = {
        'format': RESULTS_FORMAT,
        'info': json_value(result.info),
        'columns': {k: text for k in columns if (text := column_help(k)) is not None},
        'definitions': definitions(),
        'skipped': result.skipped,
        'rows': [{k: json_value(r.get(k)) for k in columns} for r in result.rows],
    }
    return json.dumps(payload, indent=1, allow_nan=False, ensure_ascii=False) + '\n'


def result_cell(key: str, value: Any, std: Any = None, finite: int | None = None, n: int | None = None) -> str:
    """One Markdown cell of column ``key``: its fixed decimals, ``mean ± std`` for seed groups."""
    if value is None or value == '':
        return '–'
    if key == 'events' and isinstance(value, float) and math.isnan(value):
        return '–'
    if isinstance(value, float) and math.isnan(value):
        return 'NaN' if finite is None or n is None or finite == 0 else f'NaN ({finite}/{n} finite)'
    text = column_number(key, value)
    if std is not None and is_finite(std):
        text += f' ± {column_number(key, std)}'
    return text


def summary_cell(row: Row, key: str) -> str:
    """The :func:`result_cell` of a summary row (:meth:`ComparisonResult.summary`)."""
    std = row.std.get(key) if row.std is not None else None
    return result_cell(key, row.get(key), std, (row.finite or {}).get(key), row.n)


def format_markdown(result: ComparisonResult, *, columns: Sequence[str] | None = None, heading_level: int = 2) -> str:
    """Summary tables: one per (gain set, scenario); seed groups as ``mean ± std (n)``."""
    cols = tuple(columns or (*metric_fields(), WALL_COLUMN.name))
    h = '#' * heading_level
    info = result.info
    lines = [f'{h} Results: {info.get("name", "comparison")}', '']
    if info.get('description'):
        lines += [str(info['description']), '']
    lines += [f'Config `{info.get("config", "")}`; {info.get("n_runs", len(result.runs()))} runs with '
              f'{info.get("jobs", 1)} job(s) in {_fmt_minutes(info.get("wall_time_s"))}. '
              'Metrics: mean over the followers of each run (worst follower and settled share in their '
              'columns); noise-driven scenarios: mean ± sample std over the seeds.', '']
    summary = result.summary()
    order: list[tuple[str, str]] = []
    for r in summary:
        if (r.gains, r.scenario) not in order:
            order.append((r.gains, r.scenario))
    scen_info = {s['name']: s for s in info.get('scenarios', [])}
    for gains, scenario in order:
        rows = [r for r in summary if (r.gains, r.scenario) == (gains, scenario)]
        desc = scen_info.get(scenario, {}).get('description', '')
        seeds = rows[0].seed
        lines += [f'{h}# {scenario}, gains `{gains}`', '']
        if desc:
            lines += [f'{desc} (seed{"s" if isinstance(seeds, str) else ""} {seeds}).', '']
        lines.append('| controller | ' + ' | '.join(column_label(c) for c in cols) + ' | status |')
        lines.append('|---|' + '---:|' * len(cols) + '---|')
        for r in rows:
            lines.append(f'| {r.controller} | ' + ' | '.join(summary_cell(r, c) for c in cols) + f' | {r.status} |')
        skipped = [s for s in result.skipped if (s['gains'], s['scenario']) == (gains, scenario)]
        if skipped:
            lines += [''] + [f'Skipped: `{s["controller"]}` ({s["reason"]}).' for s in skipped]
        lines.append('')
    orphan = [s for s in result.skipped if (s['gains'], s['scenario']) not in order]
    if orphan:
        lines += [f'{h}# Skipped', ''] + [f'- `{s["controller"]}` on {s["scenario"]} (gains `{s["gains"]}`): '
                                          f'{s["reason"]}' for s in orphan] + ['']
    lines += [f'{h}# Columns', ''] + [f'- **{column_label(c)}**: {column_help(c)}.' for c in cols] + ['']
    return '\n'.join(lines)


def _fmt_minutes(seconds: Any) -> str:
    if not is_finite(seconds):
        return '? s'
    s = float(seconds)
    return f'{s:.0f} s ({s / 60:.1f} min)' if s >= 60 else f'{s:.1f} s'


def write_results(result: ComparisonResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``results.csv``, ``results.json`` and ``results.md`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {ext: out / f'results.{ext}' for ext in ('csv', 'json', 'md')}
    paths['csv'].write_text(format_csv(result), encoding='utf-8')
    paths['json'].write_text(format_json(result), encoding='utf-8')
    paths['md'].write_text(format_markdown(result), encoding='utf-8')
    return paths


def read_results(path: str | Path) -> ComparisonResult:
    """Read ``results.json`` (or the directory holding it) back into a :class:`ComparisonResult`.

    Rows get NaN for null metrics, so they format as they were written.

    Raises:
        ConfigError: the file is missing, not JSON or not a comparison results file.
    """
    p = Path(path)
    if p.is_dir():
        p = p / 'results.json'
    try:
        payload = json.loads(p.read_text(encoding='utf-8'))
    except FileNotFoundError:
        raise ConfigError(f'{p}: results file not found') from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f'{p}: not a readable JSON results file ({exc})') from None
    if not isinstance(payload, dict) or payload.get('format') != RESULTS_FORMAT:
        raise ConfigError(f'{p}: not a comparison results file (format must be {RESULTS_FORMAT!r})')
    rows = []
    for r in payload.get('rows', []):
        row = dict(r)
        for k in (*metric_fields(), WALL_COLUMN.name):
            if row.get(k) is None:
                row[k] = math.nan
        rows.append(Row.from_mapping(row))
    info = dict(payload.get('info', {}))
    info['results_path'] = str(p)
    return ComparisonResult(rows, list(payload.get('skipped', [])), info)
