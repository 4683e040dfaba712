"""One follower's tracking metrics: RMSE, energy, settling, ST1/ST2, peaks, and all of them at once."""
from __future__ import annotations

import math
from typing import Any, Iterable, Sequence

import numpy as np

from ..errors import ConfigError
from .base import ControlEnergy, DEFAULT_EPS, DEFAULT_T_D, DEFAULT_T_W, FollowerScore, PeakError, St2Result, St2Variant, _BandTable, _as_float_array, _check_eps, _check_signal, _check_t_w, _check_time, _check_variant, _magnitude, _optional_time, _scalar, _table, time_tolerance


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
    st1_v = _st1(table, t_d_v, origin)
    settled = not math.isnan(st1_v)
    before = tt < t_d_v - time_tolerance(tt)
    return FollowerScore(
        rmse=float(np.sqrt(np.mean(mag * mag))),
        st1=st1_v,
        st2=table.recovery(t_d_v, variant) if settled else math.nan,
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
        rmse_transient=_rms(mag[before]),
        rmse_recovery=_rms(mag[~before]),
        settled_at_td=settled,
        st2_reason=None if settled else NOT_SETTLED,
    )


NOT_SETTLED = 'not settled before t_d (ST1 NaN): ST2 would time the end of the start-up, not a recovery'
"""``st2_reason`` of a follower that had not settled before the disturbance."""


def _rms(mag: np.ndarray) -> float:
    return float(np.sqrt(np.mean(mag * mag))) if mag.size else math.nan


