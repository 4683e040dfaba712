"""The paper comparison report: our results beside every number paper A reports (spec 6.2).

:func:`generate_report` turns one or more comparison results (``results.json`` of
``hydrosync compare``) into ``docs/paper_comparison.md`` and its figures. Everything in the
report is computed from the results and the bags they name: the tables, the orderings and their
differences, the calibration values (read from the resolved scenarios and gain sets), the ARC
numbers and plots. Only the explanations are fixed text, and each states the computed facts it
rests on. Missing pieces (a scenario not run, no B0 bag) are reported as such, not guessed.
"""
from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..core.errors import ConfigError
from .compare import (
    COLUMN_LABELS,
    SPEC_GAINS,
    ComparisonResult,
    format_markdown,
    md_cell,
    merge_results,
    read_results,
)

__all__ = ['PAPER', 'PAPER_CONTROLLERS', 'arc_summary', 'generate_report', 'render_report']

ProgressFn = Callable[[str], None]

#: Paper A's seven methods, in the order of its comparison.
PAPER_CONTROLLERS = ('ftsmc', 'smc', 'etasmc', 'pid', 'fixed_time_smc', 'dobc', 'asmc')
LABELS = {'ftsmc': 'FTSMC(C)', 'smc': 'SMC', 'etasmc': 'ETASMC', 'pid': 'PID', 'fixed_time_smc': 'Fixed-Time',
          'dobc': 'DOBC', 'asmc': 'ASMC', 'arc': 'ARC', 'nominal': 'nominal'}


@dataclass(frozen=True)
class PaperValue:
    """One number of paper A as quoted in its prose (spec 6.2): ``value`` for ordering, ``text`` as printed."""

    value: float
    text: str


def _pv(text: str, value: float | None = None) -> PaperValue:
    return PaperValue(float(text.lstrip('≈')) if value is None else value, text)


#: Every number paper A reports for its comparison (spec 6.2), by table and metric.
PAPER: dict[str, dict[str, PaperValue]] = {
    'dual_stage_rmse': {'ftsmc': _pv('0.08277'), 'pid': _pv('0.07803'), 'dobc': _pv('0.07614')},
    'dual_stage_st2': {'ftsmc': _pv('1.10'), 'smc': _pv('3.54'), 'etasmc': _pv('2.70'), 'pid': _pv('4.71'),
                       'fixed_time_smc': _pv('2.04'), 'dobc': _pv('2.10'), 'asmc': _pv('2.70')},
    'continuous_rmse': {'ftsmc': _pv('0.5880')},
    'continuous_energy': {'ftsmc': _pv('47.08'), 'pid': _pv('53.39'), 'fixed_time_smc': _pv('77.39'),
                          'dobc': _pv('54.47')},
    'perturbation_rmse': {'ftsmc': _pv('≈0.58448 → 0.58433', 0.5844), 'smc': _pv('≈1.02'),
                          'etasmc': _pv('≈0.907'), 'asmc': _pv('≈0.907')},
    'perturbation_energy': {'ftsmc': _pv('≈13.317 → 13.332', 13.32), 'smc': _pv('≈37.5'), 'etasmc': _pv('≈8.26'),
                            'asmc': _pv('≈8.26'), 'fixed_time_smc': _pv('≈33.7')},
}

DEFAULT_MAP: dict[str, Any] = {
    'dual_stage': ['S0', 'S0-L'],
    'continuous': 'S1',
    'perturbation': {'P0': 'S0', 'P1': 'S2-P1', 'P2': 'S2-P2', 'P3': 'S2-P3'},
    'nonideal': 'S3',
    'angle': 'A0',
    'arc': 'B0',
}

#: Spec 11.7 prototype values of the ARC run (not paper numbers).
ARC_PROTOTYPE = {'peak_mrad': (3.6, 13.4, 5.2), 'late_mrad': 0.6, 'theta_hat': 19.0, 'theta_obs': 19.95}


# --------------------------------------------------------------------------------------------
# lookup and formatting
# --------------------------------------------------------------------------------------------


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _label(c: str) -> str:
    return LABELS.get(c, c)


def _rel(path: Path, start: Path) -> str:
    return Path(os.path.relpath(path, start)).as_posix()


class _Results:
    """Lookup of summary rows by (gains, scenario, controller)."""

    def __init__(self, result: ComparisonResult) -> None:
        self.result = result
        self.summary = result.summary()
        self.index = {(r['gains'], r['scenario'], r['controller']): r for r in self.summary}
        self.gains = list(dict.fromkeys(r['gains'] for r in self.summary))
        self.scenarios = {s['name']: s for s in result.info.get('scenarios', [])}

    def row(self, gains: str, scenario: str, controller: str) -> dict[str, Any] | None:
        return self.index.get((gains, scenario, controller))

    def value(self, gains: str, scenario: str, controller: str, key: str) -> float:
        r = self.row(gains, scenario, controller)
        if r is None:
            return math.nan
        v = r.get(key)
        return float(v) if _finite(v) else math.nan

    def has(self, gains: str, scenario: str) -> bool:
        return any(k[0] == gains and k[1] == scenario for k in self.index)

    def cell(self, gains: str, scenario: str, controller: str, key: str) -> str:
        r = self.row(gains, scenario, controller)
        if r is None:
            return 'not run'
        std = r.get('std') or {}
        finite = r.get('finite') or {}
        return md_cell(key, r.get(key), std.get(key) if std else None, finite.get(key), r.get('n'))


def _ordering(values: Mapping[str, float], key: str) -> str:
    """``A < B = C < D`` (lower is better); ties are values equal at the printed precision; NaN last."""
    fmt = {'rmse': '.5f', 'st2': '.3f', 'energy_u2': '.3f'}.get(key, '.4g')
    finite = sorted((v, c) for c, v in values.items() if _finite(v))
    parts: list[list[str]] = []
    last = None
    for v, c in finite:
        text = format(v, fmt)
        if text == last:
            parts[-1].append(_label(c))
        else:
            parts.append([_label(c)])
        last = text
    out = ' < '.join(' = '.join(p) for p in parts)
    nan = [_label(c) for c, v in values.items() if not _finite(v)]
    if nan:
        out += (' < ' if out else '') + ' = '.join(nan) + ' (NaN: never settles)'
    return out


def _compare_pairs(paper: Mapping[str, float], ours: Mapping[str, float], key: str) -> dict[str, list[str]]:
    """Pairs of methods ordered differently: ``reversed``, ``tied_ours`` (paper strict), ``split_ours`` (paper tie)."""
    fmt = {'rmse': '.5f', 'st2': '.3f', 'energy_u2': '.3f'}.get(key, '.4g')

    def rel(a: float, b: float, printed: bool) -> int:
        if not _finite(a) and not _finite(b):
            return 0
        if not _finite(a):
            return 1
        if not _finite(b):
            return -1
        if printed and format(a, fmt) == format(b, fmt):
            return 0
        return -1 if a < b else (1 if a > b else 0)

    names = [c for c in PAPER_CONTROLLERS if c in paper and c in ours]
    out: dict[str, list[str]] = {'agree': [], 'reversed': [], 'tied_ours': [], 'split_ours': []}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            p = rel(paper[a], paper[b], False)
            o = rel(ours[a], ours[b], True)
            pair = (a, b) if p <= 0 else (b, a)
            text = f'{_label(pair[0])} vs {_label(pair[1])}'
            if p == o:
                out['agree'].append(text)
            elif p != 0 and o == 0:
                out['tied_ours'].append(text)
            elif p == 0:
                out['split_ours'].append(text)
            else:
                out['reversed'].append(text)
    return out


