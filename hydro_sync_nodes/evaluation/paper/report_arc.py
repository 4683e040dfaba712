"""Paper B's ARC run on the 3-DOF arm (B0) in the comparison report: its numbers, table and figure."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ...core.errors import ConfigError
from .report_view import ResultsView, rel_path

__all__ = ['ARC_PROTOTYPE', 'arc_data', 'arc_section', 'arc_summary']

#: Spec 11.7 prototype values of the ARC run (not paper numbers).
ARC_PROTOTYPE = {'peak_mrad': (3.6, 13.4, 5.2), 'late_mrad': 0.6, 'theta_hat': 19.0, 'theta_obs': 19.95,
                 'u_range': (-7.0, 3.3), 'p_range_mpa': (0.0, 6.2)}


def arc_summary(trace: Any, *, true_payload: float, late_after: float = 4.0,
                checkpoints: Sequence[float] = (0.5, 1.0, 2.0, 4.0, 6.0)) -> dict[str, Any]:
    """Tracking errors and payload estimates of one ARC run (a :class:`~.trace.RunTrace`).

    Returns peak |e| per joint [mrad] and its time, max and RMS |e| per joint after
    ``late_after`` [mrad], the controller (``theta_hat/m_L``) and observer (``theta_o_hat/m_L``)
    payload estimates at the checkpoints, at the end and averaged over the last second [kg],
    and the valve command and chamber pressure ranges.
    """
    f = trace.followers[0]
    t = np.asarray(trace.t)
    e = f.position - trace.reference
    names = list(f.diagnostic_names)
    if 'theta_hat/m_L' not in names or 'theta_o_hat/m_L' not in names:
        raise ConfigError(f'{trace.source}: the run has no ARC payload estimates (theta_hat/m_L, theta_o_hat/m_L)')
    th = f.diagnostics[:, names.index('theta_hat/m_L')]
    tho = f.diagnostics[:, names.index('theta_o_hat/m_L')]
    step = float(t[1] - t[0]) if len(t) > 1 else 0.0
    late_after = min(late_after, round((float(t[-1]) + step) / 2.0, 6))
    late = t >= late_after - 1e-12
    last = t >= float(t[-1]) - 1.0
    mag = np.abs(e) * 1e3
    peak_idx = np.argmax(mag, axis=0)
    out: dict[str, Any] = {
        'joints': list(f.joint_names),
        't': t, 'errors': e, 'theta_hat': th, 'theta_obs': tho,
        'duration': float(t[-1] + (t[1] - t[0] if len(t) > 1 else 0.0)),
        'true_payload': true_payload,
        'late_after': late_after,
        'peak_mrad': [float(mag[peak_idx[j], j]) for j in range(e.shape[1])],
        'peak_time': [float(t[peak_idx[j]]) for j in range(e.shape[1])],
        'late_max_mrad': [float(np.max(mag[late, j])) for j in range(e.shape[1])],
        'late_rms_mrad': [float(np.sqrt(np.mean(mag[late, j] ** 2))) for j in range(e.shape[1])],
        'checkpoints': [(float(c), float(np.interp(c, t, th)), float(np.interp(c, t, tho)))
                        for c in checkpoints if c <= t[-1]],
        'theta_hat_final': float(th[-1]), 'theta_obs_final': float(tho[-1]),
        'theta_hat_last_s': float(np.mean(th[last])), 'theta_obs_last_s': float(np.mean(tho[last])),
        'u_range': (float(np.min(f.command)), float(np.max(f.command))),
    }
    pnames = [n for n in f.internal_names if n.startswith(('p1/', 'p2/'))]
    if pnames and f.internals.size:
        cols = [list(f.internal_names).index(n) for n in pnames]
        p = f.internals[:, cols]
        out['p_range'] = (float(np.min(p)), float(np.max(p)))
    return out


def arc_data(res: ResultsView, mapping: Mapping[str, Any],
             progress: Callable[[str], None] | None) -> dict[str, Any] | None:
    """:func:`arc_summary` of the first ARC run on the mapping's ``arc`` scenario (None without its bag)."""
    b0 = mapping.get('arc')
    if not b0:
        return None
    row = None
    for g in res.gains:
        row = res.first_run(g, b0, 'arc')
        if row is not None:
            break
    bag = res.bag_path(row)
    if bag is None:
        return None
    from ..scoring.bagtrace import trace_from_bag

    if progress is not None:
        progress(f'reading {bag}')
    trace = trace_from_bag(bag)
    from ..scoring.arc_estimates import arc_estimates, arc_truth

    truth = arc_truth(res.scenarios[b0].get('resolved', {}))
    out = arc_summary(trace, true_payload=truth.payload)
    out['estimates'] = arc_estimates(trace, truth)
    out['truth'] = truth
    return out


