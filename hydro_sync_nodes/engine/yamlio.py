"""YAML loading with YAML 1.2 style floats (``1e-3`` is a number, not a string)."""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from ..core.errors import ConfigError

__all__ = ['dump_yaml', 'load_yaml_file', 'load_yaml_text']


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-3`` and ``-2E+5`` as floats."""


_Loader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list('-+0123456789.'),
)

MAX_CONFIG_BYTES = 4 * 1024 * 1024


def load_yaml_file(path: Path) -> Any:
    """Parse one YAML file; any failure becomes a one-line :class:`ConfigError` naming the file."""
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ConfigError(f'{path}: file not found') from None
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read ({exc.strerror})') from None
    if path.is_dir():
        raise ConfigError(f'{path}: is a directory, expected a YAML file')
    if size > MAX_CONFIG_BYTES:
        raise ConfigError(f'{path}: file is {size} bytes; configs are limited to {MAX_CONFIG_BYTES} bytes')
    try:
        text = path.read_text(encoding='utf-8')
    except UnicodeDecodeError:
        raise ConfigError(f'{path}: not UTF-8 text') from None
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read ({exc.strerror})') from None
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - SafeLoader subclass
    except RecursionError:
        raise ConfigError(f'{path}: invalid YAML: nested too deeply') from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ConfigError(f'{path}: invalid YAML{where}: {problem}') from None


def load_yaml_text(text: str) -> Any:
    """Parse YAML text with the config loader (``.inf``/``.nan`` and 1e3-style floats).

    Raises:
        yaml.YAMLError: the text is not YAML, or is nested too deeply to parse.
    """
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - SafeLoader subclass
    except RecursionError:
        raise yaml.YAMLError('nested too deeply') from None


def dump_yaml(data: Any) -> str:
    """Stable, diff-friendly YAML (keys in insertion order)."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