def _pairs_sentence(pairs: Mapping[str, list[str]]) -> str:
    n = sum(len(v) for v in pairs.values())
    if n == 0:
        return 'no pair of methods to compare.'
    def listed(items: list[str]) -> str:
        return f'{len(items)} pairs' if len(items) > 6 else '; '.join(items)

    parts = [f'{len(pairs["agree"])} of {n} pairs ordered as in the paper']
    if pairs['reversed']:
        parts.append(f'**reversed**: {"; ".join(pairs["reversed"])}')
    if pairs['tied_ours']:
        parts.append(f'tied in ours, not in the paper: {listed(pairs["tied_ours"])}')
    if pairs['split_ours']:
        parts.append(f'tied in the paper, not in ours: {listed(pairs["split_ours"])}')
    return '; '.join(parts) + '.'


def _join(items: Sequence[str]) -> str:
    """``A``, ``A and B``, ``A, B and C``."""
    items = list(items)
    return ' and '.join(items) if len(items) < 3 else ', '.join(items[:-1]) + ' and ' + items[-1]


def _fmt(v: float, spec: str = '.5f') -> str:
    return format(v, spec) if _finite(v) else 'NaN'


# --------------------------------------------------------------------------------------------
# ARC (B0)
# --------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------
# report
# --------------------------------------------------------------------------------------------


def _results_dir(result: ComparisonResult) -> Path | None:
    for key in ('results_path', 'out_dir'):
        v = result.info.get(key)
        if v:
            p = Path(v)
            return p.parent if p.suffix == '.json' else p
    return None


def _bag_path(result: ComparisonResult, row: Mapping[str, Any] | None) -> Path | None:
    if row is None or not row.get('bag'):
        return None
    base = _results_dir(result)
    if base is None:
        return None
    p = base / str(row['bag'])
    return p if p.exists() else None


def _first_run(result: ComparisonResult, gains: str, scenario: str, controller: str) -> dict[str, Any] | None:
    for r in result.rows:
        if (r['gains'], r['scenario'], r['controller'], r['stat']) == (gains, scenario, controller, 'run'):
            return r
    return None


def generate_report(
    results: Sequence[ComparisonResult | str | Path],
    out: str | Path,
    *,
    figures_dir: str | Path | None = None,
    progress: ProgressFn | None = None,
    command: str | None = None,
) -> dict[str, Any]:
    """Write the report (Markdown) and its figures.

    Args:
        results: comparison results or paths of ``results.json`` / result directories.
        out: Markdown file to write.
        figures_dir: PNG directory (default: ``figures/`` next to ``out``).
        progress: optional callback for one-line progress messages.
        command: the command that regenerates the report (default: taken from the results).

    Returns:
        ``{'report': path, 'figures': [paths]}``.
    """
    loaded = [r if isinstance(r, ComparisonResult) else read_results(r) for r in results]
    if not loaded:
        raise ConfigError('report needs at least one results file')
    result = merge_results(loaded)
    out = Path(out)
    figs = Path(figures_dir) if figures_dir is not None else out.parent / 'figures'
    out.parent.mkdir(parents=True, exist_ok=True)
    text, figures = render_report(result, out.parent, figs, progress=progress, command=command)
    out.write_text(text, encoding='utf-8')
    return {'report': out, 'figures': figures}


def render_report(result: ComparisonResult, report_dir: Path, figures_dir: Path, *,
                  progress: ProgressFn | None = None, command: str | None = None) -> tuple[str, list[Path]]:
    """The report text and the figures written for it."""
    res = _Results(result)
    info = result.info
    mapping = {**DEFAULT_MAP, **(info.get('report') or {})}
    figures: list[Path] = []
    gains = res.gains or [SPEC_GAINS]
    lines: list[str] = []
    add = lines.append

    cmd = command or info.get('command') or 'hydrosync compare config/comparison.yaml --out runs/comparison ' \
                                            '--report docs/paper_comparison.md'
    add('# Paper A comparison and paper B ARC run: our numbers beside the paper\'s')
    add('')
    add(f'<!-- Generated by `{cmd}`; do not edit by hand. -->')
    add('')
    add('This report is generated from the comparison results (`results.json` of `hydrosync compare`) and the '
        'bags they name. It sets our numbers beside every number paper A reports for its comparison '
        '(spec 6.2), states the calibration chosen for the parameters the paper lost, and says where our '
        'ordering of the methods differs from the paper\'s and what would explain it. The paper\'s tables '
        'themselves are lost; its numbers survive only in the prose, so exact reproduction is not '
        'expected (spec 6.2).')
    add('')
    _section_setup(lines, res, info, mapping, gains)
    _section_calibration(lines, res, info, mapping)
    _section_gains(lines, res, info)
    fig_recovery = _figure_recovery(result, res, mapping, figures_dir, progress)
    if fig_recovery is not None:
        figures.append(fig_recovery)
    _section_tables(lines, res, mapping, gains, fig_recovery, report_dir)
    _section_orderings(lines, res, mapping, gains)
    arc = _arc_data(result, res, mapping, progress)
    fig_arc = None
    if arc is not None:
        from .plots import plot_arc

        fig_arc = plot_arc(figures_dir / 'arc_b0.png', arc['t'], arc['errors'], arc['joints'], arc['theta_hat'],
                           arc['theta_obs'], arc['true_payload'], late_after=arc['late_after'])
        figures.append(fig_arc)
    _section_arc(lines, res, mapping, arc, fig_arc, report_dir)
    _section_reproduce(lines, info, cmd)
    add('## Appendix: full results tables')
    add('')
    add(format_markdown(result, heading_level=3).split('\n', 2)[2])
    return '\n'.join(lines).rstrip('\n') + '\n', figures


# ---------------------------------------------------------------------------------- sections


def _scenario_value(res: _Results, name: str | None, *keys: str) -> Any:
    if name is None or name not in res.scenarios:
        return None
    v: Any = res.scenarios[name].get('resolved', {})
    for k in keys:
        if isinstance(v, Mapping) and k in v:
            v = v[k]
        else:
            return None
    return v


def _num_list(v: Any) -> str:
    if v is None:
        return '(not in the results)'
    if isinstance(v, (list, tuple)):
        flat = []
        for x in v:
            flat.append(_num_list(x) if isinstance(x, (list, tuple)) else f'{x:g}')
        return '[' + ', '.join(flat) + ']'
    return f'{v:g}' if isinstance(v, (int, float)) else str(v)


