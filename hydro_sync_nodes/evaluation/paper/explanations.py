"""The report's explanations ("What would explain the differences") of where our ordering departs from paper A's.

Every number in the text comes from paper A's numbers (:mod:`.paper`), the resolved scenarios and
gain sets of the results, or the results themselves; only the reasoning is fixed text.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ...core import metrics
from ..campaigns.config import SPEC_GAINS
from ..tables.cells import is_finite
from .numbers import PAPER, PAPER_CONTROLLERS, PaperValue
from .report_view import ResultsView, join_words, label, ordering, spread

__all__ = ['explanations', 'first_step', 'fixed_time_offset', 'leader_energy', 'number_text', 'sine']

_WORDS = ('zero', 'one', 'two', 'three', 'four', 'five', 'six', 'seven', 'eight', 'nine', 'ten', 'eleven', 'twelve')


def _times(ratio: float) -> str:
    """``seven times`` for a ratio of about 7 (digits above twelve)."""
    n = int(round(ratio))
    return f'{_WORDS[n] if 0 <= n < len(_WORDS) else n} times'


def _scalar(v: Any) -> Any:
    """The first entry of a per-channel or per-follower list, the value itself otherwise."""
    while isinstance(v, (list, tuple)) and v:
        v = v[0]
    return v


def number_text(v: Any, spec: str = 'g') -> str:
    """A number with format ``spec``; ``?`` when unknown."""
    v = _scalar(v)
    return format(v, spec) if is_finite(v) else '?'


def sine(amplitude: Any, omega: Any, t: str = 't') -> str:
    """``A sin ωt`` as the report writes it: ``sin t``, ``2 sin 2t``."""
    a, w = _scalar(amplitude), _scalar(omega)
    arg = t if w == 1 else f'{number_text(w)}{t}'
    return f'sin {arg}' if a == 1 else f'{number_text(a)} sin {arg}'


def first_step(levels: Any) -> float:
    """The first non-zero step level (its first channel), 0 if there is none."""
    return next((float(_scalar(v)) for v in (levels or []) if _scalar(v)), 0.0)


def leader_energy(res: ResultsView, scenario: str | None) -> float:
    """∫u²dt [input² s] that following a sinusoidal leader alone needs on a position-stage plant.

    The feedforward of ``m ẍ = -c ẋ + b_u u`` on ``x_0 = A sin ωt`` has mean square
    ``(Aω/b_u)² (m²ω² + c²) / 2``, over the run's duration; NaN if the scenario does not say.
    """
    p = res.scenario_value(scenario, 'plant', 'params') or {}
    ref = res.scenario_value(scenario, 'reference') or {}
    m, c, b = (_scalar(p.get(k)) for k in ('mass', 'damping', 'b_u'))
    a, w = _scalar(ref.get('amplitude')), _scalar(ref.get('omega'))
    duration = res.scenario_value(scenario, 'duration')
    if ref.get('kind') != 'sinusoid' or not all(is_finite(v) for v in (m, c, b, a, w, duration)) or not b:
        return math.nan
    return float(duration) * (a * w / b) ** 2 * (m ** 2 * w ** 2 + c ** 2) / 2.0


def fixed_time_offset(params: Mapping[str, Any], d: float) -> float:
    """Steady tracking error of the fixed-time law under a constant step ``d`` (normalized plant).

    With the model feedforward the sliding variable obeys ``ds/dt = -k1 sig^alpha(s) - k2 sig^beta(s) + d``
    (unit mass and input gain), so it rests where ``k1 s^alpha + k2 s^beta = |d|`` and ``e = s / lam``.
    """
    k1, k2 = float(params.get('k1', math.nan)), float(params.get('k2', math.nan))
    a, b = float(params.get('alpha', math.nan)), float(params.get('beta', math.nan))
    lam = float(params.get('lam', math.nan))
    if not all(is_finite(v) and v > 0 for v in (k1, k2, a, b, lam)) or not d:
        return math.nan
    lo, hi = 0.0, 1.0
    while k1 * hi ** a + k2 * hi ** b < abs(d):
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if k1 * mid ** a + k2 * mid ** b < abs(d) else (lo, mid)
    return 0.5 * (lo + hi) / lam


def _st2_text(value: float) -> str:
    """A mean ST2 in prose: its value, or why there is none."""
    return f'= {value:.2f} s' if is_finite(value) else 'is NaN (a follower never settles into the band)'


def _paper(table: str, controller: str) -> PaperValue:
    return PAPER[table][controller]


def _paper_range(table: str, spec: str) -> str:
    """``lo-hi`` of a paper table's values."""
    values = [v.value for v in PAPER[table].values()]
    return f'{min(values):{spec}}-{max(values):{spec}}'


