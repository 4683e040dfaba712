"""Constants, result objects, input checks and the settling-time machinery the metrics share."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Literal, NamedTuple

import numpy as np

from ..errors import ConfigError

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
        st2: recovery time after ``t_d`` [s] (NaN: never settles, or not settled before ``t_d``:
            then ``st2_reason`` says so, since there is nothing to recover to).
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
        rmse_transient: RMS of ``|e|`` over the samples before ``t_d`` (NaN if none).
        rmse_recovery: RMS of ``|e|`` over the samples at or after ``t_d`` (NaN if none).
        settled_at_td: True if the follower settled before ``t_d`` (ST1 finite).
        st2_reason: why ``st2`` is NaN although the record goes past ``t_d`` (None otherwise).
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
    rmse_transient: float = math.nan
    rmse_recovery: float = math.nan
    settled_at_td: bool = False
    st2_reason: str | None = None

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


