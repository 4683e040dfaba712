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

from ..core import metrics
from ..core.errors import ConfigError
from .cells import column_number, csv_table, is_finite
from .rows import METRIC_FIELDS, PER_FOLLOWER_FIELDS, Row
from .summary import ComparisonResult

__all__ = ['COLUMN_HELP', 'COLUMN_LABELS', 'CSV_FIELDS', 'RESULTS_FORMAT', 'format_csv', 'format_json',
           'format_markdown', 'json_value', 'read_results', 'result_cell', 'write_results']

#: Columns of ``results.csv``, in order.
CSV_FIELDS = ('gains', 'scenario', 'controller', 'seed', 'stat', 'n', *METRIC_FIELDS, 'wall_s', 'status', 'bag',
              *PER_FOLLOWER_FIELDS)
#: Column labels (Markdown) and what each column means (``results.md`` and the report).
COLUMN_LABELS = {
    'rmse': 'RMSE',
    'rmse_transient': 'RMSE [0, t_d)',
    'rmse_recovery': 'RMSE [t_d, T]',
    'rmse_worst': 'RMSE worst',
    'rmse_recovery_worst': 'RMSE [t_d, T] worst',
    'settled_share': 'settled',
    'st1': 'ST1 [s]',
    'st2': 'ST2 [s]',
    'st2_max': 'ST2 worst [s]',
    'energy_u2': 'E = ∫u²dt',
    'energy_l2': '‖u‖L2 = √E',
    'peak_error': 'peak \\|e\\|',
    'events': 'events',
    'wall_s': 'wall [s]',
}
COLUMN_HELP = {
    'rmse': 'RMSE of the original tracking error e = x_i - x_0 - Delta_i over the whole run, mean over followers',
    'rmse_transient': 'RMS of e before the disturbance instant t_d (the start from the initial offsets), mean '
                      'over followers',
    'rmse_recovery': 'RMS of e from t_d on (the tracking under the disturbances), mean over followers',
    'rmse_worst': 'the largest RMSE of the run\'s followers',
    'rmse_recovery_worst': 'the largest recovery RMS of the run\'s followers',
    'settled_share': 'share of the followers that settled before t_d (ST1 finite)',
    'st1': 'initial convergence time (enters and stays in |e| <= eps for T_w before t_d), mean over followers; '
           'NaN: a follower did not settle',
    'st2': 'recovery time after t_d (first time after t_d the error stays in the band for T_w, minus t_d), mean '
           'over followers; NaN: a follower never settles, or had not settled before t_d',
    'st2_max': 'worst ST2 over every disturbance injection instant',
    'energy_u2': 'control energy ∫u²dt of the input that reached the plant (after saturation/rate limit)',
    'energy_l2': 'its square root, the L2 norm of u',
    'peak_error': 'peak |e| at or after t_d, mean over followers',
    'events': 'ETASMC only: final value of the cumulative event counter (updates of the held command)',
    'wall_s': 'wall time of the simulation of the run [s] (bag writing excluded)',
}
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


def _csv_row(row: Row) -> dict[str, Any]:
    """The row's ``results.csv`` cells: ``events`` NaN (a law without events) is not applicable."""
    out = {k: row.get(k, '') for k in CSV_FIELDS}
    if isinstance(out['events'], float) and math.isnan(out['events']):
        out['events'] = None
    return out


def format_csv(result: ComparisonResult) -> str:
    return csv_table(CSV_FIELDS, [_csv_row(r) for r in result.rows])


def format_json(result: ComparisonResult) -> str:
    payload = {
        'format': RESULTS_FORMAT,
        'info': json_value(result.info),
        'columns': {k: COLUMN_HELP.get(k, '') for k in CSV_FIELDS if k in COLUMN_HELP},
        'definitions': metrics.METRIC_DEFINITIONS,
        'skipped': result.skipped,
        'rows': [{k: json_value(r.get(k)) for k in CSV_FIELDS} for r in result.rows],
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
    cols = tuple(columns or (*METRIC_FIELDS, 'wall_s'))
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
        lines.append('| controller | ' + ' | '.join(COLUMN_LABELS[c] for c in cols) + ' | status |')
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
    lines += [f'{h}# Columns', ''] + [f'- **{COLUMN_LABELS[c]}**: {COLUMN_HELP[c]}.' for c in cols] + ['']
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
        for k in (*METRIC_FIELDS, 'wall_s'):
            if row.get(k) is None:
                row[k] = math.nan
        rows.append(Row.from_mapping(row))
    info = dict(payload.get('info', {}))
    info['results_path'] = str(p)
    return ComparisonResult(rows, list(payload.get('skipped', [])), info)