def explanations(res: ResultsView, mapping: Mapping[str, Any], gains: Sequence[str]) -> list[str]:
    """One paragraph per difference that the results show (a paragraph whose data is missing is left out)."""
    out = []
    g = SPEC_GAINS if SPEC_GAINS in gains else gains[0]
    tuned = next((x for x in gains if x != g), None)
    dual = list(mapping.get('dual_stage') or [])
    s0 = dual[0] if dual else 'S0'
    s0l = dual[1] if len(dual) > 1 else None
    ctrls = PAPER_CONTROLLERS
    ran = [c for c in ctrls if res.row(g, s0, c) is not None]
    smc_k = number_text(res.param(g, 'smc', 'K'))
    ref = res.scenario_value(s0, 'reference') or {}
    eps = res.scenario_value(s0, 'metrics', 'eps')
    eps = float(eps) if is_finite(eps) else metrics.DEFAULT_EPS

    rm = {c: res.value(g, s0, c, 'rmse') for c in ran}
    three = [c for c in ('dobc', 'pid', 'ftsmc') if c in ran]
    if len(three) == 3:
        text = (f'**Dual-stage RMSE (DOBC, PID, FTSMC).** The paper\'s three values differ by '
                f'{100 * spread([_paper("dual_stage_rmse", c).value for c in three]):.0f} %; ours by '
                f'{100 * spread([rm[c] for c in three]):.0f} % with the spec gains '
                f'({ordering({c: rm[c] for c in three}, "rmse")})')
        if tuned and all(res.row(tuned, s0, c) is not None for c in three):
            rt = {c: res.value(tuned, s0, c, 'rmse') for c in three}
            text += (f' and by {100 * spread(list(rt.values())):.0f} % with the tuned gains '
                     f'({ordering(rt, "rmse")})')
            flips = ordering({c: rm[c] for c in three}, 'rmse') != ordering(rt, 'rmse')
            text += ('. The order changes with the gains, so a reversal here says more about the lost gains than '
                     'about the laws' if flips else '. The order is the same for both gain sets')
        out.append(text + '.')
    if s0l and res.has(g, s0l):
        st2l = {c: res.value(g, s0l, c, 'st2') for c in ctrls if res.row(g, s0l, c) is not None}
        nan = [c for c, v in st2l.items() if not is_finite(v)]
        initial = sorted({number_text(res.param(g, 'ftsmc', 'K1_0')), number_text(res.param(g, 'asmc', 'K0'))})
        level = number_text(first_step(res.scenario_value(s0l, 'disturbance', 'levels')))
        out.append(f'**Doubled steps ({s0l}).** SMC with the paper\'s fixed K = {smc_k} cannot reject a step larger '
                   f'than {smc_k}, which the paper\'s finite SMC ST2 ({_paper("dual_stage_st2", "smc").text} s) rules '
                   f'out for its own setup; DOBC\'s observer estimates the step itself, while FTSMC and ASMC must '
                   f'first adapt their switching gain (initially {join_words(initial)}) past the new level {level}.'
                   + (f' Mean ST2 over followers and draws is NaN for {join_words([label(c) for c in nan])}.'
                      if nan else ''))
    ft = res.params(g, 'fixed_time_smc')
    d1 = first_step(res.scenario_value(s0, 'disturbance', 'levels'))
    off = fixed_time_offset(ft, d1) if ft else math.nan
    if is_finite(off) and res.row(g, s0, 'fixed_time_smc') is not None:
        text = (f'**Fixed-Time.** It has no integral or adaptive term: under a constant step d its sliding '
                f'variable rests where k1 |s|^α + k2 |s|^β = |d|, i.e. at a tracking offset e = s/λ ≈ {off:.3f} for '
                f'the first step d = {d1:g} with the [A] gains k1 = {ft.get("k1"):g}, k2 = {ft.get("k2"):g} and the '
                f'shared λ = {ft.get("lam"):g}. That is {"outside" if off > eps else "inside"} the band, hence '
                f'our ST2 {_st2_text(res.value(g, s0, "fixed_time_smc", "st2"))} on {s0} against the paper\'s '
                f'{_paper("dual_stage_st2", "fixed_time_smc").text} s')
        if tuned and res.row(tuned, s0, 'fixed_time_smc') is not None:
            ftt = res.params(tuned, 'fixed_time_smc')
            off_t = fixed_time_offset(ftt, d1)
            text += (f'; with the tuned gains (k1 = {ftt.get("k1"):g}, λ = {ftt.get("lam"):g}) the offset is '
                     f'{off_t:.3f} and ST2 {_st2_text(res.value(tuned, s0, "fixed_time_smc", "st2"))}')
        out.append(text + '. The paper\'s Fixed-Time gains are lost; they were evidently stiffer than our [A] '
                   'values.')
    e_eta, e_as = res.value(g, s0, 'etasmc', 'rmse'), res.value(g, s0, 'asmc', 'rmse')
    events = res.value(g, s0, 'etasmc', 'events')
    if is_finite(e_eta) and is_finite(e_as):
        dur = res.scenarios.get(s0, {}).get('resolved', {})
        samples = (round(float(dur.get('duration', 0)) / float(dur.get('dt', 1)))
                   if dur.get('duration') and dur.get('dt') else None)
        ev = (f'updates its command at {events:.0f} of {samples} samples ({100 * events / samples:.1f} %) and '
              'holds it in between' if is_finite(events) and samples else 'holds its command between events')
        out.append(f'**ETASMC = ASMC in the paper.** The paper reports identical RMSE, ST2 and energy for the two; '
                   f'ours differ (RMSE {e_eta:.5f} vs {e_as:.5f} on {s0}; our ETASMC {ev}). Our ETASMC with '
                   'trigger threshold δ_s = 0 reproduces ASMC exactly (unit-tested), so the paper\'s code most '
                   'likely fired at every sample or shared one law between the two.')
    out.append(_perturbation(res, mapping, g, tuned))
    e_ff = [res.value(g, s0, c, 'energy_u2') for c in ('etasmc', 'asmc')]
    if all(is_finite(v) for v in e_ff):
        out.append(f'**ETASMC/ASMC energy.** The paper\'s {_paper("perturbation_energy", "etasmc").text} is below '
                   f'the ≈{number_text(leader_energy(res, s0), ".1f")} that merely following x_0 = '
                   f'{sine(ref.get("amplitude"), ref.get("omega"))} needs with our plant; ours is '
                   f'{e_ff[0]:.2f}/{e_ff[1]:.2f} on {s0}. Combined with '
                   f'their poor RMSE ({_paper("perturbation_rmse", "etasmc").text}) this suggests the paper\'s '
                   'ETASMC/ASMC ran without the model feedforward (spec 4.1 note; `feedforward: false` in our '
                   'implementation) or on a smaller reference; ours keep the feedforward that every model-based '
                   'baseline shares.')
    energies = {c: res.value(g, s0, c, 'energy_u2') for c in ran}
    if is_finite(energies.get('smc')):
        rank = 1 + sum(1 for v in energies.values() if is_finite(v) and v > energies['smc'])
        dt = res.scenario_value(s0, 'dt')
        rate = f'{1e-3 / float(dt):g} kHz' if is_finite(dt) and dt > 0 else 'every sample'
        out.append(f'**SMC energy.** Ours is {"the highest" if rank == 1 else f"number {rank}"} of {len(energies)} '
                   f'on {s0} ({energies["smc"]:.2f}), as in the paper ({_paper("perturbation_energy", "smc").text}, '
                   f'the highest it reports): the sign switching at {rate} chatters with amplitude K = {smc_k}, '
                   'adding up to K² T to ∫u²dt.')
    out += _continuous(res, mapping, g, smc_k)
    s3 = mapping.get('nonideal')
    e3 = {c: res.value(g, s3, c, 'energy_u2') for c in ctrls if s3 and res.row(g, s3, c) is not None}
    if e3 and all(is_finite(v) for v in e3.values()):
        hi_c = max(e3, key=e3.get)
        lo_c = min(e3, key=e3.get)
        out.append(f'**Non-idealities ({s3}, no paper number).** The energy there ranges from {e3[lo_c]:.1f} '
                   f'({label(lo_c)}) to {e3[hi_c]:.1f} ({label(hi_c)}), mean over followers and draws; the paper '
                   'reports no numbers for this test.')
    if tuned:
        tuning = res.result.info.get('tuning') or {}
        draws = res.result.info.get('draws') or {}
        train, start = tuning.get('train_draws'), tuning.get('train_seed')
        if isinstance(train, int) and isinstance(start, int) and draws.get('count'):
            held_out = start >= int(draws['count'])
            out.append(f'**Tuned gains.** The `{tuned}` gains were chosen on {tuning.get("scenario")} draws '
                       f'{start}-{start + train - 1} (section 3); the tables show draws 0-{int(draws["count"]) - 1}'
                       + (', so every tuned figure, on that scenario too, is on draws the tuner never saw.'
                          if held_out else ', which overlap the training draws: their figures on that scenario '
                          'measure the search, not a finding.'))
        else:
            out.append(f'**Tuned gains.** The `{tuned}` gains were chosen on {s0} itself (the tuning objective, '
                       'section 3), so their columns on that scenario measure the search, not a finding; only the '
                       'other scenarios test them on runs they were not chosen on.')
    return out


