"""In-memory record of one run, laid out as the topic contract (one row per control step).

Arrays are (K, width) with K control steps; row k belongs to sim time ``t[k] = k * dt``.
The bag layer turns a :class:`RunLog` into messages (``hydro_sync_nodes.bag.export``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ['FollowerLog', 'RunLog']


@dataclass
class FollowerLog:
    """Per-step signals of one follower (all float64).

    Attributes:
        joint_names: plant joint names (without the ``arm_<i>/`` prefix).
        input_names: plant input names (without prefix).
        diagnostic_names: controller diagnostic names, in column order of ``diagnostics``.
        internal_names: plant internal names, in column order of ``internals``
            (the first n_joints are ``disturbance/<joint>``).
        extra_names: names of the measured extra plant states (``Plant.extra_names``), may be empty.
        measured_position, measured_velocity: (K, n_joints), what ``/arm_<i>/joint_states`` carries
            (and ``/arm_<i>/shared_state``: a follower shares its measured position and velocity, and its
            leader estimate where it has one).
        measured_extra: (K, n_extra), measured extra states, ``/arm_<i>/actuator_states`` (named
            ``arm_<i>/<extra name>``, the value in ``position``).
        command: (K, n_inputs), controller output u (``/arm_<i>/command`` effort).
        diagnostics: (K, n_diag).
        true_position, true_velocity: (K, n_joints), ``/arm_<i>/plant_state``.
        applied_input: (K, n_inputs), input after saturation and rate limit (``plant_state`` effort).
        internals: (K, n_internal), ``/arm_<i>/plant_internals``.
        leader_estimate_position, leader_estimate_velocity: (K, n_joints), the follower's estimate of
            the leader (``shared_state`` after the measured joints), or None in a run without leader
            estimators.
        leader_estimate_age: (K,) int, the estimate's age in steps (``shared_state``'s ``time_from_start``
            over dt), or None.
    """

    joint_names: tuple[str, ...]
    input_names: tuple[str, ...]
    diagnostic_names: tuple[str, ...]
    internal_names: tuple[str, ...]
    extra_names: tuple[str, ...]
    measured_position: np.ndarray
    measured_velocity: np.ndarray
    measured_extra: np.ndarray
    command: np.ndarray
    diagnostics: np.ndarray
    true_position: np.ndarray
    true_velocity: np.ndarray
    applied_input: np.ndarray
    internals: np.ndarray
    leader_estimate_position: np.ndarray | None = None
    leader_estimate_velocity: np.ndarray | None = None
    leader_estimate_age: np.ndarray | None = None


@dataclass
class RunLog:
    """Everything one run produced.

    Attributes:
        t: (K,) sim time of each step [s], ``t[k] = k * dt`` exactly as ``k * dt_ns`` nanoseconds.
        dt: control period [s].
        leader_joint_names: reference joint names (without ``leader/`` prefix).
        reference_position, reference_velocity, reference_acceleration: (K, n_joints).
        followers: one :class:`FollowerLog` per follower, index 0 = ``/arm_1``.
        metadata: the ``hydro_sync`` metadata (resolved config YAML, versions, ...), str -> str.
    """

    t: np.ndarray
    dt: float
    leader_joint_names: tuple[str, ...]
    reference_position: np.ndarray
    reference_velocity: np.ndarray
    reference_acceleration: np.ndarray
    followers: list[FollowerLog]
    metadata: dict[str, str] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)
