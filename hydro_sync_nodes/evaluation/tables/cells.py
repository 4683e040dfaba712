"""How a table cell is written, for every table of the package.

Machine tables (CSV) write a float with ``repr``, the shortest text that reads back as the same
float, so a table round-trips exactly and two tables of the same runs are byte-identical. NaN is
``nan``, a missing value (None: not applicable) an empty cell, a boolean ``true``/``false`` and a
list its items joined with ``;``.

Human tables (Markdown, text) write a number with :func:`number`: NaN as ``NaN``, otherwise the
format spec of the table, a number of significant digits (:func:`sig`) or, for the metric columns
of the comparison tables, the fixed decimals of the metric table (:func:`column_format`).
"""
from __future__ import annotations

import csv
import io
import math
from typing import Any, Sequence

import numpy as np

from ...core.metrics.table import METRICS, metrics_in
from .rows import WALL_COLUMN

__all__ = ['COLUMN_FORMATS', 'column_format', 'column_number', 'csv_cell', 'csv_table', 'is_finite', 'md_cell',
           'md_table', 'mean_std_text', 'number', 'sig', 'to_float']

#: Format spec of each built-in metric column in the comparison's human tables (the metric table's
#: formats; other columns: ``.4g``).
COLUMN_FORMATS: dict[str, str] = {**{m.name: m.format for m in metrics_in('comparison', builtin=True)},
                                  WALL_COLUMN.name: WALL_COLUMN.format}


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


def column_format(key: str) -> str:
    """Format spec of column ``key`` in the human tables: its metric's format (``.4g`` for another column)."""
    if key == WALL_COLUMN.name:
        return WALL_COLUMN.format
    metric = METRICS.get(key)
    return metric.format if metric is not None else '.4g'


def column_number(key: str, value: Any) -> str:
    """Human number in the format of comparison column ``key`` (:func:`column_format`)."""
    return number(value, column_format(key))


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
