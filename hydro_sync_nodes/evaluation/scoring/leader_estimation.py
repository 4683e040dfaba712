"""How well and how fast the followers' leader estimators converged, against the design's bound.

The run's finite-time record holds each follower's convergence time and its bound
(``finite_time.leader_estimate``, written by the offline engine and by the recorder with
:mod:`hydro_sync_nodes.core.metrics.leader_estimation`); the scorer reads them from there and adds
the largest error after convergence from the estimates the bag holds (``shared_state``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .trace import RunTrace

__all__ = ['EstimatorConvergence', 'estimator_convergence']


@dataclass(frozen=True)
class EstimatorConvergence:
    """One follower's leader estimate: when it came within ``tolerance`` of the leader's position for
    good (NaN: never), the bound on that time (NaN: none within the run), the largest error after it."""

    follower: int
    time: float
    bound: float
    tolerance: float
    error_after: float

    def to_dict(self) -> dict[str, Any]:
        def f(v: float) -> float | None:
            return v if math.isfinite(v) else None
        return {'estimate_converged_at': f(self.time), 'estimate_bound': f(self.bound),
                'estimate_tolerance': self.tolerance, 'estimate_error_after': f(self.error_after)}


def _record(trace: RunTrace) -> dict[str, Any] | None:
    try:
        record = json.loads(trace.metadata.get('finite_time') or '{}').get('leader_estimate')
    except (ValueError, AttributeError):
        return None
    return record if isinstance(record, dict) and isinstance(record.get('per_follower'), list) else None


def _number(v: Any) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def estimator_convergence(trace: RunTrace) -> dict[int, EstimatorConvergence]:
    """Per 1-based follower with a leader estimate in the run and in its finite-time record; empty for a
    run without leader estimators (or a bag without the record)."""
    record = _record(trace)
    if record is None:
        return {}
    tolerance = _number(record.get('tolerance'))
    out = {}
    for i, (f, entry) in enumerate(zip(trace.followers, record['per_follower']), start=1):
        if f.leader_estimate is None or not isinstance(entry, dict):
            continue
        time, bound = _number(entry.get('converged_at')), _number(entry.get('bound'))
        err = np.abs(f.leader_estimate - trace.reference).max(axis=1)
        after = err[trace.t >= time - 1e-9] if math.isfinite(time) else err[:0]
        out[i] = EstimatorConvergence(i, time, bound, tolerance, float(after.max()) if after.size else math.nan)
    return out
