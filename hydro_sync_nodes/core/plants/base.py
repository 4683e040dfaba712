"""Plant interface: pure dynamics with a declared state layout; time is owned by the caller.

Every plant state vector is laid out as ``[positions (n_joints), velocities (n_joints), extra]``
with ``d positions/dt = velocities``; ``extra`` holds actuator states such as chamber pressures.
The integrators in :mod:`hydro_sync_nodes.core.integrators` rely on this layout.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from functools import cached_property
from typing import ClassVar

import numpy as np

from ..errors import ConfigError

__all__ = ['Plant']


class Plant(ABC):
    """One follower's physical system.

    Subclasses set ``kind`` (the config name), and in ``__init__`` ``joint_names``,
    ``state_names`` (length ``n_states``), ``input_names`` (length ``n_inputs``) and
    ``internal_names`` (the named quantities :meth:`internals` returns, in order).
    """

    kind: ClassVar[str]
    lane_form: ClassVar[bool] = False
    """True if :meth:`lanes` is implemented (batch mode can run the plant)."""
    joint_names: tuple[str, ...]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    internal_names: tuple[str, ...]

    # cached: the names are set once in ``__init__`` and these are read in every integration step
    @cached_property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @cached_property
    def n_states(self) -> int:
        return len(self.state_names)

    @cached_property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @abstractmethod
    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Time derivative of the state.

        Args:
            t: time [s].
            x: state, (n_states,).
            u: actuator input held over the step, (n_inputs,).
            d: external disturbance force/torque on the joints, (n_joints,).

        Returns:
            dx/dt, (n_states,). Must not modify ``x``.
        """

    @classmethod
    def lanes(cls, plants: 'list[Plant]') -> 'Plant':
        """One plant that integrates every plant of ``plants`` (same kind) at once.

        Its states, inputs and disturbances carry one lane per plant on their last axis
        (:mod:`hydro_sync_nodes.core.lanes`): ``x`` (n_states, B), ``u`` (n_inputs, B),
        ``d`` (n_joints, B); lane ``b`` gives exactly what ``plants[b]`` gives alone.
        Plants that do not support this raise ConfigError.
        """
        raise ConfigError(f'plant {cls.kind!r} cannot run as lanes of a batch (only normalized_cylinder can)')

    def project(self, x: np.ndarray) -> np.ndarray:
        """Return ``x`` mapped back onto its admissible set (for example pressure clamps).

        Called by the integrators after every (sub-)step. Default: identity.
        """
        return x

    def positions(self, x: np.ndarray) -> np.ndarray:
        """Joint positions, (n_joints,)."""
        return x[: self.n_joints]

    def velocities(self, x: np.ndarray) -> np.ndarray:
        """Joint velocities, (n_joints,)."""
        return x[self.n_joints : 2 * self.n_joints]

    @property
    def extra_names(self) -> tuple[str, ...]:
        """Names of the extra (actuator) states after positions and velocities, e.g. chamber pressures.

        Sensors report them beside the joint states, on ``/arm_<i>/actuator_states``.
        """
        return self.state_names[2 * self.n_joints :]

    @property
    def input_range(self) -> float:
        """Largest accepted ``|u|`` per input (the valve's command range); ``inf`` when unbounded.

        A command outside it is not a physical valve position: the plant simulator rejects it
        (holds the previous command) instead of integrating it.
        """
        return math.inf

    def extra_states(self, x: np.ndarray) -> np.ndarray:
        """Extra (actuator) states, (n_states - 2 n_joints,)."""
        return x[2 * self.n_joints :]

    def internals(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Named internal quantities (pressures, flows, ...) in ``internal_names`` order."""
        return np.zeros(0)
