"""What the paper comparison report reads of a comparison result, and how it words orderings.

:class:`ResultsView` looks up summary rows by (gain set, scenario, controller) and the resolved
scenarios and gain sets the result records; :func:`ordering` and :func:`compare_pairs` put
methods in order the way the report prints them.
"""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

from ...core.controllers import CONTROLLERS, label_of, make_params
from ..campaigns.config import SPEC_GAINS
from ..tables.cells import column_format, is_finite
from ..tables.formats import summary_cell
from ..tables.rows import Row
from ..tables.summary import ComparisonResult
from .numbers import PAPER_CONTROLLERS

__all__ = ['ResultsView', 'compare_pairs', 'fmt', 'join_words', 'label', 'num_list', 'ordering',
           'pairs_sentence', 'rel_path', 'spread']



def label(c: str) -> str:
    """How tables and figures name controller ``c``: its declared label (``Controller.label``)."""
    return label_of(CONTROLLERS[c]) if c in CONTROLLERS else c


class ResultsView:
    """Summary rows of a comparison result by (gains, scenario, controller), its scenarios and gain sets."""

    def __init__(self, result: ComparisonResult) -> None:
        self.result = result
        self.summary = result.summary()
        self.index = {(r.gains, r.scenario, r.controller): r for r in self.summary}
        self.gains = list(dict.fromkeys(r.gains for r in self.summary))
        self.scenarios = {s['name']: s for s in result.info.get('scenarios', [])}
        self.gain_sets = {g['name']: g for g in result.info.get('gain_sets', [])}

    def row(self, gains: str, scenario: str, controller: str) -> Row | None:
        return self.index.get((gains, scenario, controller))

    def value(self, gains: str, scenario: str, controller: str, key: str) -> float:
        r = self.row(gains, scenario, controller)
        if r is None:
            return math.nan
        v = r.get(key)
        return float(v) if is_finite(v) else math.nan

    def has(self, gains: str, scenario: str) -> bool:
        return any(k[0] == gains and k[1] == scenario for k in self.index)

    def cell(self, gains: str, scenario: str, controller: str, key: str) -> str:
        r = self.row(gains, scenario, controller)
        return 'not run' if r is None else summary_cell(r, key)

    def scenario_value(self, name: str | None, *keys: str) -> Any:
        """A value of the resolved scenario ``name`` (None if the scenario or the key is missing)."""
        if name is None or name not in self.scenarios:
            return None
        v: Any = self.scenarios[name].get('resolved', {})
        for k in keys:
            if isinstance(v, Mapping) and k in v:
                v = v[k]
            else:
                return None
        return v

    def first_run(self, gains: str, scenario: str, controller: str) -> Row | None:
        """The first run row (``stat = 'run'``) of a (gains, scenario, controller)."""
        for r in self.result.rows:
            if (r.gains, r.scenario, r.controller, r.stat) == (gains, scenario, controller, 'run'):
                return r
        return None

    def bag_path(self, row: Row | None) -> Path | None:
        """The bag of a row, if the results directory is known and the bag is there."""
        if row is None or not row.bag:
            return None
        base = None
        for key in ('results_path', 'out_dir'):
            v = self.result.info.get(key)
            if v:
                p = Path(v)
                base = p.parent if p.suffix == '.json' else p
                break
        if base is None:
            return None
        p = base / row.bag
        return p if p.exists() else None

    def params(self, gains: str, controller: str) -> Mapping[str, Any]:
        """The resolved parameters of ``controller`` in gain set ``gains`` (empty if not recorded)."""
        return self.gain_sets.get(gains, {}).get('params', {}).get(controller, {}).get('resolved', {})

    def param(self, gains: str, controller: str, name: str) -> Any:
        """A resolved controller parameter of a gain set; for ``spec`` the ``Params`` default when not recorded."""
        value = self.params(gains, controller).get(name)
        if value is None and gains == SPEC_GAINS:
            value = getattr(make_params(controller, {}), name, None)
        return value


def rel_path(path: Path, start: Path) -> str:
    """``path`` relative to directory ``start``, with forward slashes (a Markdown link)."""
    return Path(os.path.relpath(path, start)).as_posix()


