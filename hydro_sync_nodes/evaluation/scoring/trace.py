"""Time series of one run in the layout the metrics need (rows are samples)."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...engine.runlog import RunLog

__all__ = ['FollowerTrace', 'RunTrace', 'trace_from_runlog']


@dataclass
class FollowerTrace:
    """One follower's signals on the run's time base.

    Attributes:
        joint_names: plant joint names (unprefixed).
        position: (K, n) true joint positions (``/arm_<i>/plant_state``).
        velocity: (K, n) true joint velocities.
        command: (K, m) controller output u (``/arm_<i>/command``).
        applied_input: (K, m) input that reached the plant (after saturation and rate limit).
        diagnostic_names, diagnostics: controller diagnostics, (K, n_diag).
        internal_names, internals: plant internals, (K, n_int).
    """

    joint_names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    command: np.ndarray
    applied_input: np.ndarray
    diagnostic_names: tuple[str, ...] = ()
    diagnostics: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    internal_names: tuple[str, ...] = ()
    internals: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    measured_velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    """(K, n) the velocity the follower measured and shared (``joint_states``); empty if unknown."""
    leader_estimate: np.ndarray | None = None
    """(K, n) the follower's estimate of the leader's position (``shared_state``); None in a run without one."""


@dataclass
class RunTrace:
    """A whole run: time base, reference, followers and the ``hydro_sync`` metadata.

    Attributes:
        t: (K,) sim time [s] of each sample.
        reference: (K, n) leader positions at ``t``.
        followers: index 0 is ``/arm_1``.
        metadata: the ``hydro_sync`` record (strings), empty if the bag has none.
        source: where the trace came from (bag path or ``'<memory>'``).
    """

    t: np.ndarray
    reference: np.ndarray
    followers: list[FollowerTrace]
    metadata: dict[str, str] = field(default_factory=dict)
    source: str = '<memory>'
    reference_acceleration: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    """(K, n) leader accelerations at ``t``; empty if unknown."""
    measured: bool = False
    """The followers' states are the measured ``joint_states`` and their input the command: the bag has no
    ``plant_state`` (a run of real arms); else the true plant state and the applied input."""

    @property
    def dt(self) -> float:
        """Control period [s]: from the metadata, else the median stamp spacing."""
        if 'dt' in self.metadata:
            return float(self.metadata['dt'])
        if len(self.t) < 2:
            return 0.0
        return float(np.median(np.diff(self.t)))

    @property
    def injection_times(self) -> tuple[float, ...]:
        raw = self.metadata.get('injection_times')
        return tuple(float(x) for x in json.loads(raw)) if raw else ()

    @property
    def metrics_config(self) -> dict[str, Any]:
        """The scenario's ``metrics`` section (follower, eps, t_w, t_d, st2_all), empty if unknown."""
        raw = self.metadata.get('metrics')
        try:
            value = json.loads(raw) if raw else {}
        except ValueError:
            return {}
        return value if isinstance(value, dict) else {}


def trace_from_runlog(log: RunLog) -> RunTrace:
    """Trace of an in-memory run (no bag round trip)."""
    followers = [
        FollowerTrace(
            joint_names=f.joint_names,
            position=f.true_position,
            velocity=f.true_velocity,
            command=f.command,
            applied_input=f.applied_input,
            diagnostic_names=f.diagnostic_names,
            diagnostics=f.diagnostics,
            internal_names=f.internal_names,
            internals=f.internals,
            measured_velocity=f.measured_velocity,
            leader_estimate=f.leader_estimate_position,
        )
        for f in log.followers
    ]
    return RunTrace(t=log.t, reference=log.reference_position, followers=followers, metadata=dict(log.metadata),
                    reference_acceleration=log.reference_acceleration)