def arc_section(lines: list[str], mapping: Mapping[str, Any], arc: dict[str, Any] | None, fig: Path | None,
                report_dir: Path, fig_estimates: Path | None = None) -> None:
    """Section 7 of the report: the ARC errors, payload estimates and figure."""
    add = lines.append
    b0 = mapping.get('arc')
    add(f'## 7. Paper B: observer-based ARC on the 3-DOF arm ({b0})')
    add('')
    if arc is None:
        add(f'No {b0} ARC bag in these results; run the comparison with {b0} to get this section.')
        add('')
        return
    add(f'Simulated {arc["duration"]:g} s with paper B\'s simulation gains; true payload '
        f'{arc["true_payload"]:g} kg, initial estimates 0 kg (controller and observer). Paper B reports only '
        'qualitative results ("very small" errors; both payload estimates approach the true value); the spec '
        '11.7 prototype values are given for reference (not paper numbers).')
    add('')
    add(f'| joint | peak \\|e\\| [mrad] | at t [s] | max \\|e\\| after {arc["late_after"]:g} s [mrad] | '
        f'RMS \\|e\\| after {arc["late_after"]:g} s [mrad] | prototype peak [mrad] |')
    add('|---|---:|---:|---:|---:|---:|')
    for j, name in enumerate(arc['joints']):
        proto = ARC_PROTOTYPE['peak_mrad'][j] if j < 3 else math.nan
        add(f'| {name} | {arc["peak_mrad"][j]:.3f} | {arc["peak_time"][j]:.4f} | {arc["late_max_mrad"][j]:.4f} | '
            f'{arc["late_rms_mrad"][j]:.4f} | {proto:g} |')
    add('')
    add(f'Prototype: ≤ {ARC_PROTOTYPE["late_mrad"]:g} mrad after 4 s. Valve commands within '
        f'{arc["u_range"][0]:.2f} … {arc["u_range"][1]:.2f} V (prototype {ARC_PROTOTYPE["u_range"][0]:g} … '
        f'{ARC_PROTOTYPE["u_range"][1]:g} V, with a bulk-modulus estimate that did not adapt)'
        + (f'; chamber pressures within {arc["p_range"][0] / 1e6:.2f} … {arc["p_range"][1] / 1e6:.2f} MPa '
           f'(prototype {ARC_PROTOTYPE["p_range_mpa"][0]:g} … {ARC_PROTOTYPE["p_range_mpa"][1]:g} MPa)'
           if 'p_range' in arc else '') + '.')
    add('')
    add(f'Payload estimates [kg] (true {arc["true_payload"]:g} kg):')
    add('')
    add('| t [s] | controller θ̂₁ | observer θ̂_o1 |')
    add('|---:|---:|---:|')
    for t, a, b in arc['checkpoints']:
        add(f'| {t:g} | {a:.3f} | {b:.3f} |')
    add(f'| end | {arc["theta_hat_final"]:.3f} | {arc["theta_obs_final"]:.3f} |')
    add(f'| mean of the last 1 s | {arc["theta_hat_last_s"]:.3f} | {arc["theta_obs_last_s"]:.3f} |')
    add(f'| prototype (spec 11.7) | {ARC_PROTOTYPE["theta_hat"]:g} | {ARC_PROTOTYPE["theta_obs"]:g} |')
    add('')
    if fig is not None:
        add(f'![ARC tracking errors and payload estimates]({rel_path(fig, report_dir)})')
        add('')
        add(f'*Figure 2.* ARC on {b0}: joint tracking errors (linear and log scale) and the controller\'s and the '
            f'observer\'s payload estimates against the true {arc["true_payload"]:g} kg.')
        add('')
    est = arc.get('estimates')
    if est is not None:
        _estimates_lines(lines, b0, est, arc['truth'], fig_estimates, report_dir)


def _estimates_lines(lines: list[str], b0: str, est: Any, truth: Any, fig: Path | None, report_dir: Path) -> None:
    from ..scoring.arc_estimates import estimates_table

    add = lines.append
    add('### Every estimate against its true value')
    add('')
    torque = ('the scenario has no friction and no disturbance, so the true lumped torque T is 0 and every T_n '
              'estimate is an error' if truth.lumped_torque == 0.0 else
              'the scenario has friction or a disturbance, so T_n has no single true value')
    add(f'True payload {truth.payload:g} kg and bulk modulus {truth.beta_e:.4e} Pa (the plant\'s); {torque}.')
    add('')
    lines.extend(estimates_table(est.estimates))
    add('')
    lo, hi = truth.beta_bounds
    t_lo, t_hi = est.beta_time_at
    share = est.beta_bound_in_clamp
    add(f'The controller\'s bulk-modulus estimate moved from one projection bound to the other '
        f'{est.beta_switches} times; it spent {t_lo:.3g} s at {lo:.3g} Pa and {t_hi:.3g} s at {hi:.3g} Pa of '
        f'{est.duration:g} s'
        + (f', {100 * share:.0f} % of that time while a chamber was at a pressure clamp or within '
           f'{_lag()} s after one, where the law\'s pressure model (flow into a chamber changes its pressure '
           'at the rate β_e / V) does not hold' if share == share else '') + '.')
    add('')
    add('| chamber | time at p_r [s] | time at p_s [s] |')
    add('|---|---:|---:|')
    for name, (a, b) in est.clamp_time.items():
        add(f'| {name} | {a:.4g} | {b:.4g} |')
    add('')
    if est.clamp_intervals:
        add('Clamp intervals [s]: ' + '; '.join(f'{n} {a:.3f}–{b:.3f}' for a, b, n in est.clamp_intervals[:12])
            + ('; …' if len(est.clamp_intervals) > 12 else '') + '.')
        add('')
    if fig is not None:
        add(f'![ARC bulk-modulus and lumped-torque estimates]({rel_path(fig, report_dir)})')
        add('')
        add(f'*Figure 3.* ARC on {b0}: the controller\'s β̂_e between its bounds (dotted) and the controller\'s '
            'and observer\'s T_n estimates; shaded: a chamber at a pressure clamp.')
        add('')


def _lag() -> str:
    from ..scoring.arc_estimates import CLAMP_LAG

    return f'{CLAMP_LAG:g}'