def _perturbation(res: ResultsView, mapping: Mapping[str, Any], g: str, tuned: str | None) -> str:
    """The paragraph on the parameter-perturbation table (always present)."""
    pert = mapping.get('perturbation') or {}
    cases = [v for v in pert.values() if res.row(g, v, 'ftsmc') is not None]
    rmse = _paper('perturbation_rmse', 'ftsmc')
    dual = _paper('dual_stage_rmse', 'ftsmc')
    ends = rmse.range or (rmse.value, rmse.value)
    text = (f'**Parameter-perturbation table.** The paper\'s FTSMC RMSE there (≈{rmse.value:.3f}) is '
            f'{_times(rmse.value / dual.value)} its dual-stage RMSE ({dual.value:.3f}) while its energy '
            f'(≈{_paper("perturbation_energy", "ftsmc").value:.1f}) is below the continuous-disturbance energy '
            f'({_paper("continuous_energy", "ftsmc").text}), and the continuous test\'s FTSMC RMSE '
            f'({_paper("continuous_rmse", "ftsmc").text}) is again ≈{rmse.value:.2f}. Tables 3 (continuous '
            'part), 4 and 5 were therefore probably produced with another setup (e.g. another error signal, '
            'follower, reference or non-idealities) that the text does not describe (spec 6.2, '
            'inconsistency 1). Our perturbation cases reuse S0, so our values stay at S0 levels; only the spread '
            f'across the cases is comparable: the paper\'s FTSMC RMSE changes by {100 * spread(list(ends)):.2f} % '
            'across its cases')
    if cases:
        sp = spread([res.value(g, v, 'ftsmc', 'rmse') for v in cases])
        text += f', ours by {100 * sp:.0f} % (spec gains)'
        if tuned and all(res.row(tuned, v, 'ftsmc') is not None for v in cases):
            text += f' and {100 * spread([res.value(tuned, v, "ftsmc", "rmse") for v in cases]):.1f} % (tuned)'
        most = min((c for c in PAPER_CONTROLLERS if all(res.row(g, v, c) is not None for v in cases)),
                   key=lambda c: spread([res.value(g, v, c, 'rmse') for v in cases]), default=None)
        if most:
            text += (f'; the least sensitive of ours with spec gains is {label(most)} '
                     f'({100 * spread([res.value(g, v, most, "rmse") for v in cases]):.0f} %)')
    return text + '.'


