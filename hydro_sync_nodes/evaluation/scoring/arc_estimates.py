"""Every estimate of an ARC run against its true value, the time each chamber spends at a pressure
clamp, and how the bulk-modulus estimate uses its projection bounds (paper B, spec 11).

The truth comes from the run's resolved scenario: the payload and bulk modulus of the plant and a
lumped disturbance torque T of zero where the scenario has neither friction nor a disturbance
(then the controller's and the observer's T_n estimate a true 0).
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ['ArcEstimates', 'ArcTruth', 'Estimate', 'arc_estimates', 'arc_truth', 'estimates_table', 'intervals']

#: a β̂_e bound interval counts as caused by a clamp if it starts within this time of the clamp interval [s]
CLAMP_LAG = 0.05


@dataclass(frozen=True)
class ArcTruth:
    """True values and bounds an ARC run is judged against."""

    payload: float
    beta_e: float
    lumped_torque: float | None  # None: the scenario has friction or a disturbance (T_n has no single truth)
    beta_bounds: tuple[float, float]
    p_r: float
    p_s: float


@dataclass(frozen=True)
class Estimate:
    """One estimate: its values at 1 s and at the end, and its mean and range over the last second."""

    name: str
    true: float | None
    at_1s: float
    final: float
    last_mean: float
    last_min: float
    last_max: float


@dataclass
class ArcEstimates:
    estimates: list[Estimate]
    beta_switches: int  # moves from one projection bound to the other
    beta_time_at: tuple[float, float]  # time at the lower / upper bound [s]
    beta_bound_intervals: list[tuple[float, float, str]]  # (start, end, 'lower'|'upper')
    clamp_time: dict[str, tuple[float, float]]  # chamber -> (time at p_r, time at p_s) [s]
    clamp_intervals: list[tuple[float, float, str]]  # (start, end, chamber) at either clamp
    beta_bound_in_clamp: float  # share of the time at a β̂_e bound inside (or CLAMP_LAG after) a clamp
    duration: float = 0.0
    series: dict[str, np.ndarray] = field(default_factory=dict)


def arc_truth(resolved: Mapping[str, Any]) -> ArcTruth:
    """The truth of a resolved ARC scenario (``plant.kind: excavator_arm``, ``controller.name: arc``)."""
    from ...core.controllers import make_params
    from ...core.plants.excavator_arm import ExcavatorArmParams

    plant = dict((resolved.get('plant') or {}).get('params') or {})
    defaults = ExcavatorArmParams()

    def value(key: str) -> Any:
        return plant.get(key, getattr(defaults, key))

    friction = any(float(v) != 0.0 for key in ('damping', 'coulomb') for v in np.ravel(value(key)))
    disturbed = (resolved.get('disturbance') or {}).get('kind', 'none') != 'none'
    params = make_params('arc', ((resolved.get('controller') or {}).get('params')) or {})
    return ArcTruth(payload=float(value('payload')), beta_e=float(value('beta_e')),
                    lumped_torque=None if (friction or disturbed) else 0.0,
                    beta_bounds=(float(params.theta_min[4]), float(params.theta_max[4])),
                    p_r=float(value('p_r')), p_s=float(value('p_s')))


def intervals(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Maximal runs of ``mask`` as ``(first t, last t)``."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    return [(float(t[s]), float(t[e])) for s, e in zip(starts, ends)]


def _estimate(name: str, true: float | None, t: np.ndarray, x: np.ndarray) -> Estimate:
    last = t >= t[-1] - 1.0
    k1 = int(np.searchsorted(t, 1.0 - 1e-12)) if t[-1] >= 1.0 else len(t) - 1
    return Estimate(name, true, float(x[k1]), float(x[-1]), float(np.mean(x[last])), float(np.min(x[last])),
                    float(np.max(x[last])))


def arc_estimates(trace: Any, truth: ArcTruth) -> ArcEstimates:
    """The estimates, clamps and β̂_e bound use of the first follower of ``trace`` (a :class:`~.trace.RunTrace`)."""
    f = trace.followers[0]
    t = np.asarray(trace.t, dtype=float)
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    names = list(f.diagnostic_names)
    col = {n: f.diagnostics[:, i] for i, n in enumerate(names)}
    joints = list(f.joint_names)
    est = [_estimate('controller m_L [kg]', truth.payload, t, col['theta_hat/m_L']),
           _estimate('observer m_L [kg]', truth.payload, t, col['theta_o_hat/m_L'])]
    for j in joints:
        est.append(_estimate(f'controller T_n/{j} [N m]', truth.lumped_torque, t, col[f'theta_hat/T_n/{j}']))
    for j in joints:
        est.append(_estimate(f'observer T_n/{j} [N m]', truth.lumped_torque, t, col[f'theta_o_hat/T_n/{j}']))
    beta = col['theta_hat/beta_e']
    est.append(_estimate('controller beta_e [Pa]', truth.beta_e, t, beta))

    lo, hi = truth.beta_bounds
    at_lo = beta <= lo * (1.0 + 1e-12)
    at_hi = beta >= hi * (1.0 - 1e-12)
    side = np.where(at_lo, -1, np.where(at_hi, 1, 0))
    touched = side[side != 0]
    switches = int(np.count_nonzero(touched[1:] != touched[:-1])) if touched.size else 0
    bound_iv = sorted([(a, b, 'lower') for a, b in intervals(t, at_lo)] +
                      [(a, b, 'upper') for a, b in intervals(t, at_hi)])

    inames = list(f.internal_names)
    clamp_time: dict[str, tuple[float, float]] = {}
    clamp_iv: list[tuple[float, float, str]] = []
    clamped_any = np.zeros(len(t), dtype=bool)
    for n in inames:
        if not n.startswith(('p1/', 'p2/')):
            continue
        p = f.internals[:, inames.index(n)]
        low, high = p <= truth.p_r, p >= truth.p_s
        clamp_time[n] = (float(np.count_nonzero(low) * dt), float(np.count_nonzero(high) * dt))
        clamp_iv += [(a, b, n) for a, b in intervals(t, low | high)]
        clamped_any |= low | high
    # a β̂_e bound sample counts as clamp-driven if a chamber was clamped in the CLAMP_LAG before it
    lag = max(1, int(round(CLAMP_LAG / dt))) if dt > 0 else 1
    recent = np.convolve(clamped_any.astype(float), np.ones(lag + 1), mode='full')[:len(t)] > 0
    at_bound = at_lo | at_hi
    share = float(np.count_nonzero(at_bound & recent) / np.count_nonzero(at_bound)) if at_bound.any() else math.nan
    return ArcEstimates(
        estimates=est, beta_switches=switches,
        beta_time_at=(float(np.count_nonzero(at_lo) * dt), float(np.count_nonzero(at_hi) * dt)),
        beta_bound_intervals=bound_iv, clamp_time=clamp_time, clamp_intervals=sorted(clamp_iv),
        beta_bound_in_clamp=share, duration=float(t[-1] + dt),
        series={'t': t, 'beta_e': beta, **{f'T_n/{j}': col[f'theta_hat/T_n/{j}'] for j in joints},
                **{f'T_n_obs/{j}': col[f'theta_o_hat/T_n/{j}'] for j in joints}, 'clamped': clamped_any})


def estimates_table(est: Sequence[Estimate]) -> list[str]:
    """Markdown rows of the estimates."""
    def f(v: float | None) -> str:
        if v is None:
            return 'n/a'
        return f'{v:.4g}' if abs(v) < 1e5 else f'{v:.4e}'

    lines = ['| estimate | true | at 1 s | end | mean of the last 1 s | range of the last 1 s |',
             '|---|---:|---:|---:|---:|---:|']
    for e in est:
        lines.append(f'| {e.name} | {f(e.true)} | {f(e.at_1s)} | {f(e.final)} | {f(e.last_mean)} | '
                     f'{f(e.last_min)} … {f(e.last_max)} |')
    return lines
