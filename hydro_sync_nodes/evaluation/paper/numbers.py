"""Paper A's numbers for its controller comparison, read from ``paper_a.yaml`` beside this module.

Each number keeps the passage of the paper it is quoted from (``source``); the report sets them
beside ours and orders the methods by ``value``.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from typing import Any, Mapping

from ...core.errors import ConfigError, reject_unknown_keys
from ...engine.yamlio import load_yaml_text

__all__ = ['PAPER', 'PAPER_CONTROLLERS', 'PaperValue', 'load_paper']

PAPER_FILE = 'paper_a.yaml'


@dataclass(frozen=True)
class PaperValue:
    """One number of paper A as quoted in its prose.

    Attributes:
        value: the number, for ordering the methods.
        text: as the report prints it (``≈0.907``, ``≈0.58448 → 0.58433``).
        source: the passage of the paper it is quoted from.
        range: the two ends of a quoted change ``a → b`` (None for a single number).
    """

    value: float
    text: str
    source: str
    range: tuple[float, float] | None = None


def _value(raw: Any, where: str) -> PaperValue:
    if not isinstance(raw, Mapping) or not isinstance(raw.get('text'), str) or not isinstance(raw.get('source'), str):
        raise ConfigError(f'{where}: must be a mapping with text and source strings, got {raw!r}')
    reject_unknown_keys(raw, {'text', 'value', 'range', 'source'}, where)
    text = raw['text']
    try:
        value = float(raw['value']) if raw.get('value') is not None else float(text.lstrip('≈'))
    except ValueError:
        raise ConfigError(f'{where}.text: {text!r} is not a number; give value') from None
    ends = raw.get('range')
    if ends is not None and (not isinstance(ends, list) or len(ends) != 2):
        raise ConfigError(f'{where}.range: must be [first, last], got {ends!r}')
    return PaperValue(value, text, raw['source'], (float(ends[0]), float(ends[1])) if ends else None)


def load_paper(text: str | None = None) -> tuple[tuple[str, ...], dict[str, dict[str, PaperValue]]]:
    """The paper's methods in the order of its comparison, and its numbers by table and method.

    Args:
        text: YAML text in the layout of ``paper_a.yaml`` (default: that file).
    """
    if text is None:
        text = resources.files(__package__).joinpath(PAPER_FILE).read_text(encoding='utf-8')
    doc = load_yaml_text(text)
    if not isinstance(doc, Mapping) or not isinstance(doc.get('tables'), Mapping):
        raise ConfigError(f'{PAPER_FILE}: must hold controllers and tables')
    order = (doc.get('controllers') or {}).get('order')
    if not isinstance(order, list) or not all(isinstance(c, str) for c in order):
        raise ConfigError(f'{PAPER_FILE}: controllers.order must list controller names')
    tables = {}
    for name, table in doc['tables'].items():
        if not isinstance(table, Mapping):
            raise ConfigError(f'{PAPER_FILE}: tables.{name}: must map controllers to numbers')
        tables[str(name)] = {str(c): _value(v, f'{PAPER_FILE}: tables.{name}.{c}') for c, v in table.items()}
    return tuple(order), tables


#: Paper A's seven methods, in the order of its comparison.
PAPER_CONTROLLERS: tuple[str, ...]
#: Every number paper A reports for its comparison, by table and method.
PAPER: dict[str, dict[str, PaperValue]]
PAPER_CONTROLLERS, PAPER = load_paper()
