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
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Iterable, Literal, NamedTuple, Sequence

import numpy as np

from .errors import ConfigError
from .graph import Topology

__all__ = [
    'METRIC_DEFINITIONS',
    'PRESSURE_LIMIT_RTOL',
    'SATURATION_RTOL',
    'ST2_VARIANTS',
    'ChatteringIndex',
    'ControlEnergy',
    'FollowerScore',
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
    'rmse',
    'score_follower',
    'settling_time',
    'st1',
    'st2',
    'st2_all',
    'saturation_share',
    'sync_error',
    'sync_pairs',
    'time_tolerance',
    'tracking_error',
]

St2Variant = Literal['first_entry', 'first_exit']
ST2_VARIANTS: tuple[str, ...] = ('first_entry', 'first_exit')

#: Default tolerance band [m] and dwell window [s] (spec 5.3, identical for all methods).
DEFAULT_EPS = 0.025
DEFAULT_T_W = 1.0
#: Default disturbance instant used for ST2 [s] (spec 5.3: first injection).
DEFAULT_T_D = 3.0

_REL_TOL = 1e-6
_ULPS = 8.0
#: Relative tolerance of "at the saturation limit": ``|u| >= limit * (1 - SATURATION_RTOL)``.
SATURATION_RTOL = 1e-9
#: Relative tolerance of "command differs from applied input".
_CLIP_RTOL = 1e-12
#: Width of the pressure-limit bands as a fraction of ``p_supply - p_tank`` (0.1 %).
PRESSURE_LIMIT_RTOL = 1e-3