def _continuous(res: ResultsView, mapping: Mapping[str, Any], g: str, smc_k: str) -> list[str]:
    """The paragraph on the continuous-disturbance energies (empty without every energy)."""
    s1 = mapping.get('continuous')
    e1 = {c: res.value(g, s1, c, 'energy_u2') for c in PAPER_CONTROLLERS if s1 and res.row(g, s1, c) is not None}
    if not e1 or not all(is_finite(v) for v in e1.values()):
        return []
    d = res.scenario_value(s1, 'disturbance') or {}
    amplitude = _scalar(d.get('amplitude'))
    window = math.nan
    if is_finite(res.scenario_value(s1, 'duration')) and is_finite(d.get('start', 0.0)):
        window = max(0.0, float(res.scenario_value(s1, 'duration')) - float(d.get('start', 0.0)))
    # mean square of a sine, A² / 2, over the window the disturbance acts
    d_energy = amplitude ** 2 / 2.0 * window if is_finite(amplitude) else math.nan
    ft, fx = _paper('continuous_energy', 'ftsmc'), _paper('continuous_energy', 'fixed_time_smc')
    four = {c: e1[c] for c in ('ftsmc', 'pid', 'fixed_time_smc', 'dobc') if c in e1}
    text = (f'**Continuous disturbance.** Our energies ({", ".join(f"{label(c)} {v:.1f}" for c, v in four.items())}) '
            f'are of the paper\'s size ({_paper_range("continuous_energy", ".0f")}), which supports E = ∫u²dt with '
            f'our d = {sine(d.get("amplitude"), d.get("omega"))}; they are dominated by cancelling the disturbance '
            f'itself (∫d²dt ≈ {number_text(d_energy, ".0f")} over {number_text(window)} s), so they differ by '
            f'only {100 * spread(list(four.values())):.0f} %, while the paper\'s Fixed-Time needs '
            f'{100 * (fx.value / ft.value - 1):.0f} % more than its FTSMC ({fx.text} vs {ft.text}); the paper\'s '
            'disturbance and Fixed-Time gains are both lost.')
    r_smc = res.value(g, s1, 'smc', 'rmse')
    if is_finite(r_smc):
        text += (f' SMC cannot follow there (RMSE {r_smc:.3f}): the amplitude {number_text(amplitude)} exceeds its '
                 f'switching gain {smc_k}, the same limit as on the doubled steps.')
    return [text]
