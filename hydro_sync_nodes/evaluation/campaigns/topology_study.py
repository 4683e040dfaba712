"""The topology study: every position-stage law on chains, rings, stars and a random graph, checked for
tracking and smoothness.

Grid (:func:`study_cases`): topology ``chain | ring | star`` x ``n in (3, 5, 10, 20)`` and a random
connected graph of 10 (:func:`random_graph`) x pinning ``first | all | hub`` x every position-stage
controller of the paper x disturbance ``steps | continuous`` x non-idealities ``none | S3`` (S3's
saturation, rate limit, noise and delay). Each run is 12 s of S0's plant and leader (``x_0 = sin t``);
the followers start spread over ``0.1 cos(2 pi i / n)``; nothing disturbs them before
``t_d = 4 s``, so ST1 measures the initial convergence; from 4 s on, steps of +-0.8 alternate every
second, or ``2 sin 2t`` acts. Each run is judged by :mod:`hydro_sync_nodes.evaluation.scoring.smoothness`
and by the tracking rule (:func:`apply_tracking_rule`): every follower's recovery RMSE (from t_d)
within 2x the worst follower's of the same graph, law and conditions with every follower pinned.
The leader estimators run where a follower is unpinned (``estimator: auto``); ``estimator: off``
cases are the same runs without them (the report's "before"). Runs that share their structure run
as one batch.
"""
from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...core.controllers import CONTROLLERS, default_controllers
from ...engine.batch import batch_key, simulate_batch
from ...engine.scenario import Scenario, scenario_from_dict
from ...engine.yamlio import load_yaml_file
from ..scoring.smoothness import LIMITS, smoothness
from ..tables.cells import md_table

__all__ = ['study_controllers', 'StudyCase', 'apply_tracking_rule', 'before_after', 'case_scenario', 'pass_shares',
           'random_graph', 'render', 'run_study', 'study_cases', 'study_scenarios', 'write']

STUDY_BASE = Path(__file__).resolve().parent / 'topology_study.yaml'
"""The study's base scenario (S0 and the non-idealities of S3), shipped with the package."""


def study_controllers() -> tuple[str, ...]:
    """The laws the study runs by default: every one compared by default that applies to its position-stage plant."""
    return tuple(c for c in default_controllers() if 'position' in CONTROLLERS[c].stages)

TOPOLOGIES = ('chain', 'ring', 'star', 'random')
SIZES = (3, 5, 10, 20)
RANDOM_SIZE = 10
"""The random graph's size: it enters the grid once, at this size."""
TRACKING_LIMIT = 2.0
"""Largest recovery RMSE of any follower over the worst follower's with every follower pinned."""
PINNINGS = ('first', 'all', 'hub')
DISTURBANCES = ('steps', 'continuous')
NONIDEAL = ('none', 'S3')
T_D = 4.0
DURATION = 12.0


@dataclass(frozen=True)
class StudyCase:
    topology: str
    n: int
    pinning: str
    controller: str
    disturbance: str
    nonideal: str
    estimator: str = 'auto'

    @property
    def name(self) -> str:
        return (f'{self.topology}{self.n}-{self.pinning}-{self.controller}-{self.disturbance}'
                f'{"-S3" if self.nonideal == "S3" else ""}{"-noest" if self.estimator == "off" else ""}')

    @property
    def graph(self) -> tuple[str, int]:
        return self.topology, self.n

    def all_pinned(self) -> 'StudyCase':
        """The same case with every follower pinned (the tracking rule's reference)."""
        return dataclasses.replace(self, pinning='all', estimator='auto')


def random_graph(n: int = RANDOM_SIZE, prob: float = 0.3, seed: int = 7) -> np.ndarray:
    """A connected undirected unit-weight graph: each edge with probability ``prob`` (seeded), then
    components joined by one random edge each."""
    rng = np.random.default_rng(seed)
    a = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            if rng.random() < prob:
                a[i, j] = a[j, i] = 1.0
    while True:
        seen, stack = {0}, [0]
        while stack:
            i = stack.pop()
            for j in np.flatnonzero(a[i]):
                if int(j) not in seen:
                    seen.add(int(j))
                    stack.append(int(j))
        if len(seen) == n:
            return a
        i, j = int(rng.choice(sorted(seen))), int(rng.choice([k for k in range(n) if k not in seen]))
        a[i, j] = a[j, i] = 1.0


def _topology(case: StudyCase) -> dict[str, Any]:
    if case.topology != 'random':
        return {'preset': case.topology, 'n': case.n, 'pinned': case.pinning}
    a = random_graph(case.n)
    b = np.zeros(case.n)
    if case.pinning == 'all':
        b[:] = 1.0
    else:
        b[0 if case.pinning == 'first' else int(np.argmax((a > 0).sum(axis=1)))] = 1.0
    return {'adjacency': a.tolist(), 'pinning': b.tolist()}