def _section_setup(lines: list[str], res: _Results, info: Mapping[str, Any], mapping: Mapping[str, Any],
                   gains: Sequence[str]) -> None:
    add = lines.append
    add('## 1. Setup')
    add('')
    add('| scenario | what | stage | seeds | duration [s] | dt [s] |')
    add('|---|---|---|---|---:|---:|')
    for s in info.get('scenarios', []):
        r = s.get('resolved', {})
        seeds = s.get('seeds', [])
        seed_text = (f'{seeds[0]}-{seeds[-1]} ({len(seeds)} seeds)' if len(seeds) > 1
                     else (str(seeds[0]) if seeds else '?'))
        add(f'| {s["name"]} | {s.get("description", "")} | {s.get("stage", "")} | {seed_text} | '
            f'{_num_list(r.get("duration"))} | {_num_list(r.get("dt"))} |')
    add('')
    add('Metrics (spec 5; `hydrosync score --explain` prints the definitions): the **original** tracking '
        'error e = x_1 - x_0 of the evaluated follower (follower 1, as in the paper) over the whole run. '
        'Band ε = 0.025 and dwell T_w = 1 s for every method; ST1 and ST2 are measured about t_d, the first '
        'disturbance injection (3 s on the position stage, 9 s on A0). Energy is reported both ways, '
        'labelled: **E = ∫u²dt** (its magnitudes are of the paper\'s size under our plant, spec 3.2) and '
        '**‖u‖L2 = √E**. Energy uses the input that reached the plant (after saturation and rate limit '
        'on S3). On A0 the "energy" is ∫τ²dt in N²m²s and on B0 ∫u²dt of the valve voltages in V²s.')
    add('')
    names = ', '.join(f'`{g}`' for g in gains)
    text = f'Gain sets: {names}. `spec`: every controller at its specified values (section 3).'
    for gs in info.get('gain_sets', []):
        if gs.get('name') != SPEC_GAINS:
            where = ', '.join(gs.get('scenarios') or []) or 'every scenario'
            text += (f' `{gs["name"]}`: the gain files in `{gs.get("source")}` (section 3), run on {where}'
                     + (' (position-stage gains)' if gs.get('scenarios') else '') + '.')
    add(text)
    add('')
    skipped = {}
    for s in res.result.skipped:
        skipped.setdefault((s['controller'], s['reason']), []).append(s['scenario'])
    if skipped:
        add('Skipped (the controller does not apply to the plant):')
        add('')
        for (c, reason), scen in skipped.items():
            add(f'- `{c}` on {", ".join(sorted(set(scen)))}: {reason}.')
        add('')
    wall = info.get('wall_time_s')
    if _finite(wall):
        cpu = info.get('cpu_time_s')
        cpu_text = (f' and {float(cpu):.0f} s ({float(cpu) / 60:.1f} min) of CPU time' if _finite(cpu) else '')
        add(f'The full comparison ({info.get("n_runs", "?")} runs, bags included) took **{float(wall):.0f} s '
            f'({float(wall) / 60:.1f} min)** of wall time{cpu_text} with `--jobs {info.get("jobs", 1)}` on a '
            f'{info.get("cpu_count", "?")}-core machine' + _load_text(info)
            + ('; runs of one structure ran as one batch (the same results as alone, bit for bit)'
               if info.get('batch') else '')
            + '. The report itself takes a few seconds more (it reads the dual-stage and B0 bags for the figures).')
        add('')


def _load_text(info: Mapping[str, Any]) -> str:
    load = info.get('load_average')
    if not isinstance(load, list) or not all(_finite(v) for v in load):
        return ''
    text = f' (1-minute load average {load[0]:.1f} at the start and {load[1]:.1f} at the end'
    cores = info.get('cpu_count')
    if _finite(cores) and max(load) > float(cores):
        text += ': the machine was shared with other work, so wall time exceeds CPU time / jobs'
    return text + ')'


def _section_calibration(lines: list[str], res: _Results, info: Mapping[str, Any], mapping: Mapping[str, Any]) -> None:
    add = lines.append
    dual = list(mapping.get('dual_stage') or [])
    s0 = dual[0] if dual else None
    s0l = dual[1] if len(dual) > 1 else None
    s1 = mapping.get('continuous')
    s3 = mapping.get('nonideal')
    a0 = mapping.get('angle')
    b0 = mapping.get('arc')
    pert = mapping.get('perturbation') or {}
    add('## 2. Calibration of the lost parameters')
    add('')
    add('Paper A lost its plant constants, leader, initial positions, disturbance magnitudes, non-ideality '
        'magnitudes and most gains (spec 13). We use the [A] values of spec 3-6; the values below are read '
        'from the resolved scenarios of this comparison.')
    add('')
    add('| item | our value | why |')
    add('|---|---|---|')
    params = _scenario_value(res, s0, 'plant', 'params') or {}
    plant = ', '.join(f'{k} = {v:g}' for k, v in params.items() if isinstance(v, (int, float))) or '(not in the results)'
    add(f'| position-stage plant (spec 3.2) | {plant} | normalized second-order cylinder m v̇ = -c v + b_u u + d; '
        'following the leader alone then takes ∫u²dt ≈ 12.5, close to the paper\'s FTSMC energy ≈ 13.3, which '
        'weakly supports m = 1, c = 0.5 and E = ∫u²dt |')
    ref = _scenario_value(res, s0, 'reference')
    ref_text = (f'x_0 = {_num_list(ref.get("amplitude"))} sin({_num_list(ref.get("omega"))} t)'
                if isinstance(ref, Mapping) else '(not in the results)')
    add(f'| leader (spec 3.3) | {ref_text} | the paper says "sinusoidal"; amplitude and frequency lost |')
    add(f'| initial positions x_1..x_3 | {_num_list(_scenario_value(res, s0, "plant", "initial_positions"))} '
        '(leader at 0), zero velocities | the four listed values were lost; offsets that every method brings '
        'into the band before the first disturbance, except SMC with the paper\'s slow λ = 0.8 |')
    add(f'| sampling, integration, horizon | dt = {_num_list(_scenario_value(res, s0, "dt"))} s, '
        f'{_num_list(_scenario_value(res, s0, "integrator", "method"))}, '
        f'T = {_num_list(_scenario_value(res, s0, "duration"))} s | "discrete second-order loop"; T_s lost, '
        '1 ms assumed for every method |')
    topo = _scenario_value(res, s0, 'topology')
    topo_text = (f'adjacency {_num_list(topo.get("adjacency"))}, pinning {_num_list(topo.get("pinning"))}'
                 if isinstance(topo, Mapping) else '(not in the results)')
    add(f'| follower graph (spec 1.1) | {topo_text} | all-to-all, every follower pinned: the leader '
        '"broadcasts" its reference |')
    dist = _scenario_value(res, s0, 'disturbance')
    if isinstance(dist, Mapping):
        add(f'| S0 step disturbance (spec 6.1) | levels {_num_list(dist.get("levels"))} on the intervals split by '
            f'{_num_list(dist.get("times"))} s, every follower | injection times stated; levels lost. Kept below '
            'the SMC gain 1.2 so that the paper\'s SMC can still recover (the paper reports a finite SMC ST2) |')
    dist_l = _scenario_value(res, s0l, 'disturbance')
    if isinstance(dist_l, Mapping):
        add(f'| {s0l} calibration variant | levels {_num_list(dist_l.get("levels"))} | spec 7: the default levels '
            'are rejected inside the band, so ST2 = 0 for most methods; doubling them is the smallest integer '
            'scale at which ST2 separates the methods. It exceeds SMC\'s K = 1.2, so the paper\'s SMC cannot '
            'recover there: this is a calibration to make ST2 informative, not the paper\'s setup |')
    d1 = _scenario_value(res, s1, 'disturbance')
    if isinstance(d1, Mapping):
        add(f'| {s1} continuous disturbance | d = {_num_list(d1.get("amplitude"))} sin({_num_list(d1.get("omega"))} t) '
            f'for t ≥ {_num_list(d1.get("start"))} s | "vibration / load fluctuation"; magnitude and frequency lost |')
    cases = []
    for case, name in pert.items():
        p = _scenario_value(res, name, 'perturbation')
        if isinstance(p, Mapping):
            cases.append(f'{case}: mass ×{p.get("mass", 1):g}, damping ×{p.get("damping", 1):g}')
    if cases:
        add(f'| parameter perturbation (spec 6.1) | {"; ".join(cases)}; S0 disturbances | +30 % mass and -30 % '
            'damping are stated; controllers keep the nominal model |')
    ni = _scenario_value(res, s3, 'nonideal')
    if isinstance(ni, Mapping):
        seeds = res.scenarios.get(s3, {}).get('seeds', [])
        add(f'| {s3} non-idealities | \\|u\\| ≤ {_num_list(ni.get("saturation"))}, \\|du/dt\\| ≤ '
            f'{_num_list(ni.get("rate_limit"))} 1/s, noise σ_x = {_num_list(ni.get("noise_position"))}, '
            f'σ_v = {_num_list(ni.get("noise_velocity"))}, delay {_num_list(ni.get("delay_steps"))} samples; '
            f'{len(seeds)} seeds | the four kinds are stated, their magnitudes lost; order delay → noise → '
            'controller → saturation → rate limit |')
    m = _scenario_value(res, s0, 'metrics')
    if isinstance(m, Mapping):
        add(f'| metrics | follower {m.get("follower")}, ε = {m.get("eps"):g}, T_w = {m.get("t_w"):g} s, '
            f't_d = {m.get("t_d"):g} s | ε and T_w stated; t_d = the first injection (the paper says "the '
            'disturbance time") |')
    if a0 in res.scenarios:
        d = _scenario_value(res, a0, 'disturbance') or {}
        add(f'| {a0} angle stage (spec 2) | Liu two-link arm, multi-step reference (steps at '
            f'{_num_list(_scenario_value(res, a0, "reference", "times"))} s), disturbance '
            f'{_num_list(d.get("levels"))} N m on {_num_list(d.get("times"))} s | the paper gives no arm '
            'parameters; the classic benchmark arm is a stand-in |')
    if b0 in res.scenarios:
        add(f'| {b0} 3-DOF arm (spec 8-11) | payload {_num_list(_scenario_value(res, b0, "plant", "params", "payload"))} '
            f'kg, q_d = offset + {_num_list(_scenario_value(res, b0, "reference", "amplitude"))} '
            f'sin({_num_list(_scenario_value(res, b0, "reference", "omega"))} t) rad, '
            f'dt = {_num_list(_scenario_value(res, b0, "dt"))} s, T = {_num_list(_scenario_value(res, b0, "duration"))} s '
            '| paper B\'s values; the frequency glyph is lost (ω = π gives 2-7 V valve commands); the arm '
            'geometry is reconstructed |')
    add('')