METRIC_DEFINITIONS: dict[str, str] = {
    'rmse': (
        'Root-mean-square tracking error over the whole record, RMSE = sqrt((1/K) * sum_k |e_k|^2), '
        'where e_k = x_i - x_0 - Delta_i is the original (not consensus) error of the evaluated '
        'follower at sample k and K the number of samples. For a vector error (angle stage, '
        'shape (K, n)) |e_k| is the Euclidean norm over joints, so RMSE = sqrt((1/K) * sum_k sum_j '
        'e_kj^2). Unit: that of e ([m] position stage, [rad] angle stage). Never NaN for a valid record.'
    ),
    'energy_u2': (
        'Control energy E = integral of u^2 dt, approximated by the rectangle rule '
        'E = sum_k dt_k * |u_k|^2 with dt_k = T_s (the control period) unless per-sample widths are '
        'given. For a vector input (shape (K, m)) |u_k|^2 sums the squares of all components. '
        'Unit: [u]^2 * s (normalised valve command: s). This is the primary energy figure of the '
        'comparison tables. Never NaN for a valid record.'
    ),
    'energy_l2': (
        'L2 norm of the control input, ||u||_L2 = sqrt(energy_u2) = sqrt(sum_k dt_k * |u_k|^2). '
        'Unit: [u] * s^(1/2). Reported next to energy_u2 because the source does not say which of '
        'the two it tabulated. Never NaN for a valid record.'
    ),
    'settling_time': (
        'Settling instant: the earliest sample stamp t_k with start <= t_k <= end such that '
        'ok(t_k) holds, where ok(t) means |e(t_j)| <= eps for every sample t_j in [t, t + T_w] '
        '(band boundary inclusive, eps = 0.025, T_w = 1 s by default). A window must fit in the '
        'record (t + T_w <= t_end); windows running past the last sample are not admissible. '
        'Stamps within tol = 1e-6 * min(diff(t)) (plus a few ulps) of a window edge count as on '
        'the edge. Unit: [s], absolute (same time base as t). NaN if no sample qualifies.'
    ),
    'st1': (
        'Initial-convergence time ST1 = min{t_k in [t_0, t_d - T_w] : ok(t_k)} - t_0, with ok as '
        'in settling_time, t_0 the start of the run (the first stamp unless given) and t_d the '
        'disturbance instant (3 s by default), so the dwell window must end before the disturbance '
        'acts. Unit: [s]. NaN if the error has not settled before the disturbance.'
    ),
    'st2': (
        'Post-disturbance recovery time ST2 = min{t_k >= t_d : ok(t_k)} - t_d (variant '
        '"first_entry", the spec definition). It is 0 when the error stays in the band during '
        '[t_d, t_d + T_w], and NaN when it never settles with a full dwell window before the end '
        'of the record (t_k <= t_end - T_w). Differences within the time tolerance of 0 are '
        'reported as exactly 0. Unit: [s].'
    ),
    'st2_first_exit': (
        'ST2 measured from the first exit from the band after t_d (variant "first_exit"): '
        'ST2_exit = min{t_k >= t_x : ok(t_k)} - t_x, where t_x is the first sample at or after t_d '
        'with |e| > eps. Equivalently ST2_exit = ST2 - (t_x - t_d) when the error leaves the band '
        'before it settles; otherwise ST2_exit = ST2 (in particular 0 when ST2 = 0: an exit after a '
        'completed dwell window is not attributed to this disturbance). NaN when ST2 is NaN. Unit: [s].'
    ),
    'st2_per_injection': (
        'ST2 evaluated separately for each disturbance injection instant (3, 6, 9, 12, 15 s in '
        'scenario S0), each measured from its own instant with the chosen variant. By default '
        'the dwell window may run past the next injection, up to the end of the record, exactly '
        'as for the scalar ST2; with the segment option the window must end by the next '
        'injection (NaN if the follower has not recovered by then). Unit: [s], one value per '
        'injection. Each value is NaN under the ST2 rules.'
    ),
    'st2_max': (
        'Worst-case recovery max_j ST2_j over the per-injection values. NaN if any injection '
        'never settles, and NaN when no injection instants were given. Unit: [s].'
    ),
    'peak_error': (
        'Peak absolute error max |e_k| over the samples with t_k >= t_d (t_d inclusive; over the '
        'whole record when no instant is given). Vector errors use the per-sample Euclidean norm. '
        'Unit: that of e. NaN if no sample lies at or after t_d.'
    ),
    'peak_time': (
        'Stamp t_k of the peak absolute error (the earliest one on ties). Unit: [s], absolute. '
        'NaN when peak_error is NaN.'
    ),
    'sync_max': (
        'Synchronization error between followers: max over sample k and pairs i < j of '
        '|(x_i,k - Delta_i) - (x_j,k - Delta_j)| (Euclidean norm over joints for vector states). '
        'It is 0 for identical followers and equals the offset for two followers that differ by a '
        'constant. Unit: that of x. Requires at least two followers.'
    ),
    'sync_rms': (
        'RMS synchronization error sqrt(mean over k and pairs i < j of |(x_i,k - Delta_i) - '
        '(x_j,k - Delta_j)|^2). The per-pair values (max and RMS over time, symmetric N x N '
        'matrices with zero diagonal) are also reported. Unit: that of x.'
    ),
    'consensus_error': (
        'Local neighbourhood (consensus) error of follower i, eps_i = sum_j a_ij [(x_i - Delta_i) - '
        '(x_j - Delta_j)] + b_i (x_i - x_0 - Delta_i), i.e. eps = ((L + B) kron I_n) delta with '
        'delta_i = x_i - x_0 - Delta_i (spec 1.2). A signal with the shape of the positions, not a '
        'scalar; its RMS or peak is taken with the functions above. Unit: that of x.'
    ),
    'sync_pairs': (
        'Synchronization error of each follower pair i < j separately: max over k and RMS over k of '
        '|(x_i,k - Delta_i) - (x_j,k - Delta_j)| (the off-diagonal entries of the pairwise '
        'matrices of sync_max / sync_rms). Unit: that of x. Requires at least two followers.'
    ),
    'saturation_share': (
        'Fraction of samples at which the applied input is at the actuator saturation limit: '
        '(1/K) * #{k : max_j |u_kj| >= u_sat * (1 - 1e-9)}, with u the input that reached the plant '
        '(after saturation and rate limit) and u_sat the scenario\'s nonideal.saturation. A sample of '
        'a vector input counts once if any channel is at the limit. Unitless, in [0, 1]. Not '
        'defined (reported as null with the reason) when the scenario has no saturation (u_sat = inf).'
    ),
    'saturation_limit': (
        'The actuator saturation |u| <= u_sat of the scenario (nonideal.saturation), read from the '
        'resolved scenario recorded in the bag. Null when the scenario has none (inf). Unit: [u].'
    ),
    'clipped_share': (
        'Fraction of samples at which the controller command differs from the applied input, i.e. '
        'the actuator clipped it by saturation or rate limit: (1/K) * #{k : exists j with '
        '|c_kj - u_kj| > 1e-12 * |c_kj|}, c the command and u the applied input. Unitless, in [0, 1]; '
        '0 for an ideal actuator.'
    ),
    'chattering': (
        'Chattering index of the applied input: total variation per second, per input channel j '
        'TV_j = sum_{k=0}^{K-2} |u_{k+1,j} - u_kj| / (t_{K-1} - t_0); overall = sum_j TV_j (the total '
        'variation in the 1-norm). Unit: [u]/s. chattering_command is the same index of the '
        'controller command before the actuator.'
    ),
    'chattering_command': (
        'Chattering index of the controller command c (before saturation and rate limit), defined '
        'as chattering with c in place of u: sum_j sum_k |c_{k+1,j} - c_kj| / (t_{K-1} - t_0). Unit: [u]/s.'
    ),
    'events': (
        'Number of controller events (ETASMC: updates of the held command): the last value of the '
        'diagnostics column named "events". Null when the controller has no such column.'
    ),
    'peak_per_injection': (
        'Peak absolute error after each disturbance injection: for injection j, max |e_k| over the '
        'samples with t_j <= t_k < t_{j+1} (up to the end of the record for the last injection; '
        'boundaries within the time tolerance), and the stamp of that peak. Vector errors use the '
        'per-sample Euclidean norm. Unit: that of e; NaN for a window without samples.'
    ),
    'pressure_peak': (
        'Peak chamber pressure max_k max_c P_c,k over the chamber-pressure internals of the plant '
        '(internal names p1, p2, p1/<joint>, ... or containing "pressure"). Unit: [Pa]. Only for '
        'plants that record chamber pressures.'
    ),
    'time_at_supply': (
        'Time spent at the supply-pressure limit: dt * #{k : max_c P_c,k >= P_s - tol}, tol = 1e-3 * '
        '(P_s - P_r), with P_s, P_r the supply and tank pressures of the plant parameters '
        '(rectangle rule, dt the control period). Per chamber it counts that chamber only. Unit: [s].'
    ),
    'time_at_tank': (
        'Time spent at the tank-pressure limit: dt * #{k : min_c P_c,k <= P_r + tol}, tol as in '
        'time_at_supply. Unit: [s].'
    ),
    'time_at_pressure_limit': (
        'Time during which any chamber is at either pressure limit: dt * #{k : exists c with '
        'P_c,k >= P_s - tol or P_c,k <= P_r + tol}. Unit: [s].'
    ),
}


# --------------------------------------------------------------------------------------------
# Result objects
# --------------------------------------------------------------------------------------------


class ControlEnergy(NamedTuple):
    """Control energy of one command record.

    Attributes:
        energy_u2: ``sum_k dt_k * |u_k|^2`` (integral of u^2) [u^2 s].
        energy_l2: ``sqrt(energy_u2)``, the L2 norm of u [u s^0.5].
    """

    energy_u2: float
    energy_l2: float


class PeakError(NamedTuple):
    """Largest absolute error and when it occurred.

    Attributes:
        value: ``max |e_k|`` over the selected samples (NaN if none).
        time: stamp of the first sample attaining it [s] (NaN if none).
    """

    value: float
    time: float