def _disturbance(kind: str) -> dict[str, Any]:
    if kind == 'steps':
        times = [T_D + k for k in range(int(DURATION - T_D))]
        return {'kind': 'steps', 'times': times, 'levels': [0.0] + [0.8 * (-1) ** k for k in range(len(times))]}
    return {'kind': 'sinusoid', 'amplitude': [2.0], 'omega': 2.0, 'start': T_D}


def case_scenario(case: StudyCase, duration: float = DURATION, seed: int = 1) -> Scenario:
    """The scenario of one study case (``duration`` shortens it, the disturbance times stay)."""
    base = load_yaml_file(STUDY_BASE)
    d = copy.deepcopy(base['scenario'])
    n = case.n
    d.update(name=case.name, description='topology study', duration=duration, seed=seed,
             topology=_topology(case), leader_estimator={'mode': case.estimator},
             disturbance=_disturbance(case.disturbance), controller={'name': case.controller},
             metrics={'follower': 1, 'eps': 0.025, 't_w': 1.0, 't_d': T_D, 'st2_all': False})
    d['plant']['initial_positions'] = [round(0.1 * math.cos(2.0 * math.pi * i / n), 6) for i in range(n)]
    d['plant']['initial_velocities'] = [0.0] * n
    d['plant'].pop('heterogeneity', None)
    if case.nonideal == 'S3':
        d['nonideal'] = copy.deepcopy(base['nonideal_s3'])
    return scenario_from_dict(d, case.name)


def study_cases(topologies: Iterable[str] = TOPOLOGIES, sizes: Iterable[int] = SIZES,
                pinnings: Iterable[str] = PINNINGS, controllers: Iterable[str] | None = None,
                disturbances: Iterable[str] = DISTURBANCES, nonideal: Iterable[str] = NONIDEAL,
                before: bool = False) -> list[StudyCase]:
    """The grid; the random graph enters at :data:`RANDOM_SIZE` only. ``before`` adds every partially
    pinned case with step disturbances and no non-idealities once more without leader estimators."""
    sizes = tuple(sizes)
    controllers = study_controllers() if controllers is None else tuple(controllers)
    cases = [StudyCase(t, n, *rest) for t in topologies
             for n in ((RANDOM_SIZE,) if t == 'random' else sizes)
             for rest in itertools.product(pinnings, controllers, disturbances, nonideal)]
    if before:
        cases += [dataclasses.replace(c, estimator='off') for c in cases
                  if c.pinning != 'all' and c.disturbance == 'steps' and c.nonideal == 'none']
    return cases


def study_scenarios(cases: Sequence[StudyCase], duration: float = DURATION) -> list[tuple[StudyCase, Scenario]]:
    return [(c, case_scenario(c, duration)) for c in cases]


def _run_batch(items: list[tuple[StudyCase, Scenario]]) -> list[dict[str, Any]]:
    logs = simulate_batch([sc for _, sc in items])
    rows = []
    for (case, sc), log in zip(items, logs):
        m = sc.metrics
        check = smoothness(log, sc.topology.pinning, m.eps, m.t_w, m.t_d)
        s0 = int(np.searchsorted(log.t, m.t_d - 1e-9))
        ref = log.reference_position[s0:]
        recovery = [float(np.sqrt(np.mean((f.true_position[s0:] - ref) ** 2))) for f in log.followers]
        rows.append({
            **case.__dict__, 'name': case.name, 'status': log.metadata['status'], 'passed': check.passed,
            'failures': list(check.failures),
            'tv_per_s': [f.tv for f in check.followers], 'tv_ratio': [f.tv_ratio for f in check.followers],
            'envelope_ratio': [f.envelope_ratio for f in check.followers],
            'energy': [f.energy for f in check.followers], 'st1': [f.st1 for f in check.followers],
            'recovery_rmse': recovery,
        })
    return rows


def run_study(cases: Sequence[StudyCase], duration: float = DURATION, jobs: int | None = None) -> list[dict[str, Any]]:
    """Run every case (batched by structure, ``jobs`` processes) and return one row per case, in order."""
    items = study_scenarios(cases, duration)
    groups: dict[str, list[tuple[StudyCase, Scenario]]] = {}
    for item in items:
        groups.setdefault(batch_key(item[1]), []).append(item)
    order = {c.name: i for i, c in enumerate(cases)}
    jobs = jobs or os.cpu_count() or 1
    rows: list[dict[str, Any]] = []
    batches = sorted(groups.values(), key=lambda g: -g[0][1].n_followers * len(g))
    if jobs == 1:
        for g in batches:
            rows += _run_batch(g)
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for out in pool.map(_run_batch, batches):
                rows += out
    return apply_tracking_rule(sorted(rows, key=lambda r: order[r['name']]))