def _tuning_meta(info: Mapping[str, Any]) -> tuple[dict[str, dict[str, Any]], float, int]:
    """Gain-file tuning notes of the tuned set, the summed tuning wall time and candidate count."""
    notes: dict[str, dict[str, Any]] = {}
    wall, n = 0.0, 0
    for g in info.get('gain_sets', []):
        src = g.get('source')
        if not src or src == SPEC_GAINS:
            continue
        d = Path(src)
        table = d / 'tuning.csv'
        if table.is_file():
            with table.open(encoding='utf-8') as fh:
                for row in csv.DictReader(fh):
                    n += 1
                    try:
                        wall += float(row.get('wall_s') or 0.0)
                    except ValueError:
                        pass
        for c in g.get('params', {}):
            path = d / f'{c}.yaml'
            if path.is_file():
                from ..engine.yamlio import load_yaml_file

                data = load_yaml_file(path)
                if isinstance(data, Mapping) and isinstance(data.get('tuning'), Mapping):
                    notes[c] = dict(data['tuning'])
    return notes, wall, n


def _section_gains(lines: list[str], res: _Results, info: Mapping[str, Any]) -> None:
    add = lines.append
    add('## 3. Gains: one procedure for every controller')
    add('')
    add('**Spec defaults** (`spec`): the paper\'s stated gains where it states them (SMC switching gain '
        'K = 1.2 and surface slope λ = 0.8, used as the common slope of every baseline; ARC: paper B\'s '
        'simulation set k1 = 200, K2 = K3 = diag[310, 250, 240], k_o1 = 500, K_o2 = diag[500, 1000, 1000], '
        'Γ, Γ_o), and the [A] values of the specification elsewhere (spec 2.3, 3.4, 4), "as specified", '
        'with no per-method adjustment.')
    add('')
    tuning = info.get('tuning')
    sets = {g['name']: g for g in info.get('gain_sets', [])}
    notes, wall, n_cand = _tuning_meta(info)
    if tuning:
        box = tuning.get('box', [0.25, 4.0])
        add(f'**Equal-budget tuning** (`tuned`, `hydrosync tune`): for every controller the same procedure and '
            f'budget. Its {min(len(v) for v in tuning["gains"].values())}-'
            f'{max(len(v) for v in tuning["gains"].values())} main gains are searched over '
            f'[{box[0]:g}, {box[1]:g}] × the spec default (log-uniform) with {tuning.get("budget")} candidates: '
            f'the spec default plus the same {int(tuning.get("budget", 1)) - 1} Latin-hypercube points '
            f'(seed {tuning.get("sample_seed")}) for every controller. Objective: RMSE of follower 1 on '
            f'{tuning.get("scenario")} (seed {tuning.get("seed")}). A candidate counts only if its run completes '
            f'with ∫u²dt ≤ {tuning.get("energy_cap"):g}, twice the energy that following the leader alone needs, '
            'so that no law buys accuracy with chattering; ties go to the lower energy. The chosen gains are '
            'then run, unchanged, on the scenarios of the `tuned` set (section 1). Gain files: '
            f'`{_display(tuning.get("out", ""))}` (with `tuning.csv`, every candidate).'
            + (f' Tuning took {wall:.0f} s of summed simulation time for {n_cand} candidates.' if n_cand else ''))
        add('')
    tuned = sets.get('tuned')
    add('| controller | main gains | spec value | tuned value | RMSE on the tuning run (spec → tuned) | '
        '∫u²dt (spec → tuned) |')
    add('|---|---|---|---|---|---|')
    spec_set = sets.get(SPEC_GAINS, {})
    for c in [c for c in (*PAPER_CONTROLLERS, 'arc') if c in spec_set.get('params', {}) or
              (tuned and c in tuned.get('params', {}))]:
        names = (tuning or {}).get('gains', {}).get(c)
        spec_p = spec_set.get('params', {}).get(c, {}).get('resolved', {})
        if not names:
            main = ', '.join(f'{k} = {_num_list(v)}' for k, v in spec_p.items()
                             if k in ('k1', 'K2', 'K3', 'k_o1', 'K_o2')) if c == 'arc' else ''
            why = 'not tuned (paper B\'s stated gains)' if c == 'arc' else 'not tuned'
            add(f'| {_label(c)} | {main or "all"} | as specified | {why} | – | – |')
            continue
        tuned_p = (tuned or {}).get('params', {}).get(c, {}).get('resolved', {})
        note = notes.get(c, {})
        spec_vals = ', '.join(f'{n} = {spec_p.get(n, float("nan")):g}' for n in names)
        tuned_vals = ', '.join(f'{n} = {tuned_p[n]:g}' for n in names if n in tuned_p) or 'not tuned'
        rm = (f'{_fmt(note.get("spec_default_rmse", math.nan))} → {_fmt(note.get("rmse", math.nan))}'
              if note else '–')
        en = (f'{_fmt(note.get("spec_default_energy_u2", math.nan), ".3f")} → '
              f'{_fmt(note.get("energy_u2", math.nan), ".3f")}' if note else '–')
        add(f'| {_label(c)} | {", ".join(names)} | {spec_vals} | {tuned_vals} | {rm} | {en} |')
    add('')
    other = []
    for c, p in spec_set.get('params', {}).items():
        vals = p.get('resolved', {})
        shown = ', '.join(f'{k} = {_num_list(v)}' for k, v in vals.items()
                          if isinstance(v, (int, float, list)) and not isinstance(v, bool)
                          and not k.startswith(('angle_', 'theta', 'Gamma')) and k not in ('fd_step', 'valve_guard'))
        other.append(f'- {_label(c)}: {shown}')
    if other:
        add('<details><summary>Every numeric spec value (position-stage parameters; angle-stage ones are the '
            '<code>angle_*</code> defaults of spec 2.3)</summary>')
        add('')
        lines.extend(other)
        add('')
        add('</details>')
        add('')


