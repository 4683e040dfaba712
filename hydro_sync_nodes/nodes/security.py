"""Secure mode (SROS2) is not available with the PyPI Fast DDS wheels: detect a request and refuse.

The Fast DDS built into these wheels has no DDS-Security plugins, so enclaves cannot be
honoured; a node would either fail obscurely at creation or, worse, a user could believe a run
was protected. Every entry point that creates ROS nodes calls :func:`refuse_secure_mode` first.
Threat model and how to run with enclaves on a system ROS 2: ``docs/reliability.md``.
"""
from __future__ import annotations

import os
from typing import Mapping

from ..core.errors import ConfigError

__all__ = ['SECURITY_VARIABLES', 'refuse_secure_mode', 'secure_mode_requested']

SECURITY_VARIABLES = ('ROS_SECURITY_ENABLE', 'ROS_SECURITY_STRATEGY', 'ROS_SECURITY_KEYSTORE',
                      'ROS_SECURITY_ENCLAVE_OVERRIDE')
"""The SROS2 environment variables."""


def secure_mode_requested(env: Mapping[str, str] | None = None) -> str | None:
    """Why the environment asks for secure mode (a short description), or ``None`` if it does not.

    Secure mode is asked for by ``ROS_SECURITY_ENABLE=true`` or ``ROS_SECURITY_STRATEGY=Enforce``
    (either one makes rcl load enclaves).
    """
    env = os.environ if env is None else env
    if env.get('ROS_SECURITY_ENABLE', '').strip().lower() == 'true':
        return 'ROS_SECURITY_ENABLE=true'
    if env.get('ROS_SECURITY_STRATEGY', '').strip().lower() == 'enforce':
        return 'ROS_SECURITY_STRATEGY=Enforce'
    return None


def refuse_secure_mode(env: Mapping[str, str] | None = None) -> None:
    """Raise a one-line :class:`ConfigError` if secure mode is requested.

    Raises:
        ConfigError: the environment asks for SROS2 security, which this installation cannot give.
    """
    why = secure_mode_requested(env)
    if why is not None:
        raise ConfigError(
            f'secure mode was requested ({why}) but the Fast DDS of these ROS 2 wheels is built without '
            f'DDS-Security, so enclaves cannot be enforced; refusing to run insecurely. Unset the '
            f'ROS_SECURITY_* variables to run without security, or use a system ROS 2 with security '
            f'(docs/reliability.md)'
        )
