"""QoS profiles of the distributed system, as plain data (one place for nodes, docs and tests).

Every endpoint of every node uses one of the named profiles of :data:`PROFILES`. Offered
(publisher) and requested (subscription) profiles are paired so that they always match:
the reliability, deadline and liveliness lease a subscription requests are never stricter
than what the publishers offer.

Deadline and lease are wall-clock durations (DDS applies them in real time, not in sim time).
In ``lockstep`` mode the deadline is off: a step takes as long as the slowest process needs,
so a missed deadline would mean nothing; a dead peer is found by the liveliness lease and by
the nodes' wall-clock stall timeout. In ``realtime`` mode the streams get a deadline of
:data:`DEADLINE_PERIODS` control periods (at least :data:`MIN_DEADLINE`), so the plant notices
a follower that stopped commanding within a few periods and centres that arm's valve.

:func:`to_rclpy` is the only function here that imports ROS.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

__all__ = [
    'DEADLINE_PERIODS',
    'LIVELINESS_LEASE',
    'MIN_DEADLINE',
    'MODES',
    'PROFILES',
    'QosSpec',
    'STREAM_DEPTH',
    'profile',
    'stream_deadline',
    'to_rclpy',
]

MODES = ('lockstep', 'realtime')

STREAM_DEPTH = 1000
"""History depth of the recorded streams [messages]: a lagging recorder may fall this far behind
on one topic without losing a message (the lockstep plant never lets it fall further than
``recorder_window`` steps behind, see :mod:`hydro_sync_nodes.nodes.plant`)."""

CONTROL_DEPTH = 10
"""History depth of the stream subscriptions of followers, plant and leader [messages]."""

DEADLINE_PERIODS = 10
"""Realtime deadline of the streams, in control periods."""

MIN_DEADLINE = 0.005
"""Lower bound of the realtime deadline [s] (the 1 kHz timers here jitter by up to ~5-8 ms)."""

LIVELINESS_LEASE = 1.0
"""Liveliness lease of every stream and of ``/clock`` [s] (AUTOMATIC: the DDS participant
asserts it; a killed process is reported about one lease after its death). Long enough that a
process starved of CPU for a moment (2 cores, 6 processes) is not declared dead."""


@dataclass(frozen=True)
class QosSpec:
    """One QoS profile.

    Attributes:
        reliability: ``'reliable'`` or ``'best_effort'``.
        history: ``'keep_last'`` or ``'keep_all'``.
        depth: history depth [messages] (for ``keep_last``).
        durability: ``'volatile'`` or ``'transient_local'``.
        deadline: maximum period between messages [s], ``None`` for none (infinite).
        liveliness: ``'automatic'`` (the only kind used).
        lease: liveliness lease duration [s], ``None`` for infinite.
    """

    reliability: str
    history: str
    depth: int
    durability: str
    deadline: float | None
    liveliness: str
    lease: float | None


def stream_deadline(mode: str, dt: float) -> float | None:
    """Deadline of the streams [s]: none in lockstep, ``max(DEADLINE_PERIODS * dt, MIN_DEADLINE)`` in realtime."""
    if mode not in MODES:
        raise ValueError(f'unknown mode {mode!r}; expected one of {", ".join(MODES)}')
    return None if mode == 'lockstep' else max(DEADLINE_PERIODS * dt, MIN_DEADLINE)


_STREAM = QosSpec('reliable', 'keep_last', STREAM_DEPTH, 'volatile', None, 'automatic', LIVELINESS_LEASE)

PROFILES: dict[str, QosSpec] = {
    # offered by every publisher of a contract topic (state, commands, diagnostics, reference)
    'stream': _STREAM,
    # requested by followers, plant and leader on the contract topics they consume
    'stream_in': replace(_STREAM, depth=CONTROL_DEPTH),
    # requested by the recorder: deep history, no deadline (it is compatible with any deadline)
    'record': replace(_STREAM, deadline=None),
    # /clock from the plant, and the leader's own subscription that drives the reference
    'clock': QosSpec('reliable', 'keep_last', CONTROL_DEPTH, 'volatile', None, 'automatic', LIVELINESS_LEASE),
    # viz/arms from the plant, about 30 Hz: no deadline (a period is many steps)
    'viz': QosSpec('reliable', 'keep_last', 100, 'volatile', None, 'automatic', LIVELINESS_LEASE),
    # hydro_sync/node_status: latched so that late joiners see every node's last state
    'status': QosSpec('reliable', 'keep_last', 1, 'transient_local', None, 'automatic', None),
    'status_in': QosSpec('reliable', 'keep_last', 50, 'transient_local', None, 'automatic', None),
    # diagnostics: what diagnostic_updater offers (reliable, volatile, depth 10), so standard tools match
    'diagnostics': QosSpec('reliable', 'keep_last', 10, 'volatile', None, 'automatic', None),
    'diagnostics_in': QosSpec('reliable', 'keep_last', 100, 'volatile', None, 'automatic', None),
    # an external plant's joint_states, as the followers and the recorder request them: best effort matches a
    # reliable or best-effort publisher (joint_state_broadcaster offers reliable), no deadline or lease asked
    'hardware_in': QosSpec('best_effort', 'keep_last', CONTROL_DEPTH, 'volatile', None, 'automatic', None),
    'hardware_record': QosSpec('best_effort', 'keep_last', STREAM_DEPTH, 'volatile', None, 'automatic', None),
    # commands to an external plant: what a ros2_control forward command controller requests (system default)
    'hardware_out': QosSpec('reliable', 'keep_last', CONTROL_DEPTH, 'volatile', None, 'automatic', None),
}
"""Named profiles. ``deadline`` of the ``stream*`` profiles is filled per mode by :func:`profile`."""

_WITH_DEADLINE = ('stream', 'stream_in')


def profile(name: str, mode: str, dt: float) -> QosSpec:
    """Profile ``name`` for a run in ``mode`` with control period ``dt`` [s]."""
    spec = PROFILES[name]
    if name in _WITH_DEADLINE:
        spec = replace(spec, deadline=stream_deadline(mode, dt))
    return spec


def to_rclpy(spec: QosSpec) -> Any:
    """The ``rclpy.qos.QoSProfile`` of a :class:`QosSpec`."""
    from rclpy.duration import Duration
    from rclpy.qos import (
        DurabilityPolicy,
        HistoryPolicy,
        LivelinessPolicy,
        QoSProfile,
        ReliabilityPolicy,
    )

    kwargs: dict[str, Any] = {
        'history': HistoryPolicy.KEEP_LAST if spec.history == 'keep_last' else HistoryPolicy.KEEP_ALL,
        'depth': spec.depth,
        'reliability': ReliabilityPolicy.RELIABLE if spec.reliability == 'reliable' else ReliabilityPolicy.BEST_EFFORT,
        'durability': (DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == 'transient_local'
                       else DurabilityPolicy.VOLATILE),
        'liveliness': LivelinessPolicy.AUTOMATIC,
    }
    if spec.deadline is not None:
        kwargs['deadline'] = Duration(nanoseconds=int(round(spec.deadline * 1e9)))
    if spec.lease is not None:
        kwargs['liveliness_lease_duration'] = Duration(nanoseconds=int(round(spec.lease * 1e9)))
    return QoSProfile(**kwargs)


def to_rosbags(spec: QosSpec) -> Any:
    """The ``rosbags.interfaces.Qos`` of a :class:`QosSpec` (offered QoS recorded in a bag)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def span(seconds: float | None) -> QosTime:
        if seconds is None:
            return QosTime(9223372036, 854775807)
        ns = int(round(seconds * 1e9))
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    return Qos(
        QosHistory.KEEP_LAST if spec.history == 'keep_last' else QosHistory.KEEP_ALL,
        spec.depth,
        QosReliability.RELIABLE if spec.reliability == 'reliable' else QosReliability.BEST_EFFORT,
        QosDurability.TRANSIENT_LOCAL if spec.durability == 'transient_local' else QosDurability.VOLATILE,
        span(spec.deadline),
        span(None),
        QosLiveliness.AUTOMATIC,
        span(spec.lease),
        False,
    )