def _display(path: Any) -> str:
    p = Path(str(path))
    try:
        return p.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return p.as_posix()


def _columns(res: _Results, scenarios: Sequence[str], gains: Sequence[str]) -> list[tuple[str, str]]:
    return [(g, s) for s in scenarios for g in gains if res.has(g, s)]


def _col_title(g: str, s: str) -> str:
    return f'ours {s} ({g})'


def _paper_table(lines: list[str], res: _Results, table: str, key: str, cols: Sequence[tuple[str, str]],
                 controllers: Sequence[str], *, extra_key: str | None = None) -> None:
    add = lines.append
    paper = PAPER.get(table, {})
    head = ['method', 'paper'] + [_col_title(g, s) for g, s in cols]
    if extra_key:
        head += [f'{_col_title(g, s)} {COLUMN_LABELS[extra_key]}' for g, s in cols]
    add('| ' + ' | '.join(head) + ' |')
    add('|---|' + '---:|' * (len(head) - 1))
    for c in controllers:
        cells = [_label(c), paper[c].text if c in paper else '–']
        cells += [res.cell(g, s, c, key) for g, s in cols]
        if extra_key:
            cells += [res.cell(g, s, c, extra_key) for g, s in cols]
        add('| ' + ' | '.join(cells) + ' |')
    add('')


def _figure_recovery(result: ComparisonResult, res: _Results, mapping: Mapping[str, Any], figures_dir: Path,
                     progress: ProgressFn | None) -> Path | None:
    dual = list(mapping.get('dual_stage') or [])
    panels = []
    injections: tuple[float, ...] = ()
    eps = 0.025
    for s in dual:
        series = {}
        for c in PAPER_CONTROLLERS:
            bag = _bag_path(result, _first_run(result, SPEC_GAINS, s, c))
            if bag is None:
                continue
            from .bagtrace import trace_from_bag

            if progress is not None:
                progress(f'reading {bag}')
            tr = trace_from_bag(bag)
            follower = int(tr.metrics_config.get('follower', 1) or 1)
            e = tr.followers[follower - 1].position[:, 0] - tr.reference[:, 0]
            series[c] = (tr.t, e)
            injections = tr.injection_times
            eps = float(tr.metrics_config.get('eps', eps))
        if series:
            panels.append((f'{s} (gains spec): evaluated follower', series))
    if not panels:
        return None
    from .plots import plot_recovery

    return plot_recovery(figures_dir / 'position_stage_errors.png', panels, eps=eps, injections=injections,
                         labels=LABELS)


def _section_tables(lines: list[str], res: _Results, mapping: Mapping[str, Any], gains: Sequence[str],
                    fig: Path | None, report_dir: Path) -> None:
    add = lines.append
    dual = list(mapping.get('dual_stage') or [])
    ctrls = PAPER_CONTROLLERS
    add('## 4. Our numbers beside the paper\'s')
    add('')
    add('Cells are ours unless the column says "paper". `not run`: the scenario or controller is not in the '
        'results. Noise-driven scenarios show mean ± sample standard deviation over the seeds.')
    add('')
    add('### 4.1 Dual-stage comparison (the paper\'s "Table 3", also called "Table 2"): RMSE and ST2')
    add('')
    present = [s for s in dual if any(res.has(g, s) for g in gains)]
    add(f'The paper\'s comparison with steps at 3, 6, 9, 12, 15 s corresponds to our {dual[0] if dual else "S0"}'
        + (f'; {dual[1]} is the calibration variant with doubled steps' if len(present) > 1 else '') + '.')
    add('')
    cols = _columns(res, dual, gains)
    add('RMSE:')
    add('')
    _paper_table(lines, res, 'dual_stage_rmse', 'rmse', cols, ctrls)
    add('ST2 [s] (recovery after t_d = 3 s; 0: the error never leaves the band; NaN: never settles). '
        'The worst ST2 over all five injections is in the appendix tables.')
    add('')
    _paper_table(lines, res, 'dual_stage_st2', 'st2', cols, ctrls)
    add('ST1 [s] and energy (the paper reports neither for this comparison):')
    add('')
    head = ['method'] + [f'{_col_title(g, s)} ST1' for g, s in cols] + [f'{_col_title(g, s)} ∫u²dt' for g, s in cols]
    add('| ' + ' | '.join(head) + ' |')
    add('|---|' + '---:|' * (len(head) - 1))
    for c in ctrls:
        add('| ' + ' | '.join([_label(c)] + [res.cell(g, s, c, 'st1') for g, s in cols]
                              + [res.cell(g, s, c, 'energy_u2') for g, s in cols]) + ' |')
    add('')
    if fig is not None:
        add(f'![Tracking error of follower 1 on the dual-stage scenarios]({_rel(fig, report_dir)})')
        add('')
        add('*Figure 1.* Tracking error e = x_1 - x_0 of the evaluated follower for each method (gains `spec`), '
            'with the band ±ε. Dotted lines: disturbance steps. The initial offset (0.2 at t = 0) is off-scale.')
        add('')
    s1 = mapping.get('continuous')
    add(f'### 4.2 Continuous-disturbance test ({s1})')
    add('')
    cols1 = _columns(res, [s1] if s1 else [], gains)
    add('RMSE:')
    add('')
    _paper_table(lines, res, 'continuous_rmse', 'rmse', cols1, ctrls)
    add('Energy: paper value; ours as E = ∫u²dt and as ‖u‖L2 = √E.')
    add('')
    _paper_table(lines, res, 'continuous_energy', 'energy_u2', cols1, ctrls, extra_key='energy_l2')
    pert = mapping.get('perturbation') or {}
    add('### 4.3 Parameter perturbation (the paper\'s Tables 4 and 5)')
    add('')
    add('The paper gives one approximate value per method "across all cases" (P0 nominal, P1 mass +30 %, '
        'P2 damping -30 %, P3 both); ours per case: ' + ', '.join(f'{k} = {v}' for k, v in pert.items()) + '.')
    add('')
    for key, table, title in (('rmse', 'perturbation_rmse', 'RMSE'), ('energy_u2', 'perturbation_energy',
                                                                        'Energy ∫u²dt')):
        add(f'{title}:')
        add('')
        for g in gains:
            cases = [(k, v) for k, v in pert.items() if res.has(g, v)]
            if not cases:
                continue
            paper = PAPER[table]
            head = ['method', 'paper'] + [f'ours {k} ({g})' for k, _ in cases] + [f'ours spread P0-P3 ({g})']
            add('| ' + ' | '.join(head) + ' |')
            add('|---|' + '---:|' * (len(head) - 1))
            for c in ctrls:
                vals = [res.value(g, v, c, key) for _, v in cases]
                spread = (f'{min(vals):{".5f" if key == "rmse" else ".3f"}} – {max(vals):{".5f" if key == "rmse" else ".3f"}}'
                          if all(_finite(v) for v in vals) else 'NaN')
                add('| ' + ' | '.join([_label(c), paper[c].text if c in paper else '–']
                                      + [res.cell(g, v, c, key) for _, v in cases] + [spread]) + ' |')
            add('')
    s3 = mapping.get('nonideal')
    if any(res.has(g, s3) for g in gains):
        add(f'### 4.4 Non-idealities ({s3}; the paper reports no number)')
        add('')
        cols3 = _columns(res, [s3], gains)
        head = ['method'] + [f'{_col_title(g, s)} {COLUMN_LABELS[k]}' for k in ('rmse', 'st2', 'energy_u2')
                             for g, s in cols3]
        add('| ' + ' | '.join(head) + ' |')
        add('|---|' + '---:|' * (len(head) - 1))
        for c in ctrls:
            add('| ' + ' | '.join([_label(c)] + [res.cell(g, s, c, k) for k in ('rmse', 'st2', 'energy_u2')
                                                 for g, s in cols3]) + ' |')
        add('')
    a0 = mapping.get('angle')
    if any(res.has(g, a0) for g in gains):
        add(f'### 4.5 Angle stage ({a0}; the paper reports no number)')
        add('')
        add('Error norm over both joints [rad]; ST2 after the step at t_d = 9 s when the disturbance starts '
            '(later steps at 12 and 15 s leave the band again, so ST2 ≥ 6 s means "settled only after the '
            'last step"); energy ∫τ²dt [N²m²s].')
        add('')
        cols0 = _columns(res, [a0], gains)
        keys = ('rmse', 'st1', 'st2', 'peak_error', 'energy_u2')
        head = ['method'] + [f'{COLUMN_LABELS[k]}' for k in keys for _ in cols0]
        add('| ' + ' | '.join(head) + ' |')
        add('|---|' + '---:|' * (len(head) - 1))
        for c in ctrls:
            add('| ' + ' | '.join([_label(c)] + [res.cell(g, s, c, k) for k in keys for g, s in cols0]) + ' |')
        add('')