@dataclass(frozen=True)
class St2Result:
    """Recovery times after several disturbance injections.

    Attributes:
        injection_times: the injection instants [s], ascending.
        per_injection: ST2 after each instant [s] (NaN where it never settles).
        worst: ``max(per_injection)``, NaN if any entry is NaN.
        variant: ``'first_entry'`` or ``'first_exit'``.
        segment: True if each dwell window had to end by the next injection.
    """

    injection_times: tuple[float, ...]
    per_injection: tuple[float, ...]
    worst: float
    variant: str
    segment: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe plain dict (non-finite numbers become ``None``)."""
        return {f.name: _json_safe(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class FollowerScore:
    """All scalar metrics of one evaluated follower (see :data:`METRIC_DEFINITIONS`).

    Attributes:
        rmse: RMSE of the original tracking error over the record.
        st1: initial-convergence time [s] (NaN: not settled before the disturbance).
        st2: recovery time after ``t_d`` [s] (NaN: never settles).
        st2_max: worst ST2 over ``injection_times`` [s] (NaN if any is NaN or none given).
        st2_per_injection: ST2 after each injection instant [s].
        injection_times: the instants used for ``st2_per_injection`` [s].
        energy_u2: integral of u^2 [u^2 s].
        energy_l2: L2 norm of u [u s^0.5].
        peak_error: max |e| at or after ``t_d``.
        peak_time: stamp of that peak [s].
        t_d: disturbance instant used for ST1/ST2/peak [s].
        eps: tolerance band.
        t_w: dwell window [s].
        st2_variant: ``'first_entry'`` (spec) or ``'first_exit'``.
        segment: True if each per-injection window had to end by the next injection.
        n_samples: number of samples K.
    """

    rmse: float
    st1: float
    st2: float
    st2_max: float
    st2_per_injection: tuple[float, ...]
    injection_times: tuple[float, ...]
    energy_u2: float
    energy_l2: float
    peak_error: float
    peak_time: float
    t_d: float
    eps: float
    t_w: float
    st2_variant: str
    segment: bool
    n_samples: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe plain dict: tuples become lists and NaN/inf become ``None``."""
        return {f.name: _json_safe(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True, eq=False)
class SyncScore:
    """Pairwise synchronization error between followers.

    Attributes:
        max_error: max over time and pairs ``i < j`` of the pairwise distance.
        rms_error: RMS over time and pairs ``i < j`` of the pairwise distance.
        pairwise_max: (N, N) max over time of ``|x_i - x_j|``, symmetric, zero diagonal.
        pairwise_rms: (N, N) RMS over time of ``|x_i - x_j|``, symmetric, zero diagonal.
        spread: (K,) largest pairwise distance at each sample.
    """

    max_error: float
    rms_error: float
    pairwise_max: np.ndarray
    pairwise_rms: np.ndarray
    spread: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary: the two scalars and the pairwise matrices as nested lists."""
        return {
            'max_error': _json_safe(self.max_error),
            'rms_error': _json_safe(self.rms_error),
            'pairwise_max': _json_safe(self.pairwise_max.tolist()),
            'pairwise_rms': _json_safe(self.pairwise_rms.tolist()),
        }


def _json_safe(value: Any) -> Any:
    if isinstance(value, (tuple, list)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


# --------------------------------------------------------------------------------------------
# Input validation (one-line ConfigError messages naming the argument)
# --------------------------------------------------------------------------------------------


def _as_float_array(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f'{name} must be an array of numbers') from None
    if arr.size == 0:
        raise ConfigError(f'{name} must not be empty')
    if not np.all(np.isfinite(arr)):
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        index = where[0] if len(where) == 1 else where
        raise ConfigError(f'{name} contains NaN or inf (first at index {index})')
    return arr


def _scalar(name: str, value: Any) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise ConfigError(f'{name} must be a number, got {value!r}')
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name} must be a number, got {value!r}') from None
    if not math.isfinite(v):
        raise ConfigError(f'{name} must be finite, got {v!r}')
    return v


def _check_eps(eps: Any) -> float:
    v = _scalar('eps', eps)
    if v <= 0.0:
        raise ConfigError(f'eps must be > 0, got {v!r}')
    return v


def _check_t_w(t_w: Any) -> float:
    v = _scalar('t_w', t_w)
    if v < 0.0:
        raise ConfigError(f't_w must be >= 0, got {v!r}')
    return v


def _check_time(t: Any, name: str = 't') -> np.ndarray:
    arr = _as_float_array(name, t)
    if arr.ndim != 1:
        raise ConfigError(f'{name} must be one-dimensional (K,), got shape {arr.shape}')
    if arr.size > 1:
        steps = np.diff(arr)
        if np.any(steps <= 0.0):
            k = int(np.flatnonzero(steps <= 0.0)[0]) + 1
            raise ConfigError(
                f'{name} must be strictly increasing, but {name}[{k}]={float(arr[k])!r} '
                f'<= {name}[{k - 1}]={float(arr[k - 1])!r}'
            )
    return arr


def _check_signal(name: str, value: Any, k: int | None = None) -> np.ndarray:
    """Validate a (K,) or (K, n) signal; return it as float array."""
    arr = _as_float_array(name, value)
    if arr.ndim not in (1, 2):
        raise ConfigError(f'{name} must have shape (K,) or (K, n), got shape {arr.shape}')
    if k is not None and arr.shape[0] != k:
        hint = ''
        if arr.ndim == 2 and arr.shape[1] == k:
            hint = ' (samples go along axis 0; transpose a signals-by-time array)'
        raise ConfigError(f'{name} has {arr.shape[0]} samples along axis 0 but t has {k}{hint}')
    return arr


def _magnitude(e: np.ndarray) -> np.ndarray:
    """Per-sample absolute value (K,) of a (K,) or Euclidean norm of a (K, n) signal."""
    if e.ndim == 1:
        return np.abs(e)
    return np.sqrt(np.einsum('kj,kj->k', e, e))


def _check_variant(variant: Any, name: str = 'variant') -> str:
    if not isinstance(variant, str) or variant not in ST2_VARIANTS:
        raise ConfigError(f'{name} must be one of {list(ST2_VARIANTS)}, got {variant!r}')
    return str(variant)


def time_tolerance(t: np.ndarray, t_w: float = 0.0) -> float:
    """Tolerance [s] within which a stamp is treated as lying on a window boundary.

    ``1e-6 * min(diff(t)) + 8 * ulp(max(|t_0|, |t_end|) + t_w)``: small against one sample
    spacing, large against rounding in ``t_k + t_w`` or in stamps accumulated as ``t += dt``.

    Args:
        t: (K,) strictly increasing stamps [s] (not re-validated here).
        t_w: dwell window [s] added to the stamps.
    """
    t = np.asarray(t, dtype=float)
    scale = max(abs(float(t[0])), abs(float(t[-1]))) + abs(float(t_w))
    tol = _ULPS * float(np.spacing(scale)) if scale > 0.0 else 0.0
    if t.size > 1:
        tol += _REL_TOL * float(np.min(np.diff(t)))
    return tol


# --------------------------------------------------------------------------------------------
# Settling-time machinery
# --------------------------------------------------------------------------------------------


class _BandTable:
    """O(K) precomputation answering "first settling sample in an index range" in O(log K).

    ``next_bad[k]``: first index ``j >= k`` with ``|e_j| > eps`` (K if none).
    ``next_ok[k]``: first index ``j >= k`` whose dwell window is admissible and violation-free
    (K if none). A window starting at ``k`` is violation-free iff the first violation at or
    after ``k`` lies strictly beyond ``t_k + t_w + tol``.
    """

    def __init__(self, t: np.ndarray, mag: np.ndarray, eps: float, t_w: float) -> None:
        k = t.size
        self.t = t
        self.t_w = t_w
        self.tol = time_tolerance(t, t_w)
        index = np.arange(k)
        bad = ~(mag <= eps)
        self.next_bad = _next_true(bad, index)
        t_ext = np.append(t, np.inf)
        window_end = t + (t_w + self.tol)
        admissible = t + t_w <= t[-1] + self.tol
        ok = admissible & (t_ext[self.next_bad] > window_end)
        self.next_ok = _next_true(ok, index)

    def first_index(self, start: float | None, end: float | None) -> int:
        """Index of the first settling sample with ``start <= t_k <= end`` (within tol), or -1."""
        t, tol = self.t, self.tol
        lo = 0 if start is None else int(np.searchsorted(t, start - tol, side='left'))
        hi = t.size - 1 if end is None else int(np.searchsorted(t, end + tol, side='right')) - 1
        if lo >= t.size or lo > hi:
            return -1
        j = int(self.next_ok[lo])
        return j if j <= hi else -1

    def settle_time(self, start: float | None, end: float | None) -> float:
        j = self.first_index(start, end)
        return float(self.t[j]) if j >= 0 else math.nan

    def recovery(self, t_d: float, variant: str, end: float | None = None) -> float:
        """ST2 after ``t_d`` under ``variant``, optionally requiring ``t_k <= end``."""
        j = self.first_index(t_d, end)
        if j < 0:
            return math.nan
        st = self._snap(float(self.t[j]) - t_d)
        if variant == 'first_entry' or st == 0.0:
            return st
        # first_exit: measure from the first violation at or after t_d if it precedes t_j
        # (it always does when the first window start after t_d is not ok).
        lo = int(np.searchsorted(self.t, t_d - self.tol, side='left'))
        x = int(self.next_bad[lo])
        if x >= j:
            return st
        return self._snap(float(self.t[j]) - float(self.t[x]))

    def _snap(self, dt: float) -> float:
        return 0.0 if abs(dt) <= self.tol else dt


def _next_true(mask: np.ndarray, index: np.ndarray) -> np.ndarray:
    """For each k, the first j >= k with mask[j] (len(mask) if none), by a reverse running min."""
    n = mask.size
    candidates = np.where(mask, index, n)
    return np.minimum.accumulate(candidates[::-1])[::-1]


def _table(t: Any, e: Any, eps: Any, t_w: Any) -> _BandTable:
    tt = _check_time(t)
    ee = _check_signal('e', e, tt.size)
    return _BandTable(tt, _magnitude(ee), _check_eps(eps), _check_t_w(t_w))


def _optional_time(name: str, value: Any) -> float | None:
    return None if value is None else _scalar(name, value)


# --------------------------------------------------------------------------------------------
# Public metrics
# --------------------------------------------------------------------------------------------


def rmse(e: Any) -> float:
    """Root-mean-square error over all samples.

    Args:
        e: (K,) scalar or (K, n) vector error. For vectors the squared Euclidean norm of
            each sample is averaged: ``sqrt(mean_k sum_j e_kj^2)``.

    Returns:
        The RMSE, in the unit of ``e``.
    """
    ee = _check_signal('e', e)
    sq = ee * ee
    if ee.ndim == 2:
        sq = sq.sum(axis=1)
    return float(np.sqrt(np.mean(sq)))


def control_energy(u: Any, dt: Any) -> ControlEnergy:
    """Integral of u^2 (rectangle rule) and the L2 norm of u.

    Args:
        u: (K,) or (K, m) command; for vectors the squares of all components are summed.
        dt: control period [s] (> 0), or (K,) per-sample rectangle widths [s] for
            non-uniformly sampled commands.

    Returns:
        ``ControlEnergy(energy_u2=sum_k dt_k |u_k|^2, energy_l2=sqrt(energy_u2))``.
    """
    uu = _check_signal('u', u)
    sq = uu * uu
    if uu.ndim == 2:
        sq = sq.sum(axis=1)
    if np.ndim(dt) == 0:
        h = _scalar('dt', dt)
        if h <= 0.0:
            raise ConfigError(f'dt must be > 0, got {h!r}')
        e2 = h * float(np.sum(sq))
    else:
        w = _as_float_array('dt', dt)
        if w.shape != (uu.shape[0],):
            raise ConfigError(f'dt must be a scalar or have shape ({uu.shape[0]},) to match u, got shape {w.shape}')
        if np.any(w <= 0.0):
            raise ConfigError('dt must be > 0 at every sample')
        e2 = float(np.dot(w, sq))
    return ControlEnergy(e2, math.sqrt(e2))


def settling_time(
    t: Any,
    e: Any,
    eps: float = DEFAULT_EPS,
    t_w: float = DEFAULT_T_W,
    start: float | None = None,
    end: float | None = None,
) -> float:
    """Earliest stamp from which the error stays in the band for a full dwell window.

    Returns the smallest ``t_k`` with ``start <= t_k <= end`` such that ``|e_j| <= eps`` for
    every sample ``t_j`` in ``[t_k, t_k + t_w]``. Windows with ``t_k + t_w > t_end`` are not
    admissible. Boundaries are compared with the tolerance of :func:`time_tolerance`. The
    computation is O(K): a reverse running minimum gives, for each sample, the next band
    violation and then the next admissible violation-free window start.

    Args:
        t: (K,) strictly increasing stamps [s].
        e: (K,) or (K, n) error; vectors use the per-sample Euclidean norm.
        eps: band half-width (> 0), unit of ``e``.
        t_w: dwell window [s] (>= 0).
        start: earliest admissible window start [s]; None for no lower bound.
        end: latest admissible window start [s]; None for no upper bound.

    Returns:
        The settling stamp [s] in the time base of ``t``, or NaN if none qualifies.
    """
    table = _table(t, e, eps, t_w)
    return table.settle_time(_optional_time('start', start), _optional_time('end', end))


def st1(
    t: Any,
    e: Any,
    t_d: float = DEFAULT_T_D,
    eps: float = DEFAULT_EPS,
    t_w: float = DEFAULT_T_W,
    *,
    t0: float | None = None,
) -> float:
    """Initial-convergence time ST1 (spec 5.3).

    ``ST1 = min{t_k in [t0, t_d - t_w] : ok(t_k)} - t0``: the error must have settled with a
    whole dwell window before the disturbance instant.

    Args:
        t: (K,) strictly increasing stamps [s].
        e: (K,) or (K, n) error.
        t_d: disturbance instant [s], same time base as ``t``.
        eps: band half-width (> 0).
        t_w: dwell window [s] (>= 0).
        t0: start of the run [s]; defaults to ``t[0]``.

    Returns:
        ST1 [s], or NaN if not settled before the disturbance.
    """
    table = _table(t, e, eps, t_w)
    return _st1(table, _scalar('t_d', t_d), _optional_time('t0', t0))


def _st1(table: _BandTable, t_d: float, t0: float | None) -> float:
    origin = float(table.t[0]) if t0 is None else t0
    settled = table.settle_time(origin, t_d - table.t_w)
    return math.nan if math.isnan(settled) else table._snap(settled - origin)


def st2(
    t: Any,
    e: Any,
    t_d: float = DEFAULT_T_D,
    eps: float = DEFAULT_EPS,
    t_w: float = DEFAULT_T_W,
    *,
    variant: St2Variant = 'first_entry',
) -> float:
    """Post-disturbance recovery time ST2 (spec 5.3).

    ``'first_entry'`` (spec): ``min{t_k >= t_d : ok(t_k)} - t_d``, 0 if the error never
    leaves the band during ``[t_d, t_d + t_w]``. ``'first_exit'``: measured from the first
    out-of-band sample at or after ``t_d`` instead; it equals the first-entry value when the
    error settles without leaving the band (in particular 0 stays 0).

    Args:
        t: (K,) strictly increasing stamps [s].
        e: (K,) or (K, n) error.
        t_d: disturbance instant [s].
        eps: band half-width (> 0).
        t_w: dwell window [s] (>= 0).
        variant: ``'first_entry'`` or ``'first_exit'``.

    Returns:
        ST2 [s], or NaN if the error never settles before ``t_end - t_w``.
    """
    v = _check_variant(variant)
    table = _table(t, e, eps, t_w)
    return table.recovery(_scalar('t_d', t_d), v)


def _check_injections(injection_times: Any) -> tuple[float, ...]:
    try:
        values = [_scalar('injection_times', x) for x in injection_times]
    except TypeError:
        raise ConfigError('injection_times must be a sequence of numbers') from None
    if any(b <= a for a, b in zip(values, values[1:])):
        raise ConfigError(f'injection_times must be strictly increasing, got {values}')
    return tuple(values)


def _st2_all(table: _BandTable, times: tuple[float, ...], variant: str, segment: bool) -> St2Result:
    per = []
    for i, t_d in enumerate(times):
        end = times[i + 1] - table.t_w if segment and i + 1 < len(times) else None
        per.append(table.recovery(t_d, variant, end))
    worst = math.nan if (not per or any(math.isnan(x) for x in per)) else max(per)
    return St2Result(tuple(times), tuple(per), worst, variant, segment)


def st2_all(
    t: Any,
    e: Any,
    injection_times: Iterable[float],
    eps: float = DEFAULT_EPS,
    t_w: float = DEFAULT_T_W,
    *,
    variant: St2Variant = 'first_entry',
    segment: bool = False,
) -> St2Result:
    """ST2 after every injection instant, and the worst of them.

    Each injection's recovery is measured from its own instant. With ``segment=False``
    (default) the dwell window may extend past the next injection up to the end of the
    record, exactly like the scalar :func:`st2`, so a follower that has not recovered when the
    next disturbance arrives gets an ST2 longer than the gap between injections. With
    ``segment=True`` the window must end by the next injection (``t_k <= t_{j+1} - t_w``) and
    the value is NaN if the follower has not recovered by then; the last injection is
    unaffected.

    Args:
        t: (K,) strictly increasing stamps [s].
        e: (K,) or (K, n) error.
        injection_times: strictly increasing, non-empty injection instants [s].
        eps: band half-width (> 0).
        t_w: dwell window [s] (>= 0).
        variant: ``'first_entry'`` or ``'first_exit'``.
        segment: bound each window by the next injection.

    Returns:
        An :class:`St2Result`; ``worst`` is NaN if any injection never settles.
    """
    v = _check_variant(variant)
    times = _check_injections(injection_times)
    if not times:
        raise ConfigError('injection_times must not be empty')
    table = _table(t, e, eps, t_w)
    return _st2_all(table, times, v, bool(segment))


def peak_error(t: Any, e: Any, after: float | None = None) -> PeakError:
    """Largest absolute error at or after ``after``, and its stamp.

    Args:
        t: (K,) strictly increasing stamps [s].
        e: (K,) or (K, n) error; vectors use the per-sample Euclidean norm.
        after: only samples with ``t_k >= after`` count (within the time tolerance);
            None for the whole record.

    Returns:
        ``PeakError(value, time)``; both NaN if no sample lies at or after ``after``.
    """
    tt = _check_time(t)
    ee = _check_signal('e', e, tt.size)
    return _peak(tt, _magnitude(ee), _optional_time('after', after))


def _peak(t: np.ndarray, mag: np.ndarray, after: float | None) -> PeakError:
    lo = 0 if after is None else int(np.searchsorted(t, after - time_tolerance(t), side='left'))
    if lo >= t.size:
        return PeakError(math.nan, math.nan)
    k = lo + int(np.argmax(mag[lo:]))
    return PeakError(float(mag[k]), float(t[k]))


def score_follower(
    t: Any,
    e: Any,
    u: Any,
    dt: Any,
    *,
    t_d: float = DEFAULT_T_D,
    eps: float = DEFAULT_EPS,
    t_w: float = DEFAULT_T_W,
    injection_times: Sequence[float] = (),
    st2_variant: St2Variant = 'first_entry',
    segment: bool = False,
    t0: float | None = None,
) -> FollowerScore:
    """Every scalar metric of one evaluated follower (spec Section 5).

    Args:
        t: (K,) strictly increasing stamps [s].
        e: (K,) or (K, n) original tracking error ``x_i - x_0 - Delta_i``.
        u: (K,) or (K, m) actuator command at the same samples.
        dt: control period [s] or (K,) rectangle widths, for the energy.
        t_d: disturbance instant for ST1, ST2 and the peak error [s].
        eps: band half-width (> 0).
        t_w: dwell window [s] (>= 0).
        injection_times: instants for the per-injection ST2 [s]; empty to skip it
            (``st2_max`` is then NaN).
        st2_variant: ``'first_entry'`` (spec) or ``'first_exit'``.
        segment: bound each per-injection window by the next injection (see :func:`st2_all`).
        t0: start of the run for ST1 [s]; defaults to ``t[0]``.

    Returns:
        A :class:`FollowerScore`.
    """
    variant = _check_variant(st2_variant, 'st2_variant')
    times = _check_injections(injection_times)
    tt = _check_time(t)
    ee = _check_signal('e', e, tt.size)
    uu = _check_signal('u', u, tt.size)
    eps_v, t_w_v = _check_eps(eps), _check_t_w(t_w)
    t_d_v = _scalar('t_d', t_d)
    origin = _optional_time('t0', t0)
    mag = _magnitude(ee)
    table = _BandTable(tt, mag, eps_v, t_w_v)
    energy = control_energy(uu, dt)
    peak = _peak(tt, mag, t_d_v)
    multi = _st2_all(table, times, variant, bool(segment))
    return FollowerScore(
        rmse=float(np.sqrt(np.mean(mag * mag))),
        st1=_st1(table, t_d_v, origin),
        st2=table.recovery(t_d_v, variant),
        st2_max=multi.worst,
        st2_per_injection=multi.per_injection,
        injection_times=times,
        energy_u2=energy.energy_u2,
        energy_l2=energy.energy_l2,
        peak_error=peak.value,
        peak_time=peak.time,
        t_d=t_d_v,
        eps=eps_v,
        t_w=t_w_v,
        st2_variant=variant,
        segment=bool(segment),
        n_samples=int(tt.size),
    )


# --------------------------------------------------------------------------------------------
# Multi-follower metrics
# --------------------------------------------------------------------------------------------


def _check_positions(positions: Any) -> np.ndarray:
    x = _as_float_array('positions', positions)
    if x.ndim not in (2, 3):
        raise ConfigError(f'positions must have shape (N, K) or (N, K, n), got shape {x.shape}')
    return x


def _apply_offsets(x: np.ndarray, offsets: Any) -> np.ndarray:
    if offsets is None:
        return x
    d = _as_float_array('offsets', offsets)
    expected = (x.shape[0],) if x.ndim == 2 else (x.shape[0], x.shape[2])
    if d.shape != expected:
        raise ConfigError(f'offsets must have shape {expected} to match positions, got shape {d.shape}')
    return x - (d[:, None] if x.ndim == 2 else d[:, None, :])


def sync_error(positions: Any, offsets: Any = None) -> SyncScore:
    """Pairwise synchronization error between followers.

    Args:
        positions: (N, K) scalar or (N, K, n) vector follower states, rows are followers,
            N >= 2. Vector states use the Euclidean norm of each pairwise difference.
        offsets: desired offsets ``Delta_i``, (N,) or (N, n); subtracted before comparing.

    Returns:
        A :class:`SyncScore`. Cost O(N^2 K) time and O(N K) memory.
    """
    x = _apply_offsets(_check_positions(positions), offsets)
    n = x.shape[0]
    if n < 2:
        raise ConfigError(f'positions must hold at least 2 followers (rows) to measure synchronization, got {n}')
    k = x.shape[1]
    pair_max = np.zeros((n, n))
    pair_sq = np.zeros((n, n))
    spread = np.zeros(k)
    for i in range(n - 1):
        diff = x[i + 1 :] - x[i]  # (N-i-1, K[, n])
        dist = np.abs(diff) if x.ndim == 2 else np.sqrt(np.einsum('pkj,pkj->pk', diff, diff))
        pair_max[i, i + 1 :] = dist.max(axis=1)
        pair_sq[i, i + 1 :] = np.mean(dist * dist, axis=1)
        np.maximum(spread, dist.max(axis=0), out=spread)
    pair_max = pair_max + pair_max.T
    pair_sq = pair_sq + pair_sq.T
    iu = np.triu_indices(n, 1)
    for arr in (pair_max, pair_sq, spread):
        arr.setflags(write=False)
    pair_rms = np.sqrt(pair_sq)
    pair_rms.setflags(write=False)
    return SyncScore(
        max_error=float(pair_max[iu].max()),
        rms_error=float(np.sqrt(np.mean(pair_sq[iu]))),
        pairwise_max=pair_max,
        pairwise_rms=pair_rms,
        spread=spread,
    )


def _check_leader(leader: Any, x: np.ndarray) -> np.ndarray:
    x0 = _as_float_array('leader', leader)
    expected = x.shape[1:]
    if x0.shape != expected:
        raise ConfigError(f'leader must have shape {expected} to match positions {x.shape}, got shape {x0.shape}')
    return x0


def tracking_error(positions: Any, leader: Any, offsets: Any = None) -> np.ndarray:
    """Original tracking errors ``delta_i = x_i - x_0 - Delta_i`` of all followers.

    Args:
        positions: (N, K) or (N, K, n) follower states.
        leader: (K,) or (K, n) leader state.
        offsets: (N,) or (N, n) desired offsets, default 0.

    Returns:
        ``delta`` with the shape of ``positions``; row ``i`` is the ``e`` of follower ``i``.
    """
    x = _check_positions(positions)
    x0 = _check_leader(leader, x)
    return _apply_offsets(x, offsets) - x0[None]


def consensus_error(positions: Any, leader: Any, adjacency: Any, pinning: Any, offsets: Any = None) -> np.ndarray:
    """Local neighbourhood (consensus) errors ``eps = ((L + B) kron I_n) delta`` (spec 1.2).

    Args:
        positions: (N, K) or (N, K, n) follower states.
        leader: (K,) or (K, n) leader state.
        adjacency: (N, N) weights ``a_ij`` (follower ``i`` receives from ``j``).
        pinning: (N,) leader weights ``b_i``.
        offsets: (N,) or (N, n) desired offsets, default 0.

    Returns:
        ``eps`` with the shape of ``positions``:
        ``eps_i = sum_j a_ij (delta_i - delta_j) + b_i delta_i``.

    Raises:
        TopologyError: (a ConfigError) if the graph is malformed (see :class:`Topology`).
    """
    delta = tracking_error(positions, leader, offsets)
    topology = Topology(_as_float_array('adjacency', adjacency), _as_float_array('pinning', pinning))
    if topology.n != delta.shape[0]:
        raise ConfigError(f'topology has {topology.n} followers but positions has {delta.shape[0]} rows')
    return np.tensordot(topology.pinned_laplacian, delta, axes=(1, 0))


class SyncPair(NamedTuple):
    """Synchronization error of one follower pair (0-based rows ``i < j`` of the positions)."""

    i: int
    j: int
    max_error: float
    rms_error: float


def sync_pairs(score: SyncScore) -> tuple[SyncPair, ...]:
    """Every pair ``i < j`` of a :class:`SyncScore` with its max and RMS error, in row order."""
    n = score.pairwise_max.shape[0]
    return tuple(
        SyncPair(i, j, float(score.pairwise_max[i, j]), float(score.pairwise_rms[i, j]))
        for i in range(n - 1) for j in range(i + 1, n)
    )


# --------------------------------------------------------------------------------------------
# Actuator, controller and plant-internal metrics
# --------------------------------------------------------------------------------------------


class ChatteringIndex(NamedTuple):
    """Total variation per second of an input record.

    Attributes:
        per_channel: ``sum_k |u_{k+1,j} - u_kj| / (t_end - t_0)`` for each channel j [u/s].
        overall: the sum over channels [u/s].
    """

    per_channel: tuple[float, ...]
    overall: float


@dataclass(frozen=True)
class PressureStats:
    """Chamber pressures of one plant against its supply and tank pressures.

    Attributes:
        names: the chamber-pressure columns, in order.
        peak: max over time per chamber [Pa].
        time_at_supply: time each chamber spent within ``tol`` of the supply pressure [s].
        time_at_tank: time each chamber spent within ``tol`` of the tank pressure [s].
        peak_overall: max over time and chambers [Pa].
        peak_name: the chamber of ``peak_overall``.
        time_at_supply_any: time any chamber was at the supply pressure [s].
        time_at_tank_any: time any chamber was at the tank pressure [s].
        time_at_limit_any: time any chamber was at either limit [s].
        p_supply, p_tank: the limits [Pa].
        tol: half-width of the limit bands [Pa], ``PRESSURE_LIMIT_RTOL * (p_supply - p_tank)``.
    """

    names: tuple[str, ...]
    peak: tuple[float, ...]
    time_at_supply: tuple[float, ...]
    time_at_tank: tuple[float, ...]
    peak_overall: float
    peak_name: str
    time_at_supply_any: float
    time_at_tank_any: float
    time_at_limit_any: float
    p_supply: float
    p_tank: float
    tol: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe plain dict."""
        return {f.name: _json_safe(getattr(self, f.name)) for f in fields(self)}


def _as_2d(u: np.ndarray) -> np.ndarray:
    return u[:, None] if u.ndim == 1 else u


def saturation_share(u: Any, limit: Any, *, rtol: float = SATURATION_RTOL) -> float:
    """Fraction of samples at which the applied input sits at the saturation limit.

    A sample counts when ``max_j |u_kj| >= limit * (1 - rtol)`` (any channel at the limit).

    Args:
        u: (K,) or (K, m) input that reached the plant.
        limit: saturation ``|u| <= limit`` (> 0); ``inf`` means no saturation.

    Returns:
        The share in [0, 1], or NaN when ``limit`` is infinite (the share is undefined).
    """
    uu = _as_2d(_check_signal('u', u))
    try:
        lim = float(limit)
    except (TypeError, ValueError):
        raise ConfigError(f'limit must be a number, got {limit!r}') from None
    if math.isnan(lim) or lim <= 0.0:
        raise ConfigError(f'limit must be > 0 (inf for none), got {lim!r}')
    if math.isinf(lim):
        return math.nan
    at = np.max(np.abs(uu), axis=1) >= lim * (1.0 - rtol)
    return float(np.count_nonzero(at) / uu.shape[0])


def clipped_share(command: Any, applied: Any, *, rtol: float = _CLIP_RTOL) -> float:
    """Fraction of samples at which the applied input differs from the controller command.

    A sample counts when some channel has ``|c_kj - u_kj| > rtol * |c_kj|`` (clipped by the
    saturation or the rate limit).

    Args:
        command: (K,) or (K, m) controller output.
        applied: the input that reached the plant, same shape.
    """
    c = _as_2d(_check_signal('command', command))
    a = _as_2d(_check_signal('applied', applied, c.shape[0]))
    if a.shape != c.shape:
        raise ConfigError(f'applied has shape {a.shape} but command has {c.shape}')
    differs = np.any(np.abs(c - a) > rtol * np.abs(c), axis=1)
    return float(np.count_nonzero(differs) / c.shape[0])


def chattering_index(t: Any, u: Any) -> ChatteringIndex:
    """Total variation per second of ``u``, per channel and summed over channels.

    Args:
        t: (K,) strictly increasing stamps [s], K >= 2.
        u: (K,) or (K, m) input.

    Returns:
        ``ChatteringIndex(per_channel, overall)`` [u/s].
    """
    tt = _check_time(t)
    if tt.size < 2:
        raise ConfigError('t must hold at least 2 samples for a chattering index')
    uu = _as_2d(_check_signal('u', u, tt.size))
    duration = float(tt[-1] - tt[0])
    per = np.sum(np.abs(np.diff(uu, axis=0)), axis=0) / duration
    return ChatteringIndex(tuple(float(v) for v in per), float(np.sum(per)))


def event_count(diagnostic_names: Sequence[str], diagnostics: Any) -> float | None:
    """Last value of the diagnostics column ``'events'``; None without one (or without samples)."""
    names = list(diagnostic_names)
    if 'events' not in names:
        return None
    d = np.asarray(diagnostics, dtype=float)
    if d.ndim != 2 or d.shape[0] == 0 or d.shape[1] != len(names):
        return None
    value = float(d[-1, names.index('events')])
    return value if math.isfinite(value) else None


def peak_per_injection(t: Any, e: Any, injection_times: Iterable[float]) -> tuple[PeakError, ...]:
    """Peak ``|e|`` between each injection and the next (the last one: to the end of the record).

    Window j holds the samples with ``t_j <= t_k < t_{j+1}`` (within the time tolerance: a
    sample on ``t_{j+1}`` belongs to window j + 1).

    Args:
        t: (K,) strictly increasing stamps [s].
        e: (K,) or (K, n) error; vectors use the per-sample Euclidean norm.
        injection_times: strictly increasing instants [s].

    Returns:
        One :class:`PeakError` per injection (NaN for a window without samples).
    """
    tt = _check_time(t)
    mag = _magnitude(_check_signal('e', e, tt.size))
    times = _check_injections(injection_times)
    tol = time_tolerance(tt)
    bounds = [int(np.searchsorted(tt, x - tol, side='left')) for x in times] + [tt.size]
    out = []
    for lo, hi in zip(bounds, bounds[1:]):
        if lo >= hi:
            out.append(PeakError(math.nan, math.nan))
            continue
        k = lo + int(np.argmax(mag[lo:hi]))
        out.append(PeakError(float(mag[k]), float(tt[k])))
    return tuple(out)


def chamber_pressure_columns(names: Sequence[str], pressure_names: Sequence[str]) -> tuple[int, ...]:
    """Indices of the chamber-pressure columns among recorded internal ``names``, in recorded order:
    those the plant declares as pressures (``pressure_names``, a plant's ``pressure_internals``)."""
    declared = set(pressure_names)
    return tuple(k for k, name in enumerate(names) if name in declared)


def pressure_stats(
    pressures: Any,
    dt: float,
    p_supply: float,
    p_tank: float,
    names: Sequence[str] | None = None,
    *,
    rtol: float = PRESSURE_LIMIT_RTOL,
) -> PressureStats:
    """Peak chamber pressure and the time spent at the supply and tank limits.

    A chamber is at the supply limit when ``P >= p_supply - tol`` and at the tank limit when
    ``P <= p_tank + tol``, ``tol = rtol * (p_supply - p_tank)``; times use the rectangle rule
    (``dt`` per sample), like the control energy.

    Args:
        pressures: (K,) or (K, c) chamber pressures [Pa].
        dt: control period [s] (> 0).
        p_supply: supply pressure [Pa], > ``p_tank``.
        p_tank: tank pressure [Pa].
        names: the c column names (default ``P0, P1, ...``).
    """
    p = _as_2d(_check_signal('pressures', pressures))
    h = _scalar('dt', dt)
    ps, pr = _scalar('p_supply', p_supply), _scalar('p_tank', p_tank)
    if h <= 0.0:
        raise ConfigError(f'dt must be > 0, got {h!r}')
    if ps <= pr:
        raise ConfigError(f'p_supply must exceed p_tank = {pr!r}, got {ps!r}')
    labels = tuple(names) if names is not None else tuple(f'P{c}' for c in range(p.shape[1]))
    if len(labels) != p.shape[1]:
        raise ConfigError(f'names has {len(labels)} entries but pressures has {p.shape[1]} columns')
    tol = rtol * (ps - pr)
    at_supply = p >= ps - tol
    at_tank = p <= pr + tol
    peak = p.max(axis=0)
    c = int(np.argmax(peak))
    return PressureStats(
        names=labels,
        peak=tuple(float(v) for v in peak),
        time_at_supply=tuple(float(n * h) for n in at_supply.sum(axis=0)),
        time_at_tank=tuple(float(n * h) for n in at_tank.sum(axis=0)),
        peak_overall=float(peak[c]),
        peak_name=labels[c],
        time_at_supply_any=float(np.count_nonzero(at_supply.any(axis=1)) * h),
        time_at_tank_any=float(np.count_nonzero(at_tank.any(axis=1)) * h),
        time_at_limit_any=float(np.count_nonzero((at_supply | at_tank).any(axis=1)) * h),
        p_supply=ps,
        p_tank=pr,
        tol=tol,
    )
