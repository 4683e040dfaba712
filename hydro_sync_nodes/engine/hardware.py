"""Scenario section ``hardware``: what a run against an external plant (real arms) needs to know.

Only runs with ``--plant external`` read it; a simulated run ignores it (its values change no
simulated message). Keys:

- ``joints``: ``{contract joint name: hardware joint name}`` (``arm_1/cylinder: boom_joint``): the
  names the hardware's ``joint_states`` use. A joint not listed keeps its contract name. Actuator
  states a law reads beside the joints (``arm_1/p1/boom``, sent on ``arm_<i>/actuator_states`` or in
  ``joint_states``) may be mapped the same way.
- ``state_timeout``: joint states older than this make a follower command zero (valve centred)
  until states return [s]; default 0.1.
- ``command_range``: the valve's command range, ``|u| <= command_range``; every command is clamped
  to it. Default: the plant's input range or the actuator saturation, whichever is smaller
  (``.inf`` when both are unbounded, then nothing is clamped).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.errors import ConfigError

__all__ = ['DEFAULT_STATE_TIMEOUT', 'HardwareSpec', 'StateMap', 'safe_command']

DEFAULT_STATE_TIMEOUT = 0.1


@dataclass(frozen=True)
class HardwareSpec:
    """The ``hardware`` section (module docstring). ``command_range`` ``None``: from the plant."""

    joints: Mapping[str, str] = field(default_factory=dict)
    state_timeout: float = DEFAULT_STATE_TIMEOUT
    command_range: float | None = None

    def hardware_name(self, contract_name: str) -> str:
        """The hardware's name of the joint ``contract_name`` (``arm_1/cylinder``)."""
        return self.joints.get(contract_name, contract_name)

    def validate(self, joints: set[str]) -> None:
        """Refuse a map that names a joint outside ``joints`` (the run's contract joint names) or gives
        two joints one hardware name.

        Raises:
            ConfigError: one line naming the entry.
        """
        for key, value in self.joints.items():
            if key not in joints:
                raise ConfigError(f'joints: {key!r} is not a joint of this run; expected one of '
                                  f'{", ".join(sorted(joints))}')
            if not isinstance(value, str) or not value:
                raise ConfigError(f'joints.{key}: must be a non-empty string, got {value!r}')
        names = [self.hardware_name(j) for j in sorted(joints)]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ConfigError(f'joints: two joints map to the hardware name {twice[0]!r}')
        if not self.state_timeout > 0.0 or math.isinf(self.state_timeout):
            raise ConfigError(f'state_timeout: must be a finite number > 0 s, got {self.state_timeout!r}')
        if self.command_range is not None and not self.command_range > 0.0:
            raise ConfigError(f'command_range: must be > 0 (or .inf), got {self.command_range!r}')

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {'joints': dict(self.joints), 'state_timeout': self.state_timeout}
        if self.command_range is not None:
            out['command_range'] = self.command_range
        return out


class StateMap:
    """Where one arm's joints sit in the hardware's ``joint_states`` (found by name, cached per name list).

    Args:
        joints: the contract names of the arm's joints, in the contract's order (``arm_1/cylinder``).
        extras: the contract names of its extra states (chamber pressures), read where the hardware sends
            them under their (mapped) names and NaN otherwise.
        spec: the ``hardware`` section (the name map).
    """

    def __init__(self, joints: Sequence[str], extras: Sequence[str], spec: HardwareSpec) -> None:
        self.joints = list(joints)
        self.hardware_joints = [spec.hardware_name(j) for j in joints]
        self.hardware_extras = [spec.hardware_name(e) for e in extras]
        self._names: tuple[str, ...] | None = None
        self._index: np.ndarray | None = None
        self._extra_index: list[int | None] = []
        self.missing: list[str] = []

    def _learn(self, names: tuple[str, ...]) -> None:
        where = {n: k for k, n in enumerate(names)}
        self._names = names
        self.missing = [f'{c} (hardware name {h!r})' if c != h else c
                        for c, h in zip(self.joints, self.hardware_joints) if h not in where]
        self._index = None if self.missing else np.array([where[h] for h in self.hardware_joints], dtype=np.intp)
        self._extra_index = [where.get(h) for h in self.hardware_extras]

    def read(self, names: Sequence[str], position: Sequence[float], velocity: Sequence[float]
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | str:
        """``(position, velocity, extra)`` of the arm from one ``JointState``, or why it cannot be used (one
        line: a mapped joint is missing, or the arrays do not fit the names)."""
        names = tuple(names)
        if names != self._names:
            self._learn(names)
        if self._index is None:
            return f'joint_states lacks {", ".join(self.missing)}'
        pos = np.asarray(position, dtype=float)
        vel = np.asarray(velocity, dtype=float)
        if pos.shape != (len(names),) or vel.shape != (len(names),):
            return (f'joint_states has {len(names)} names but {pos.shape[0]} positions and {vel.shape[0]} '
                    'velocities (a state needs both for each joint)')
        extra = np.array([np.nan if k is None else pos[k] for k in self._extra_index], dtype=float)
        return pos[self._index], vel[self._index], extra

    def read_actuators(self, names: Sequence[str], position: Sequence[float]) -> np.ndarray:
        """The arm's actuator states from an ``actuator_states`` message (``JointState``: name[k] -> position[k]),
        by their (mapped) names; NaN for one the message lacks (or a message whose arrays do not fit)."""
        where = {n: k for k, n in enumerate(names)}
        pos = np.asarray(position, dtype=float)
        if pos.shape != (len(where),):
            return np.full(len(self.hardware_extras), np.nan)
        return np.array([pos[where[h]] if h in where else np.nan for h in self.hardware_extras], dtype=float)


def safe_command(u: np.ndarray, command_range: float) -> tuple[np.ndarray, bool, bool]:
    """What may go to a real valve: ``u`` clamped to ``|u| <= command_range``, and zero (the valve centred) in
    place of a command with a value that is not finite. Returns ``(command, clamped, not_finite)``."""
    u = np.asarray(u, dtype=float)
    if not np.isfinite(u).all():
        return np.zeros(u.shape), False, True
    if math.isinf(command_range):
        return u, False, False
    out = np.clip(u, -command_range, command_range)
    return out, bool((out != u).any()), False