def apply_tracking_rule(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Add ``tracking_ratio`` to every row (its worst follower's recovery RMSE over the worst of the same
    case with every follower pinned) and fail the rule where it exceeds :data:`TRACKING_LIMIT` (or is not
    finite). A row without its all-pinned case in ``rows`` gets NaN and no verdict."""
    by_name = {r['name']: r for r in rows}
    for r in rows:
        case = StudyCase(**{k: r[k] for k in StudyCase.__dataclass_fields__})
        ref = by_name.get(case.all_pinned().name)
        if ref is None:
            r['tracking_ratio'] = math.nan
            continue
        worst_pinned = max(ref['recovery_rmse'])
        worst = max(r['recovery_rmse'])
        ratio = worst / worst_pinned if worst_pinned > 0.0 else (1.0 if worst == 0.0 else math.inf)
        r['tracking_ratio'] = ratio if math.isfinite(ratio) or ratio == math.inf else math.inf
        if not ratio <= TRACKING_LIMIT:
            r['failures'] = list(r['failures']) + [f'tracking: worst recovery RMSE {ratio:.3g}x the all-pinned worst']
            r['passed'] = False
    return rows


def _fmt(v: float, spec: str = '.2f') -> str:
    return 'NaN' if v != v else ('inf' if v == math.inf else format(v, spec))


SMOOTHNESS_RULES = ('not finite', 'tv_ratio', 'envelope_ratio')


def _failed(r: dict[str, Any], rules: Sequence[str]) -> bool:
    return any(f.startswith(rule) for f in r['failures'] for rule in rules)


def pass_shares(rows: Sequence[dict[str, Any]]) -> list[list[Any]]:
    """Per controller, over the partially pinned runs with leader estimators: the share passing every
    rule, and the share passing the tracking and smoothness rules (ST1 aside)."""
    out = []
    for ctrl in _controllers(rows):
        sel = [r for r in rows if r['controller'] == ctrl and r['pinning'] != 'all' and r['estimator'] != 'off']
        if not sel:
            continue
        every = sum(r['passed'] for r in sel)
        tracked = sum(not _failed(r, SMOOTHNESS_RULES + ('tracking',)) for r in sel)
        out.append([ctrl, len(sel), every, f'{100.0 * every / len(sel):.1f} %', tracked,
                    f'{100.0 * tracked / len(sel):.1f} %'])
    return out


def _controllers(rows: Sequence[dict[str, Any]]) -> list[str]:
    order = list(CONTROLLERS)
    return sorted({r['controller'] for r in rows}, key=lambda c: order.index(c) if c in order else len(order))


def before_after(rows: Sequence[dict[str, Any]], disturbance: str = 'steps', nonideal: str = 'none') -> list[list[Any]]:
    """Per partially pinned graph and law: recovery RMSE of the worst follower and the mean over the
    followers without leader estimators (before) and with them (after), and the worst with every
    follower pinned."""
    by_name = {r['name']: r for r in rows}
    table = []
    for r in rows:
        if r['estimator'] == 'off' or r['pinning'] == 'all' or r['disturbance'] != disturbance \
                or r['nonideal'] != nonideal:
            continue
        case = StudyCase(**{k: r[k] for k in StudyCase.__dataclass_fields__})
        before = by_name.get(dataclasses.replace(case, estimator='off').name)
        pinned = by_name.get(case.all_pinned().name)
        if before is None or pinned is None:
            continue
        table.append([f'{r["topology"]}{r["n"]}-{r["pinning"]}', r['controller'],
                      _fmt(max(before['recovery_rmse']), '.4f'), _fmt(float(np.mean(before['recovery_rmse'])), '.4f'),
                      _fmt(max(r['recovery_rmse']), '.4f'), _fmt(float(np.mean(r['recovery_rmse'])), '.4f'),
                      _fmt(max(pinned['recovery_rmse']), '.4f'), _fmt(r['tracking_ratio'])])
    return table


def render(rows: Sequence[dict[str, Any]], *, wall_s: float | None = None, command: str = '') -> str:
    """The study's Markdown report: the rule counts, the pass shares, before/after, then one line per case."""
    after = [r for r in rows if r['estimator'] != 'off']
    before = [r for r in rows if r['estimator'] == 'off']
    n_pass = sum(r['passed'] for r in after)
    lines = ['# Topology study: the distributed laws on chains, rings, stars and a random graph', '',
             f'Generated by `{command or "make study"}`' + (f' in {wall_s:.0f} s' if wall_s else '') + '; '
             'do not edit by hand. What is run and how each run is judged: '
             '`hydro_sync_nodes/evaluation/campaigns/topology_study.py` and `smoothness.py`.', '',
             f'Rules per run: finite; no follower\'s TV(u) above {LIMITS["tv_ratio"]:g}x the pinned followers\' '
             f'mean; the envelope of |u| in the last quarter at most {LIMITS["envelope_ratio"]:g}x the second '
             'quarter\'s; every follower settles before t_d (ST1 finite, eps = 0.025, T_w = 1 s, t_d = 4 s); '
             f'tracking: every follower\'s recovery RMSE (from t_d) within {TRACKING_LIMIT:g}x the worst '
             'follower\'s on the same graph with every follower pinned (same law, gains, disturbance and '
             'non-idealities). Followers the leader does not reach track their leader estimates '
             '(`docs/conventions.md`, "Leader estimation").', '',
             f'**{n_pass} of {len(after)} runs pass every rule.**'
             + (f' Without leader estimators {sum(r["passed"] for r in before)} of {len(before)} partially '
                'pinned runs do.' if before else ''), '']
    lines += ['## Partially pinned graphs, by law', '',
              'Runs pinned at one follower or at the hub, with leader estimators: passing every rule, and '
              'passing the tracking and smoothness rules (ST1 aside).', '']
    lines += md_table(['controller', 'runs', 'every rule', 'share', 'tracking and smoothness', 'share'],
                      pass_shares(rows))
    rules = ('not finite', 'tv_ratio', 'envelope_ratio', 'ST1 NaN', 'tracking')
    lines += ['', '## Failed rules by controller, non-idealities and leader estimation', '']
    table = []
    for est, sel_rows in (('on', after), ('off', before)):
        for ctrl in _controllers(sel_rows):
            for ni in NONIDEAL:
                sel = [r for r in sel_rows if r['controller'] == ctrl and r['nonideal'] == ni]
                if not sel:
                    continue
                counts = [sum(_failed(r, (rule,)) for r in sel) for rule in rules]
                table.append([ctrl, ni, est, len(sel), sum(r['passed'] for r in sel), *counts,
                              _fmt(max(max(r['tv_ratio']) for r in sel)),
                              _fmt(max(max(r['envelope_ratio']) for r in sel)),
                              _fmt(max(r.get('tracking_ratio', math.nan) for r in sel))])
    lines += md_table(['controller', 'non-ideal', 'estimators', 'runs', 'pass', 'not finite', 'TV ratio > 3',
                       'envelope > 1.5', 'ST1 NaN', f'tracking > {TRACKING_LIMIT:g}x', 'worst TV ratio',
                       'worst envelope', 'worst tracking'], table)
    ba = before_after(rows)
    if ba:
        lines += ['', '## Before and after: recovery RMSE without and with leader estimators', '',
                  'Step disturbances, no non-idealities. Worst follower and mean over the followers, from t_d; '
                  '"all pinned": the worst follower of the same graph with every follower pinned; ratio: after '
                  'over all pinned.', '']
        lines += md_table(['graph', 'controller', 'worst before', 'mean before', 'worst after', 'mean after',
                           'all pinned', 'ratio'], ba)
    lines += ['', '## Every run', '',
              'Worst follower of each run: TV ratio, envelope ratio, largest ST1 [s] (NaN: a follower never '
              'settled), tracking ratio, mean energy over the followers.', '']
    table = []
    for r in rows:
        st1 = r['st1']
        table.append([r['name'], 'pass' if r['passed'] else 'FAIL', _fmt(max(r['tv_ratio'])),
                      _fmt(max(r['envelope_ratio'])), 'NaN' if any(v != v for v in st1) else _fmt(max(st1)),
                      _fmt(r.get('tracking_ratio', math.nan)), _fmt(float(np.mean(r['energy'])), '.1f'),
                      '; '.join(r['failures'])])
    lines += md_table(['run', 'result', 'TV ratio', 'envelope', 'ST1 max', 'tracking', 'energy', 'failed rules'], table)
    return '\n'.join(lines) + '\n'


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write(rows: Sequence[dict[str, Any]], json_path: Path, doc_path: Path, **render_args: Any) -> None:
    """The rows as JSON (NaN and inf as null) and the Markdown report."""
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(_json_safe(list(rows)), indent=1) + '\n')
    doc_path.write_text(render(rows, **render_args))
