"""The report's findings over the draws of what the paper lost: intervals, separated orderings, the
split of the error into start and recovery, every follower, and the finite-time check.

Every sentence here is built from the comparison's rows: a value is the mean over a run's
followers, then the mean over the draws with its bootstrap 95 % interval (:func:`summary.bootstrap_ci`);
methods are ordered only where their intervals separate.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..campaigns.config import SPEC_GAINS
from ..tables.cells import is_finite
from ..tables.rows import Row
from .report_view import ResultsView, join_words, label

__all__ = ['explain_differences', 'finite_time_lines', 'robust_section', 'tiers']

ORDER_KEYS = (('rmse_transient', 'RMSE before t_d (the start)'), ('rmse_recovery', 'RMSE from t_d on (recovery)'),
              ('energy_u2', 'E = ∫u²dt'))


def _f(v: float, digits: int = 4) -> str:
    if isinstance(v, float) and math.isinf(v):
        return 'inf' if v > 0 else '-inf'
    return 'NaN' if not is_finite(v) else f'{v:.{digits}g}'


def _ci_text(row: Row, key: str, digits: int = 4) -> str:
    lo, hi = row.ci(key)
    mean = row.get(key)
    if not is_finite(mean):
        return 'NaN'
    if math.isnan(lo):
        return _f(float(mean), digits)
    return f'{_f(float(mean), digits)} [{_f(lo, digits)}, {_f(hi, digits)}]'


def tiers(rows: Mapping[str, Row], key: str) -> list[list[str]]:
    """Controllers in groups, best (lowest mean) first: a new group starts where the interval of the
    next controller lies wholly above every interval of the current group."""
    ranked = sorted((c for c in rows if is_finite(rows[c].get(key))), key=lambda c: float(rows[c].get(key)))
    out: list[list[str]] = []
    for c in ranked:
        lo = rows[c].ci(key)[0]
        if out and not math.isnan(lo) and all(not math.isnan(rows[d].ci(key)[1]) and rows[d].ci(key)[1] < lo
                                              for d in out[-1]):
            out.append([c])
        elif out:
            out[-1].append(c)
        else:
            out.append([c])
    return out


def _ordering_sentence(rows: Mapping[str, Row], key: str, what: str, scenario: str) -> str:
    groups = tiers(rows, key)
    n = next(iter(rows.values())).n if rows else 0
    parts = []
    for g in groups:
        parts.append(' ≈ '.join(f'{label(c)} {_ci_text(rows[c], key)}' for c in g))
    nan = [c for c in rows if not is_finite(rows[c].get(key))]
    text = (f'{what} on {scenario} (mean over followers; mean over {n} draws [95 % interval]): '
            + ' < '.join(parts))
    if nan:
        text += f'; NaN (a draw where a follower does not settle) for {join_words([label(c) for c in nan])}'
    separated = sum(len(g) == 1 for g in groups)
    text += (f'. {len(groups)} separated group{"s" if len(groups) != 1 else ""}'
             + (f', {separated} of them a single method' if separated else '') + '; methods joined by ≈ have '
             'overlapping intervals and are not ranked against each other.')
    return text


def _rows(res: ResultsView, gains: str, scenario: str, controllers: Sequence[str]) -> dict[str, Row]:
    return {c: r for c in controllers if (r := res.row(gains, scenario, c)) is not None}


def _runs(res: ResultsView, gains: str, scenario: str, controller: str) -> list[Row]:
    return [r for r in res.result.rows if (r.gains, r.scenario, r.controller, r.stat) ==
            (gains, scenario, controller, 'run')]


def _transient_share(res: ResultsView, gains: str, scenario: str, controller: str) -> float:
    """Mean over the draws of the share of the mean square error (mean over followers) before t_d."""
    t_d = res.scenario_value(scenario, 'metrics', 't_d')
    duration = res.scenario_value(scenario, 'duration')
    if not (is_finite(t_d) and is_finite(duration)) or duration <= 0:
        return math.nan
    shares = []
    for r in _runs(res, gains, scenario, controller):
        rt, rr = r.get('rmse_transient'), r.get('rmse_recovery')
        if is_finite(rt) and is_finite(rr):
            before, after = rt * rt * t_d, rr * rr * (duration - t_d)
            shares.append(before / (before + after) if before + after > 0 else math.nan)
    return float(np.mean(shares)) if shares else math.nan


def robust_section(res: ResultsView, mapping: Mapping[str, Any], gains: Sequence[str],
                   controllers: Sequence[str]) -> list[str]:
    """Section lines: per position-stage scenario a table with intervals and the separated orderings;
    the follower table of the first dual-stage scenario."""
    lines: list[str] = ['## 6. Findings over the draws', '']
    scenarios = [s for s in [*(mapping.get('dual_stage') or []), mapping.get('continuous'),
                             *((mapping.get('perturbation') or {}).values()), mapping.get('nonideal')] if s]
    scenarios = list(dict.fromkeys(scenarios))
    draws = res.result.info.get('draws')
    if draws:
        lines += [f'What the paper lost is drawn, not assumed: {draws.get("count")} draws per scenario, each '
                  f'follower\'s initial position uniform in {draws.get("initial_positions")} and every '
                  f'disturbance level scaled by one factor uniform in {draws.get("disturbance_scale")} '
                  '(the draw number is also the noise seed); the same draws for every method. Each value is '
                  'the mean over the followers of a run, then the mean over the draws with its bootstrap '
                  '95 % interval; methods are ordered only where their intervals separate.', '']
    for g in gains:
        for s in scenarios:
            rows = _rows(res, g, s, controllers)
            if len(rows) < 2:
                continue
            lines += [f'### {s}, gains `{g}`', '']
            lines += _method_table(res, g, s, rows, start_share=True)
            for key, what in ORDER_KEYS:
                lines.append(f'- {_ordering_sentence(rows, key, what, s)}')
            lines.append('')
    dual = list(mapping.get('dual_stage') or [])
    if dual and gains:
        lines += _follower_table(res, gains[0], dual[0], controllers)
    return lines


def _method_table(res: ResultsView, gains: str, scenario: str, rows: Mapping[str, Row], *,
                  start_share: bool) -> list[str]:
    """One line per method: the metrics with their intervals (and the start's share of the MSE), then a blank."""
    head = '| method | RMSE | RMSE [0, t_d) | RMSE [t_d, T] | worst follower RMSE | settled before t_d | E = ∫u²dt |'
    lines = [head + (' start share of MSE |' if start_share else ''), '|---|' + '---:|' * (7 if start_share else 6)]
    for c, r in rows.items():
        line = (f'| {label(c)} | {_ci_text(r, "rmse")} | {_ci_text(r, "rmse_transient")} | '
                f'{_ci_text(r, "rmse_recovery")} | {_ci_text(r, "rmse_worst")} | '
                f'{_ci_text(r, "settled_share", 3)} | {_ci_text(r, "energy_u2")} |')
        if start_share:
            share = _transient_share(res, gains, scenario, c)
            line += f' {"NaN" if math.isnan(share) else f"{100 * share:.0f} %"} |'
        lines.append(line)
    return lines + ['']


def partial_graph_section(res: ResultsView, mapping: Mapping[str, Any], gains: Sequence[str],
                          controllers: Sequence[str]) -> list[str]:
    """Section lines: every law on the partially pinned graphs of the comparison (report key
    ``partially_pinned``), over the draws, and each follower's RMSE."""
    lines: list[str] = []
    for s in mapping.get('partially_pinned') or []:
        g = SPEC_GAINS if SPEC_GAINS in gains else (gains[0] if gains else SPEC_GAINS)
        rows = _rows(res, g, s, controllers)
        if not rows:
            continue
        if not lines:
            lines += ['## 6b. A partially pinned graph', '',
                      'The paper\'s graph hears the leader at every follower. Here the leader reaches one follower '
                      'only; the others track their leader estimates, which they build from their neighbours\' '
                      '(`docs/conventions.md`, "Leader estimation"), while each law couples them to their '
                      'neighbours\' measured states as it defines. The same draws as above; mean over the '
                      'followers, then over the draws [95 % interval].', '']
        desc = res.scenario_value(s, 'description')
        lines += [f'### {s}: {desc}, gains `{g}`' if isinstance(desc, str) else f'### {s}, gains `{g}`', '']
        lines += _method_table(res, g, s, rows, start_share=False)
        if len(rows) > 1:
            lines += [f'- {_ordering_sentence(rows, "rmse_recovery", "RMSE [t_d, T]", s)}', '']
        lines += _follower_table(res, g, s, list(rows))
    return lines


def _follower_table(res: ResultsView, gains: str, scenario: str, controllers: Sequence[str]) -> list[str]:
    per = {}
    for c in controllers:
        runs = _runs(res, gains, scenario, c)
        lists = [r.get('rmse_per_follower') for r in runs if isinstance(r.get('rmse_per_follower'), list)]
        rec = [r.get('rmse_recovery_per_follower') for r in runs
               if isinstance(r.get('rmse_recovery_per_follower'), list)]
        if lists and all(len(x) == len(lists[0]) for x in lists):
            per[c] = (np.mean(np.array(lists, dtype=float), axis=0), np.mean(np.array(rec, dtype=float), axis=0))
    if not per:
        return []
    n = len(next(iter(per.values()))[0])
    lines = [f'### Every follower on {scenario} (gains `{gains}`, mean over the draws)', '',
             '| method | ' + ' | '.join(f'follower {i + 1} RMSE / [t_d, T]' for i in range(n)) + ' |',
             '|---|' + '---:|' * n]
    for c, (total, recovery) in per.items():
        lines.append(f'| {label(c)} | ' + ' | '.join(f'{_f(t)} / {_f(r)}' for t, r in zip(total, recovery)) + ' |')
    lines.append('')
    best = {i: min(per, key=lambda c: per[c][0][i]) for i in range(n)}
    if len(set(best.values())) > 1:
        lines.append('The most accurate method over the whole run differs between the followers: '
                     + '; '.join(f'follower {i + 1}: {label(c)} ({_f(per[c][0][i])})' for i, c in best.items())
                     + '. A table of one follower would rank them differently.')
    else:
        c = best[0]
        lines.append(f'{label(c)} has the lowest RMSE at every follower ('
                     + ', '.join(_f(per[c][0][i]) for i in range(n)) + ').')
    lines.append('')
    return lines


def explain_differences(res: ResultsView, mapping: Mapping[str, Any], gains: Sequence[str],
                        controllers: Sequence[str], paper: Mapping[str, Any]) -> list[str]:
    """Paragraphs on what separates our numbers from the paper's, each from the measured split."""
    out = []
    dual = list(mapping.get('dual_stage') or [])
    if not dual or not gains:
        return out
    g, s = gains[0], dual[0]
    rows = _rows(res, g, s, controllers)
    if not rows:
        return out
    shares = {c: _transient_share(res, g, s, c) for c in rows}
    finite = {c: v for c, v in shares.items() if is_finite(v)}
    if finite:
        lo_c, hi_c = min(finite, key=finite.get), max(finite, key=finite.get)
        out.append(f'**Start against recovery.** On {s} {100 * finite[lo_c]:.0f} % ({label(lo_c)}) to '
                   f'{100 * finite[hi_c]:.0f} % ({label(hi_c)}) of the mean square error (mean over followers and '
                   f'draws) falls before the first disturbance: a whole-run RMSE mostly ranks how each method '
                   f'leaves the drawn initial offsets, which the paper does not state. The recovery RMSE ranks '
                   f'the disturbance rejection: ' + _ordering_sentence(rows, 'rmse_recovery',
                                                                      'RMSE from t_d on', s))
    rmse_tiers = tiers(rows, 'rmse')
    rec_tiers = tiers(rows, 'rmse_recovery')
    first_total, first_rec = rmse_tiers[0] if rmse_tiers else [], rec_tiers[0] if rec_tiers else []
    if first_total and first_rec and set(first_total) != set(first_rec):
        out.append(f'**The most accurate method depends on the window.** Over the whole run the best group is '
                   f'{join_words([label(c) for c in first_total])}; from t_d on it is '
                   f'{join_words([label(c) for c in first_rec])}.')
    settled = {c: rows[c].get('settled_share') for c in rows if is_finite(rows[c].get('settled_share'))}
    unsettled = {c: v for c, v in settled.items() if v < 1.0}
    if unsettled:
        out.append('**ST2 needs a settled start.** The share of followers that settled before t_d (mean over draws) '
                   'is below 1 for ' + ', '.join(f'{label(c)} ({v:.2f})' for c, v in unsettled.items())
                   + '; for those followers ST2 is NaN (there is no recovery to time), so a mean ST2 over the '
                   'followers is NaN wherever one follower started too slowly, and the paper\'s ST2 values '
                   'cannot be compared with it without knowing its initial offsets.')
    table = paper.get('dual_stage_rmse', {})
    ours = {c: float(rows[c].get('rmse')) for c in rows if c in table and is_finite(rows[c].get('rmse'))}
    if ours:
        ratio = {c: ours[c] / table[c].value for c in ours if table[c].value}
        if ratio:
            lo_c, hi_c = min(ratio, key=ratio.get), max(ratio, key=ratio.get)
            out.append(f'**Absolute levels.** Our {s} RMSE (mean over followers and draws) is {ratio[lo_c]:.2g} '
                       f'({label(lo_c)}) to {ratio[hi_c]:.2g} ({label(hi_c)}) times the paper\'s value of the same '
                       'method: the paper\'s offsets, disturbance sizes and plant scaling are lost, and the ratio '
                       'is not the same for every method, so the levels say nothing about the ordering.')
    return out


def finite_time_lines(res: ResultsView, mapping: Mapping[str, Any], gains: Sequence[str]) -> list[str]:
    """The finite-time check of FTSMC on the first draw of each dual-stage scenario (from its bag)."""
    from ..scoring.bagtrace import trace_from_bag
    from ..scoring.finite_time import reaching_checks
    from ..scoring.score import scenario_config

    lines: list[str] = []
    for s in mapping.get('dual_stage') or []:
        row = res.first_run(gains[0] if gains else 'spec', s, 'ftsmc')
        bag = res.bag_path(row)
        if bag is None:
            continue
        trace = trace_from_bag(bag)
        cfg = scenario_config(trace)
        t_d = float((cfg or {}).get('metrics', {}).get('t_d', 3.0))
        checks = reaching_checks(trace, cfg, t_d)
        if not checks:
            continue
        if not lines:
            lines += ['### Finite-time reaching (FTSMC, spec 3.4), first draw', '',
                      'Measured: the time from the first step with every neighbour\'s (and the leader\'s) data '
                      'until |s| enters the boundary layer and stays in it until t_d. Bound with the residual '
                      'that acted (the neighbours\' accelerations the law did not know, disturbance, model '
                      'error, measured over the reaching interval) and without it (the derivation as stated); '
                      'inf: the residual exceeds K1 tanh(1), so the claim gives no time.', '',
                      '| scenario | follower | s(0) | measured [s] | bound with residual [s] | residual | bound '
                      'without [s] | verdict |', '|---|---:|---:|---:|---:|---:|---:|---|']
        for i, c in checks.items():
            if c.violated:
                verdict = 'violated'
            elif not math.isfinite(c.reaching_bound):
                verdict = 'no guarantee' + ('; exceeds the bound without residual' if c.nominal_violated else '')
            else:
                verdict = 'within' + ('; exceeds the bound without residual' if c.nominal_violated else '')
            lines.append(f'| {s} | {i} | {_f(c.s0)} | {_f(c.reaching_time)} | {_f(c.reaching_bound)} | '
                         f'{_f(c.reaching_residual)} | {_f(c.reaching_bound_nominal)} | {verdict} |')
    if lines:
        lines.append('')
    return lines