def _section_orderings(lines: list[str], res: _Results, mapping: Mapping[str, Any], gains: Sequence[str]) -> None:
    add = lines.append
    dual = list(mapping.get('dual_stage') or [])
    s1 = mapping.get('continuous')
    pert = mapping.get('perturbation') or {}
    add('## 5. Where our ordering differs from the paper\'s')
    add('')
    add('Lower is better for every metric; "=" means equal at the printed precision; NaN (never settles) ranks '
        'last. Only the methods the paper gives a number for are ordered. Pairs are named with the paper\'s '
        'better method first.')
    add('')
    checks: list[tuple[str, str, str, list[str]]] = []
    for s in dual:
        checks.append(('dual-stage RMSE', 'dual_stage_rmse', 'rmse', [s]))
        checks.append(('dual-stage ST2', 'dual_stage_st2', 'st2', [s]))
    if s1:
        checks.append(('continuous-disturbance energy', 'continuous_energy', 'energy_u2', [s1]))
    if pert:
        checks.append(('parameter-perturbation RMSE (ours: mean over the cases)', 'perturbation_rmse', 'rmse',
                       list(pert.values())))
        checks.append(('parameter-perturbation energy (ours: mean over the cases)', 'perturbation_energy',
                       'energy_u2', list(pert.values())))
    add('| quantity | ours | paper ordering | our ordering | agreement |')
    add('|---|---|---|---|---|')
    for title, table, key, scen in checks:
        paper = {c: v.value for c, v in PAPER[table].items()}
        for g in gains:
            if not all(res.has(g, s) for s in scen):
                continue
            ours = {c: float(np.mean([res.value(g, s, c, key) for s in scen])) for c in paper
                    if all(res.row(g, s, c) is not None for s in scen)}
            where = scen[0] if len(scen) == 1 else '/'.join(scen)
            pairs = _compare_pairs(paper, ours, key)
            add(f'| {title} | {where} ({g}) | {_ordering(paper, key)} | {_ordering(ours, key)} | '
                f'{_pairs_sentence(pairs)} |')
    add('')
    add('### What would explain the differences')
    add('')
    for para in _explanations(res, mapping, gains):
        add(f'- {para}')
    add('')


def _fixed_time_offset(params: Mapping[str, Any], d: float) -> float:
    """Steady tracking error of the fixed-time law under a constant step ``d`` (normalized plant).

    With the model feedforward the sliding variable obeys ``ds/dt = -k1 sig^alpha(s) - k2 sig^beta(s) + d``
    (unit mass and input gain), so it rests where ``k1 s^alpha + k2 s^beta = |d|`` and ``e = s / lam``.
    """
    k1, k2 = float(params.get('k1', math.nan)), float(params.get('k2', math.nan))
    a, b, lam = float(params.get('alpha', math.nan)), float(params.get('beta', math.nan)), float(params.get('lam', math.nan))
    if not all(_finite(v) and v > 0 for v in (k1, k2, a, b, lam)) or not d:
        return math.nan
    lo, hi = 0.0, 1.0
    while k1 * hi ** a + k2 * hi ** b < abs(d):
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if k1 * mid ** a + k2 * mid ** b < abs(d) else (lo, mid)
    return 0.5 * (lo + hi) / lam


def _spread(values: Sequence[float]) -> float:
    fin = [v for v in values if _finite(v)]
    return (max(fin) - min(fin)) / min(fin) if len(fin) > 1 and min(fin) > 0 else math.nan


