"""Errors raised by the core. Messages are one sentence naming the offending value."""

__all__ = ['ConfigError', 'CoreError', 'TopologyError']


class CoreError(Exception):
    """Base class of every error the core raises on purpose."""


class ConfigError(CoreError, ValueError):
    """A parameter or configuration value is invalid."""


class TopologyError(ConfigError):
    """A follower graph is malformed or leaves followers unreachable from the leader."""