def num_list(v: Any) -> str:
    """A number or (nested) list of numbers as ``[a, b]`` with ``:g``; None as not in the results."""
    if v is None:
        return '(not in the results)'
    if isinstance(v, (list, tuple)):
        flat = []
        for x in v:
            flat.append(num_list(x) if isinstance(x, (list, tuple)) else f'{x:g}')
        return '[' + ', '.join(flat) + ']'
    return f'{v:g}' if isinstance(v, (int, float)) else str(v)


def fmt(v: float, spec: str = '.5f') -> str:
    return format(v, spec) if is_finite(v) else 'NaN'


def join_words(items: Sequence[str]) -> str:
    """``A``, ``A and B``, ``A, B and C``."""
    items = list(items)
    return ' and '.join(items) if len(items) < 3 else ', '.join(items[:-1]) + ' and ' + items[-1]


def spread(values: Sequence[float]) -> float:
    """(max - min) / min of the finite values (NaN with fewer than two or a minimum <= 0)."""
    fin = [v for v in values if is_finite(v)]
    return (max(fin) - min(fin)) / min(fin) if len(fin) > 1 and min(fin) > 0 else math.nan


def ordering(values: Mapping[str, float], key: str) -> str:
    """``A < B = C < D`` (lower is better); ties are values equal at the printed precision; NaN last."""
    spec = column_format(key)  # values equal at the printed precision are ties
    finite = sorted((v, c) for c, v in values.items() if is_finite(v))
    parts: list[list[str]] = []
    last = None
    for v, c in finite:
        text = format(v, spec)
        if text == last:
            parts[-1].append(label(c))
        else:
            parts.append([label(c)])
        last = text
    out = ' < '.join(' = '.join(p) for p in parts)
    nan = [label(c) for c, v in values.items() if not is_finite(v)]
    if nan:
        out += (' < ' if out else '') + ' = '.join(nan) + ' (NaN: never settles)'
    return out


def compare_pairs(paper: Mapping[str, float], ours: Mapping[str, float], key: str) -> dict[str, list[str]]:
    """Pairs of methods ordered differently: ``reversed``, ``tied_ours`` (paper strict), ``split_ours`` (paper tie)."""
    spec = column_format(key)  # values equal at the printed precision are ties

    def rel(a: float, b: float, printed: bool) -> int:
        if not is_finite(a) and not is_finite(b):
            return 0
        if not is_finite(a):
            return 1
        if not is_finite(b):
            return -1
        if printed and format(a, spec) == format(b, spec):
            return 0
        return -1 if a < b else (1 if a > b else 0)

    names = [c for c in PAPER_CONTROLLERS if c in paper and c in ours]
    out: dict[str, list[str]] = {'agree': [], 'reversed': [], 'tied_ours': [], 'split_ours': []}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            p = rel(paper[a], paper[b], False)
            o = rel(ours[a], ours[b], True)
            pair = (a, b) if p <= 0 else (b, a)
            text = f'{label(pair[0])} vs {label(pair[1])}'
            if p == o:
                out['agree'].append(text)
            elif p != 0 and o == 0:
                out['tied_ours'].append(text)
            elif p == 0:
                out['split_ours'].append(text)
            else:
                out['reversed'].append(text)
    return out


def pairs_sentence(pairs: Mapping[str, list[str]]) -> str:
    n = sum(len(v) for v in pairs.values())
    if n == 0:
        return 'no pair of methods to compare.'

    def listed(items: list[str]) -> str:
        return f'{len(items)} pairs' if len(items) > 6 else '; '.join(items)

    parts = [f'{len(pairs["agree"])} of {n} pairs ordered as in the paper']
    if pairs['reversed']:
        parts.append(f'**reversed**: {"; ".join(pairs["reversed"])}')
    if pairs['tied_ours']:
        parts.append(f'tied in ours, not in the paper: {listed(pairs["tied_ours"])}')
    if pairs['split_ours']:
        parts.append(f'tied in the paper, not in ours: {listed(pairs["split_ours"])}')
    return '; '.join(parts) + '.'