def _explanations(res: _Results, mapping: Mapping[str, Any], gains: Sequence[str]) -> list[str]:
    out = []
    g = SPEC_GAINS if SPEC_GAINS in gains else gains[0]
    tuned = next((x for x in gains if x != g), None)
    dual = list(mapping.get('dual_stage') or [])
    s0 = dual[0] if dual else 'S0'
    s0l = dual[1] if len(dual) > 1 else None
    ctrls = PAPER_CONTROLLERS
    ran = [c for c in ctrls if res.row(g, s0, c) is not None]
    gain_info = {x['name']: x for x in res.result.info.get('gain_sets', [])}

    def params(gs: str, c: str) -> Mapping[str, Any]:
        return gain_info.get(gs, {}).get('params', {}).get(c, {}).get('resolved', {})

    rm = {c: res.value(g, s0, c, 'rmse') for c in ran}
    fin = [v for v in rm.values() if _finite(v)]
    if fin:
        out.append(f'**Absolute levels.** Our {s0} RMSE is {min(fin):.4f}-{max(fin):.4f} against the paper\'s '
                   '0.076-0.083. Over a 20 s run the RMSE is dominated by the initial transient from the '
                   'initial offsets, which are [A] values (the paper\'s four initial positions and its leader '
                   'amplitude were lost); a larger offset or a larger leader scales every method\'s RMSE. '
                   'Absolute values are therefore not comparable; orderings and ratios are.')
    three = [c for c in ('dobc', 'pid', 'ftsmc') if c in ran]
    if len(three) == 3:
        text = (f'**Dual-stage RMSE (DOBC, PID, FTSMC).** The paper\'s three values differ by '
                f'{100 * _spread([0.07614, 0.07803, 0.08277]):.0f} %; ours by '
                f'{100 * _spread([rm[c] for c in three]):.0f} % with the spec gains '
                f'({_ordering({c: rm[c] for c in three}, "rmse")})')
        if tuned and all(res.row(tuned, s0, c) is not None for c in three):
            rt = {c: res.value(tuned, s0, c, 'rmse') for c in three}
            text += (f' and by {100 * _spread(list(rt.values())):.0f} % with the tuned gains '
                     f'({_ordering(rt, "rmse")})')
            flips = _ordering({c: rm[c] for c in three}, 'rmse') != _ordering(rt, 'rmse')
            text += ('. The order changes with the gains, so a reversal here says more about the lost gains than '
                     'about the laws' if flips else '. The order is the same for both gain sets')
        if _finite(rm.get('dobc')) and rm['dobc'] == min(rm[c] for c in three):
            text += ('. With spec gains DOBC is the most accurate of ours, as in the paper: its observer cancels '
                     'each step within about 1/L')
        out.append(text + '.')
    st2 = {c: res.value(g, s0, c, 'st2') for c in ran}
    zero = [c for c, v in st2.items() if _finite(v) and v == 0.0]
    if st2:
        text = (f'**ST2 on {s0}.** With the default step levels the error of {len(zero)} of {len(st2)} methods '
                f'({", ".join(_label(c) for c in zero) or "none"}) never leaves the band after t_d = 3 s, so '
                'ST2 = 0 and cannot rank them, whereas the paper reports 1.1-4.7 s for every method. The paper\'s '
                'disturbances were evidently larger relative to its band (spec 7: disturbance magnitude is a '
                'calibration knob).')
        if s0l and res.has(g, s0l):
            st2l = {c: res.value(g, s0l, c, 'st2') for c in ctrls if res.row(g, s0l, c) is not None}
            pos = [c for c, v in st2l.items() if _finite(v) and v > 0.0]
            nil = [c for c, v in st2l.items() if _finite(v) and v == 0.0]
            nan = [c for c, v in st2l.items() if not _finite(v)]
            text += (f' On {s0l} (doubled steps) ST2 > 0 for {len(pos)} methods ('
                     + _join([f'{_label(c)} {st2l[c]:.2f} s' for c in pos]) + ')'
                     + (f', ST2 = 0 for {_join([_label(c) for c in nil])}' if nil else '')
                     + (f', and {_join([_label(c) for c in nan])} never recover' if nan else '')
                     + '. SMC with the paper\'s fixed K = 1.2 cannot reject a step larger than 1.2, which the '
                       'paper\'s finite SMC ST2 (3.54 s) rules out for its own setup. DOBC\'s observer estimates '
                       'the step itself; FTSMC and ASMC must first adapt their switching gain (initially 1.2) past '
                       'the new level 1.6.')
            pk_e, pk_a = res.value(g, s0l, 'etasmc', 'peak_error'), res.value(g, s0l, 'asmc', 'peak_error')
            if 'etasmc' in st2l and 'asmc' in st2l and st2l['etasmc'] != st2l['asmc'] and _finite(pk_e) \
                    and _finite(pk_a):
                text += (f' ST2 is a threshold metric: ETASMC and ASMC track almost alike (peak |e| after t_d '
                         f'{pk_e:.4f} and {pk_a:.4f}), yet their ST2 is {st2l["etasmc"]:.2f} s and '
                         f'{st2l["asmc"]:.2f} s, because one of them stays just inside the band during the first '
                         'T_w after t_d and the other does not.')
            text += (' The paper\'s ST2 ranking (FTSMC fastest) therefore depends on disturbance sizes, gains and '
                     'adaptation rates we cannot recover; neither variant is its setup.')
        out.append(text)
    ft = params(g, 'fixed_time_smc')
    levels = _scenario_value(res, s0, 'disturbance', 'levels')
    d1 = next((float(v[0] if isinstance(v, list) else v) for v in (levels or []) if (v[0] if isinstance(v, list) else v)),
              0.0)
    off = _fixed_time_offset(ft, d1) if ft else math.nan
    if _finite(off) and res.row(g, s0, 'fixed_time_smc') is not None:
        text = (f'**Fixed-Time.** It has no integral or adaptive term: under a constant step d its sliding '
                f'variable rests where k1 |s|^α + k2 |s|^β = |d|, i.e. at a tracking offset e = s/λ ≈ {off:.3f} for '
                f'the first step d = {d1:g} with the [A] gains k1 = {ft.get("k1"):g}, k2 = {ft.get("k2"):g} and the '
                f'shared λ = {ft.get("lam"):g}. That is {"outside" if off > 0.025 else "inside"} the band, hence '
                f'our ST2 of {res.value(g, s0, "fixed_time_smc", "st2"):.2f} s on {s0} against the paper\'s 2.04 s')
        if tuned and res.row(tuned, s0, 'fixed_time_smc') is not None:
            ftt = params(tuned, 'fixed_time_smc')
            off_t = _fixed_time_offset(ftt, d1)
            text += (f'; with the tuned gains (k1 = {ftt.get("k1"):g}, λ = {ftt.get("lam"):g}) the offset is '
                     f'{off_t:.3f} and ST2 = {res.value(tuned, s0, "fixed_time_smc", "st2"):.2f} s')
        out.append(text + '. The paper\'s Fixed-Time gains are lost; they were evidently stiffer than our [A] '
                   'values.')
    e_eta, e_as = res.value(g, s0, 'etasmc', 'rmse'), res.value(g, s0, 'asmc', 'rmse')
    events = res.value(g, s0, 'etasmc', 'events')
    if _finite(e_eta) and _finite(e_as):
        dur = res.scenarios.get(s0, {}).get('resolved', {})
        samples = (round(float(dur.get('duration', 0)) / float(dur.get('dt', 1)))
                   if dur.get('duration') and dur.get('dt') else None)
        ev = (f'updates its command at {events:.0f} of {samples} samples ({100 * events / samples:.1f} %) and '
              'holds it in between' if _finite(events) and samples else 'holds its command between events')
        out.append(f'**ETASMC = ASMC in the paper.** The paper reports identical RMSE, ST2 and energy for the two; '
                   f'ours differ (RMSE {e_eta:.5f} vs {e_as:.5f} on {s0}; our ETASMC {ev}). Our ETASMC with '
                   'trigger threshold δ_s = 0 reproduces ASMC exactly (unit-tested), so the paper\'s code most '
                   'likely fired at every sample or shared one law between the two.')
    pert = mapping.get('perturbation') or {}
    cases = [v for v in pert.values() if res.row(g, v, 'ftsmc') is not None]
    text = ('**Parameter-perturbation table.** The paper\'s FTSMC RMSE there (≈0.584) is seven times its '
            'dual-stage RMSE (0.083) while its energy (≈13.3) is below the continuous-disturbance energy '
            '(47.08), and the continuous test\'s FTSMC RMSE (0.5880) is again ≈0.58. Tables 3 (continuous '
            'part), 4 and 5 were therefore probably produced with another setup (e.g. another error signal, '
            'follower, reference or non-idealities) that the text does not describe (spec 6.2, '
            'inconsistency 1). Our perturbation cases reuse S0, so our values stay at S0 levels; only the spread '
            'across the cases is comparable: the paper\'s FTSMC RMSE changes by 0.03 % across its cases')
    if cases:
        sp = _spread([res.value(g, v, 'ftsmc', 'rmse') for v in cases])
        text += f', ours by {100 * sp:.0f} % (spec gains)'
        if tuned and all(res.row(tuned, v, 'ftsmc') is not None for v in cases):
            text += f' and {100 * _spread([res.value(tuned, v, "ftsmc", "rmse") for v in cases]):.1f} % (tuned)'
        most = min((c for c in ctrls if all(res.row(g, v, c) is not None for v in cases)),
                   key=lambda c: _spread([res.value(g, v, c, 'rmse') for v in cases]), default=None)
        if most:
            text += (f'; the least sensitive of ours with spec gains is {_label(most)} '
                     f'({100 * _spread([res.value(g, v, most, "rmse") for v in cases]):.0f} %)')
    out.append(text + '.')
    e_ff = [res.value(g, s0, c, 'energy_u2') for c in ('etasmc', 'asmc')]
    if all(_finite(v) for v in e_ff):
        out.append(f'**ETASMC/ASMC energy.** The paper\'s ≈8.26 is below the ≈12.5 that merely following '
                   f'x_0 = sin t needs with our plant; ours is {e_ff[0]:.2f}/{e_ff[1]:.2f} on {s0}. Combined with '
                   'their poor RMSE (≈0.907) this suggests the paper\'s ETASMC/ASMC ran without the model '
                   'feedforward (spec 4.1 note; `feedforward: false` in our implementation) or on a smaller '
                   'reference; ours keep the feedforward that every model-based baseline shares.')
    energies = {c: res.value(g, s0, c, 'energy_u2') for c in ran}
    if _finite(energies.get('smc')):
        rank = 1 + sum(1 for v in energies.values() if _finite(v) and v > energies['smc'])
        out.append(f'**SMC energy.** Ours is {"the highest" if rank == 1 else f"number {rank}"} of {len(energies)} '
                   f'on {s0} ({energies["smc"]:.2f}), as in the paper (≈37.5, the highest it reports): the sign '
                   'switching at 1 kHz chatters with amplitude K = 1.2, adding up to K² T to ∫u²dt.')
    s1 = mapping.get('continuous')
    e1 = {c: res.value(g, s1, c, 'energy_u2') for c in ctrls if s1 and res.row(g, s1, c) is not None}
    if e1 and all(_finite(v) for v in e1.values()):
        four = {c: e1[c] for c in ('ftsmc', 'pid', 'fixed_time_smc', 'dobc') if c in e1}
        text = (f'**Continuous disturbance.** Our energies ({", ".join(f"{_label(c)} {v:.1f}" for c, v in four.items())}) '
                'are of the paper\'s size (47-77), which supports E = ∫u²dt with our d = 2 sin 2t; they are '
                'dominated by cancelling the disturbance itself (∫d²dt ≈ 34 over 17 s), so they differ by only '
                f'{100 * _spread(list(four.values())):.0f} %, while the paper\'s Fixed-Time needs 64 % more than its '
                'FTSMC (77.39 vs 47.08); the paper\'s disturbance and Fixed-Time gains are both lost.')
        r_smc = res.value(g, s1, 'smc', 'rmse')
        if _finite(r_smc):
            text += (f' SMC cannot follow there (RMSE {r_smc:.3f}): the amplitude 2 exceeds its switching gain '
                     '1.2, the same limit as on the doubled steps.')
        out.append(text)
    s3 = mapping.get('nonideal')
    e3 = {c: res.value(g, s3, c, 'energy_u2') for c in ctrls if s3 and res.row(g, s3, c) is not None}
    if e3 and _finite(e3.get('ftsmc')) and e3['ftsmc'] == max(e3.values()):
        sd = (res.row(g, s3, 'ftsmc') or {}).get('std') or {}
        out.append(f'**Non-idealities ({s3}, no paper number).** FTSMC needs the most energy there '
                   f'({e3["ftsmc"]:.1f} ± {float(sd.get("energy_u2", math.nan)):.1f} over the seeds, the others '
                   f'{min(v for c, v in e3.items() if c != "ftsmc"):.1f}-'
                   f'{max(v for c, v in e3.items() if c != "ftsmc"):.1f}): measurement noise passes through its '
                   'narrow tanh layer (φ = 0.02) and chatters, as the spec 7 prototype found; a wider layer or a '
                   'velocity filter would remove it. The paper reports no numbers for this test.')
    if tuned:
        rt = {c: res.value(tuned, s0, c, 'rmse') for c in ran if res.row(tuned, s0, c) is not None}
        if rt and fin:
            best_s = min(ran, key=lambda c: rm[c] if _finite(rm[c]) else math.inf)
            best_t = min(rt, key=lambda c: rt[c] if _finite(rt[c]) else math.inf)
            out.append(f'**Tuned gains.** After the same search for every method the {s0} RMSE range narrows from '
                       f'{min(fin):.4f}-{max(fin):.4f} to {min(rt.values()):.4f}-{max(rt.values()):.4f}, and the '
                       f'most accurate method changes from {_label(best_s)} to {_label(best_t)}. Orderings that '
                       'flip between the two gain sets are a matter of gains, not of the laws; those that hold in '
                       'both are the robust findings.')
    return out


