"""How a table cell is written, for every table of the package.

Machine tables (CSV) write a float with ``repr``, the shortest text that reads back as the same
float, so a table round-trips exactly and two tables of the same runs are byte-identical. NaN is
``nan``, a missing value (None: not applicable) an empty cell, a boolean ``true``/``false`` and a
list its items joined with ``;``.

Human tables (Markdown, text) write a number with :func:`number`: NaN as ``NaN``, otherwise the
format spec of the table, a number of significant digits (:func:`sig`) or, for the metric columns
of the comparison tables, the fixed decimals of :data:`COLUMN_FORMATS`.
"""
from __future__ import annotations

import csv
import io
import math
from typing import Any, Sequence

import numpy as np

__all__ = ['COLUMN_FORMATS', 'column_number', 'csv_cell', 'csv_table', 'is_finite', 'md_cell', 'md_table',
           'mean_std_text', 'number', 'sig', 'to_float']

#: Format spec of each metric column in the comparison's human tables (other columns: ``.4g``).
COLUMN_FORMATS: dict[str, str] = {'rmse': '.5f', 'rmse_transient': '.5f', 'rmse_recovery': '.5f', 'rmse_worst': '.5f',
                                  'rmse_recovery_worst': '.5f', 'settled_share': '.2f', 'st1': '.3f', 'st2': '.3f',
                                  'st2_max': '.3f', 'energy_u2': '.3f', 'energy_l2': '.4f', 'peak_error': '.5f',
                                  'events': '.0f', 'wall_s': '.2f'}


def to_float(value: Any) -> float:
    """A value as float: None (not applicable) and non-numbers become NaN."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def is_finite(value: Any) -> bool:
    """True for a finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def csv_cell(value: Any) -> str:
    """Machine cell: float as ``repr``, NaN ``nan``, None empty, bool ``true``/``false``, list joined with ``;``."""
    if value is None:
        return ''
    if isinstance(value, (bool, np.bool_)):
        return 'true' if value else 'false'
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return 'nan' if math.isnan(value) else repr(value)
    if isinstance(value, (list, tuple)):
        return ';'.join(csv_cell(v) for v in value)
    return str(value)


def csv_table(columns: Sequence[str], rows: Sequence[Any]) -> str:
    """CSV text: a header of ``columns``, then one line per row (a :class:`~.rows.Row` or a dict;
    ``row.get(column)`` per cell)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator='\n')
    writer.writerow(columns)
    for row in rows:
        writer.writerow([csv_cell(row.get(c)) for c in columns])
    return buf.getvalue()


def number(value: Any, spec: str) -> str:
    """Human number: NaN as ``NaN``, otherwise ``format(value, spec)``."""
    v = float(value)
    return 'NaN' if math.isnan(v) else format(v, spec)


def sig(value: Any, digits: int = 6) -> str:
    """Human number to ``digits`` significant digits (NaN as ``NaN``)."""
    return number(value, f'.{digits}g')


def column_number(key: str, value: Any) -> str:
    """Human number in the format of comparison column ``key`` (:data:`COLUMN_FORMATS`, else ``.4g``)."""
    return number(value, COLUMN_FORMATS.get(key, '.4g'))


def mean_std_text(mean: float, std: float, digits: int = 6, std_digits: int = 3) -> str:
    """``mean ± std`` to significant digits; the mean alone when ``std`` is NaN, ``NaN`` when the mean is."""
    if math.isnan(mean):
        return 'NaN'
    return sig(mean, digits) if math.isnan(std) else f'{sig(mean, digits)} ± {sig(std, std_digits)}'


def md_cell(value: Any) -> str:
    """Markdown cell: numbers to 6 significant digits, None as ``–``, lists joined with ``, ``, ``|`` escaped."""
    if value is None:
        return '–'
    if isinstance(value, bool):
        return 'yes' if value else ''
    if isinstance(value, float):
        return sig(value)
    if isinstance(value, (list, tuple)):
        return ', '.join(md_cell(v) for v in value) or '–'
    return str(value).replace('|', '\\|')


def md_table(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    """Lines of a Markdown table: a header of ``columns``, then one line per row of cells (:func:`md_cell`)."""
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    lines += ['| ' + ' | '.join(md_cell(v) for v in row) + ' |' for row in rows]
    return lines
