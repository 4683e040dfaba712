"""Parameter schemas: each parameter of a law declared once, with its type, default, valid range,
description and unit.

A law's ``Params`` is a frozen dataclass whose fields are declared with :func:`param`::

    @dataclass(frozen=True)
    class PdParams:
        kp: float = param(25.0, 'position gain', unit='1/s^2', ge=0.0)
        switch: str = param('tanh', 'reaching term', choices=('tanh', 'sat', 'sign'))

        def validate(self) -> None:  # optional: rules that tie parameters together
            ...

:func:`schema` reads the declarations back (the registry's type coercion, :func:`check_params`'
range checks, the follower node's ROS parameter descriptors and ``docs/extending.md`` all use it).
A field declared without :func:`param` gets its kind from its default and no range.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError

__all__ = ['KINDS', 'ParamSpec', 'check_params', 'param', 'schema']

KINDS = ('float', 'int', 'bool', 'str', 'floats')
"""Parameter kinds: a number, an integer, true/false, a string (of a fixed set), a list of numbers."""

_KEY = 'hydro_sync_nodes.param'


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    Attributes:
        name: field name (the config key).
        kind: one of :data:`KINDS`.
        default: the value without configuration.
        description: one line for users (config docs, ``ros2 param describe``).
        unit: physical unit, '' if none.
        low, high: bounds of a number (None: unbounded); ``low_open``/``high_open``: excluded.
        finite: numbers must be finite (inf and NaN refused).
        choices: the strings a ``str`` parameter may take (empty: any).
    """

    name: str
    kind: str
    default: Any
    description: str = ''
    unit: str = ''
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    finite: bool = True
    choices: tuple[str, ...] = ()

    def range_text(self) -> str:
        """The valid range in words: ``'> 0'``, ``'in (0, 1)'``, ``"one of ('tanh', 'sat')"``, or ''."""
        if self.choices:
            return f'one of {self.choices}'
        lo = None if self.low is None else f'{"(" if self.low_open else "["}{_num(self.low)}'
        hi = None if self.high is None else f'{_num(self.high)}{")" if self.high_open else "]"}'
        if lo and hi:
            return f'in {lo}, {hi}'
        if lo:
            return f'{">" if self.low_open else ">="} {_num(self.low)}'
        if hi:
            return f'{"<" if self.high_open else "<="} {_num(self.high)}'
        return ''

    def admits(self, value: Any) -> bool:
        """True if ``value`` (already of the right kind) is in the valid range."""
        if self.kind == 'str':
            return not self.choices or value in self.choices
        if self.kind == 'bool':
            return isinstance(value, bool)
        values = value if self.kind == 'floats' else (value,)
        return all(self._number_ok(float(v)) for v in values)

    def _number_ok(self, v: float) -> bool:
        if math.isnan(v) or (self.finite and not math.isfinite(v)):
            return False
        if self.low is not None and not (v > self.low if self.low_open else v >= self.low):
            return False
        return self.high is None or (v < self.high if self.high_open else v <= self.high)

    def check(self, value: Any) -> None:
        """Raise ConfigError, one line naming the parameter, its range and the value, unless ``value`` is valid."""
        if self.admits(value):
            return
        if self.kind == 'str':
            raise ConfigError(f'{self.name} must be {self.range_text()}, got {value!r}')
        what = {'float': 'number', 'int': 'integer', 'floats': 'list of numbers',
                'bool': 'true or false'}[self.kind]
        if self.finite and self.kind in ('float', 'floats'):
            what = 'finite number' if self.kind == 'float' else 'list of finite numbers'
        article = 'an' if what[0] in 'aeiou' else 'a'
        rng = self.range_text()
        raise ConfigError(f'{self.name} must be {article} {what}{" " + rng if rng else ""}, got {value}')


def _num(v: float) -> str:
    return repr(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def param(default: Any, description: str = '', *, unit: str = '', gt: float | None = None,
          ge: float | None = None, lt: float | None = None, le: float | None = None, finite: bool = True,
          choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field declaring one parameter (see the module docstring): ``gt``/``ge`` the lower
    bound (excluded/included), ``lt``/``le`` the upper, ``choices`` the strings allowed."""
    if gt is not None and ge is not None or lt is not None and le is not None:
        raise TypeError('give at most one lower bound (gt or ge) and one upper bound (lt or le)')
    declared = {'description': description, 'unit': unit, 'finite': finite, 'choices': tuple(choices or ()),
                'low': gt if gt is not None else ge, 'low_open': gt is not None,
                'high': lt if lt is not None else le, 'high_open': lt is not None}
    return dataclasses.field(default=default, metadata={_KEY: declared})


def _kind(default: Any) -> str:
    if isinstance(default, bool):
        return 'bool'
    if isinstance(default, int):
        return 'int'
    if isinstance(default, float):
        return 'float'
    if isinstance(default, str):
        return 'str'
    if isinstance(default, tuple):
        return 'floats'
    raise TypeError(f'parameter default {default!r} is not a number, bool, string or tuple of numbers')


def schema(params_cls: type) -> tuple[ParamSpec, ...]:
    """The declared parameters of a ``Params`` dataclass, in field order."""
    out = []
    for f in dataclasses.fields(params_cls):
        if f.default is dataclasses.MISSING:
            raise TypeError(f'parameter {f.name!r} of {params_cls.__name__} has no default')
        out.append(ParamSpec(f.name, _kind(f.default), f.default, **f.metadata.get(_KEY, {})))
    return tuple(out)


def check_params(params: Any) -> None:
    """Check every declared range of a ``Params`` instance, then its own ``validate()`` if it has one.

    Raises:
        ConfigError: the first parameter out of its range (or the first rule ``validate`` breaks).
    """
    for spec in schema(type(params)):
        spec.check(getattr(params, spec.name))
    validate = getattr(params, 'validate', None)
    if callable(validate):
        validate()