def _arc_data(result: ComparisonResult, res: _Results, mapping: Mapping[str, Any],
              progress: ProgressFn | None) -> dict[str, Any] | None:
    b0 = mapping.get('arc')
    if not b0:
        return None
    row = None
    for g in res.gains:
        row = _first_run(result, g, b0, 'arc')
        if row is not None:
            break
    bag = _bag_path(result, row)
    if bag is None:
        return None
    from .bagtrace import trace_from_bag

    if progress is not None:
        progress(f'reading {bag}')
    trace = trace_from_bag(bag)
    payload = _scenario_value(res, b0, 'plant', 'params', 'payload')
    return arc_summary(trace, true_payload=float(payload) if payload is not None else 20.0)


def _section_arc(lines: list[str], res: _Results, mapping: Mapping[str, Any], arc: dict[str, Any] | None,
                 fig: Path | None, report_dir: Path) -> None:
    add = lines.append
    b0 = mapping.get('arc')
    add(f'## 6. Paper B: observer-based ARC on the 3-DOF arm ({b0})')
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
        f'{arc["u_range"][0]:.2f} … {arc["u_range"][1]:.2f} V'
        + (f'; chamber pressures within {arc["p_range"][0] / 1e6:.2f} … {arc["p_range"][1] / 1e6:.2f} MPa'
           if 'p_range' in arc else '') + '.')
    add('')
    add('Payload estimates [kg] (true 20 kg):')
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
        add(f'![ARC tracking errors and payload estimates]({_rel(fig, report_dir)})')
        add('')
        add('*Figure 2.* ARC on B0: joint tracking errors (linear and log scale) and the controller\'s and the '
            'observer\'s payload estimates against the true 20 kg.')
        add('')


def _section_reproduce(lines: list[str], info: Mapping[str, Any], cmd: str) -> None:
    add = lines.append
    add('## 7. Reproduce')
    add('')
    add('```')
    add('nice -n 19 hydrosync tune config/comparison.yaml            # optional: rewrites config/controllers/tuned/')
    add(f'nice -n 19 {cmd}')
    add('hydrosync report runs/comparison --out docs/paper_comparison.md   # report only, from saved results')
    add('```')
    add('')
    add('`--jobs N` runs N simulations in parallel (default: the number of cores; the numbers do not '
        'depend on it). Each run\'s bag is in `bags/` of the results directory and `hydrosync score BAG` '
        'reproduces its row.')
    add('')
