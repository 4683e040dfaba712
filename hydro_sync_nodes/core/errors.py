"""Errors raised by the core. Messages are one sentence naming the offending value."""

from collections.abc import Iterable, Mapping
from typing import Any

__all__ = ['ConfigError', 'CoreError', 'TopologyError', 'reject_unknown_keys']


class CoreError(Exception):
    """Base class of every error the core raises on purpose."""


class ConfigError(CoreError, ValueError):
    """A parameter or configuration value is invalid."""


class TopologyError(ConfigError):
    """A follower graph is malformed or leaves followers unreachable from the leader."""


def reject_unknown_keys(raw: Mapping[str, Any], allowed: Iterable[str], where: str, hint: str = '') -> None:
    """Raise ``ConfigError('WHERE.KEY: unknown key' + hint)`` for the first key of ``raw`` (sorted) not in ``allowed``."""
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise ConfigError(f'{where}.{unknown[0]}: unknown key{hint}')
