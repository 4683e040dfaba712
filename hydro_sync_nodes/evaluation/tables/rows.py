"""The row of every table: comparison results, score tables, cross-bag tables, tuning candidates."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from ...core.metrics.table import Metric, names_in

__all__ = ['IDENTITY', 'METRIC_FIELDS', 'PER_FOLLOWER_FIELDS', 'WALL_COLUMN', 'Row', 'metric_fields',
           'per_follower_fields']


def metric_fields() -> tuple[str, ...]:
    """Metric columns of a comparison row, in order (the table's ``comparison`` view): the mean over
    the run's followers, its worst follower's RMSE, the share of followers that settled before t_d,
    then the metrics other packages add."""
    return names_in('comparison')


def per_follower_fields() -> tuple[str, ...]:
    """List columns of a comparison row (one value per follower; the ``comparison_lists`` view)."""
    return names_in('comparison_lists')


#: The built-in :func:`metric_fields`.
METRIC_FIELDS = names_in('comparison', builtin=True)
#: The built-in :func:`per_follower_fields`.
PER_FOLLOWER_FIELDS = names_in('comparison_lists', builtin=True)
#: The wall-time column of a comparison row (not a metric of the run: no definition, in no view).
WALL_COLUMN = Metric('wall_s', label='wall [s]', unit='s', format='.2f', views=(),
                     help='wall time of the simulation of the run [s] (bag writing excluded)')
#: Columns a :class:`Row` holds as attributes; every other column is in ``Row.values``.
IDENTITY = ('gains', 'scenario', 'controller', 'seed', 'stat', 'n', 'status', 'bag', 'follower')


@dataclass
class Row:
    """One table row: the run (or group of runs) it describes, then its values by column.

    ``row[column]`` and ``row.get(column)`` read an attribute of :data:`IDENTITY` or a value, so a
    table writer takes rows and a list of columns.

    Attributes:
        bag: the run's bag: relative to a comparison's directory, or the path a bag was scored
            from ('' for a group row or a run without a bag).
        scenario, controller: what ran.
        seed: the run's seed; for a group row its seeds as text (``'1-3'``, ``'1;2'``).
        status: the run's status (``'completed'``, ``'diverged'``, ...; ``'mixed: ...'`` for a group).
        follower: 1-based follower the values belong to (None: a comparison row, follower 1 or
            the scenario's ``metrics.follower``).
        values: every other column (metrics, counts, lists); NaN: undefined, None: not applicable.
        gains: gain set of a comparison row ('' elsewhere).
        stat: ``'run'``, or the statistic of a group row (``'mean'``, ``'std'``, ...).
        n: number of runs the row stands for.
        std: of a seed-group summary row (``stat = 'mean'``): the group's ``std`` row.
        finite: of a seed-group summary row: per metric, how many of its runs have a finite value.
        ci_low, ci_high: of a seed-group summary row: the rows of its bootstrap interval bounds.
    """

    bag: str
    scenario: str
    controller: str
    seed: Any
    status: str = 'completed'
    follower: int | None = None
    values: dict[str, Any] = field(default_factory=dict)
    gains: str = ''
    stat: str = 'run'
    n: int = 1
    std: Row | None = field(default=None, compare=False)
    finite: dict[str, int] | None = field(default=None, compare=False)
    ci_low: Row | None = field(default=None, compare=False)
    ci_high: Row | None = field(default=None, compare=False)

    def ci(self, column: str) -> tuple[float, float]:
        """The bootstrap 95 % interval of a summary row's mean of ``column`` (NaN, NaN without one)."""
        if self.ci_low is None or self.ci_high is None:
            return math.nan, math.nan
        lo, hi = self.ci_low.get(column), self.ci_high.get(column)
        return (math.nan if lo is None else float(lo)), (math.nan if hi is None else float(hi))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> Row:
        """Row from a plain mapping of columns (e.g. a row of ``results.json``)."""
        return cls(bag=str(data.get('bag') or ''), scenario=data['scenario'], controller=data['controller'],
                   seed=data.get('seed'), status=data.get('status', 'completed'), follower=data.get('follower'),
                   values={k: v for k, v in data.items() if k not in IDENTITY}, gains=data.get('gains', ''),
                   stat=data.get('stat', 'run'), n=data.get('n', 1))

    def __getitem__(self, column: str) -> Any:
        if column in IDENTITY:
            return getattr(self, column)
        return self.values[column]

    def get(self, column: str, default: Any = None) -> Any:
        """The cell of ``column``, ``default`` if the row has no such column."""
        return getattr(self, column) if column in IDENTITY else self.values.get(column, default)

    def __contains__(self, column: object) -> bool:
        return column in IDENTITY or column in self.values
