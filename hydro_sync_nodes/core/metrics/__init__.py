"""Tracking, settling, energy and synchronization metrics (spec Section 5).

Everything here is pure numpy and vectorised over samples: scoring one follower on a 20 s
record at 1 kHz (every metric of :func:`score_follower`) takes about a millisecond.

Signal layout:

- ``t``: (K,) sample stamps [s], finite and strictly increasing. Uniform spacing is not
  required (stamps recorded from bags are accepted as they are).
- ``e``: (K,) scalar error (position stage, [m]) or (K, n) vector error (angle stage,
  n joints, [rad]); the sample axis comes first. Vector errors are reduced to their
  per-sample Euclidean norm ``|e_k| = sqrt(sum_j e_kj**2)`` before any band test or peak,
  and RMSE sums over components (see :data:`METRIC_DEFINITIONS`).
- ``u``: (K,) or (K, m) actuator command; energies sum over components.
- ``positions`` (synchronization): (N, K) or (N, K, n), rows are followers.

Time tolerance: a stamp that lies within ``tol`` of a window boundary counts as lying on it,
with ``tol = 1e-6 * min(diff(t)) + 8 * ulp(max(|t_0|, |t_end|) + t_w)``. It absorbs the
rounding in ``t_k + t_w`` and in stamps accumulated as ``t += dt`` while staying far below
one sample spacing (for any record whose float stamps resolve their own spacing), so it never
merges two distinct samples.

Inputs must be finite; a record containing NaN or inf is rejected with
:class:`~hydro_sync_nodes.core.errors.ConfigError` rather than scored. Metrics that are
undefined for a valid record (e.g. a follower that never settles) are NaN.

The metric table (:mod:`.table`) holds every metric's label, unit, format, definition and the
tables it appears in; other packages add metrics to it (:class:`Metric`, :func:`register`).
"""
from __future__ import annotations

from .actuation import (
    ChatteringIndex,
    PressureStats,
    chamber_pressure_columns,
    chattering_index,
    clipped_share,
    event_count,
    peak_per_injection,
    pressure_stats,
    saturation_share,
)
from .base import (
    DEFAULT_EPS,
    DEFAULT_T_D,
    DEFAULT_T_W,
    PRESSURE_LIMIT_RTOL,
    SATURATION_RTOL,
    ST2_VARIANTS,
    ControlEnergy,
    FollowerScore,
    PeakError,
    St2Result,
    SyncScore,
    time_tolerance,
)
from . import table
from .sync import SyncPair, consensus_error, sync_error, sync_pairs, tracking_error
from .table import METRIC_DEFINITIONS, METRICS, FollowerSeries, Metric, register
from .tracking import control_energy, peak_error, rmse, score_follower, settling_time, st1, st2, st2_all

__all__ = [
    'DEFAULT_EPS',
    'DEFAULT_T_D',
    'DEFAULT_T_W',
    'METRICS',
    'METRIC_DEFINITIONS',
    'PRESSURE_LIMIT_RTOL',
    'SATURATION_RTOL',
    'ST2_VARIANTS',
    'ChatteringIndex',
    'ControlEnergy',
    'FollowerScore',
    'FollowerSeries',
    'Metric',
    'PeakError',
    'PressureStats',
    'St2Result',
    'SyncPair',
    'SyncScore',
    'chamber_pressure_columns',
    'chattering_index',
    'clipped_share',
    'consensus_error',
    'control_energy',
    'event_count',
    'peak_error',
    'peak_per_injection',
    'pressure_stats',
    'register',
    'rmse',
    'score_follower',
    'settling_time',
    'st1',
    'st2',
    'st2_all',
    'saturation_share',
    'sync_error',
    'sync_pairs',
    'table',
    'time_tolerance',
    'tracking_error',
]

