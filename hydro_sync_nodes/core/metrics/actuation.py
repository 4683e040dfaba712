"""Actuator, controller and plant-internal metrics: saturation, clipping, chattering, events, pressures."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Iterable, NamedTuple, Sequence

import numpy as np

from ..errors import ConfigError
from .base import PRESSURE_LIMIT_RTOL, PeakError, SATURATION_RTOL, _CLIP_RTOL, _check_signal, _check_time, _json_safe, _magnitude, _scalar, time_tolerance
from .tracking import _check_injections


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
