"""The topology study: every position-stage law on chains, rings and stars, checked for smoothness.

Grid (:func:`study_scenarios`): topology ``chain | ring | star`` x ``n in (3, 5, 10)`` x pinning
``first | all | hub`` x every position-stage controller of the paper x disturbance ``steps |
continuous`` x non-idealities ``none | S3`` (S3's saturation, rate limit, noise and delay). Each
run is 12 s of S0's plant and leader (``x_0 = sin t``); the followers start spread over
``0.1 cos(2 pi i / n)``; nothing disturbs them before ``t_d = 4 s``, so ST1 measures the initial
convergence; from 4 s on, steps of +-0.8 alternate every second, or ``2 sin 2t`` acts. Each run
is judged by :mod:`hydro_sync_nodes.evaluation.smoothness`. Runs that share their structure
run as one batch.
"""
from __future__ import annotations

import copy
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

from ..engine.batch import batch_key, simulate_batch
from ..engine.scenario import Scenario, _load_with_bases, scenario_from_dict
from .cells import md_table
from .smoothness import LIMITS, smoothness

__all__ = ['CONTROLLERS', 'StudyCase', 'case_scenario', 'render', 'run_study', 'study_cases', 'study_scenarios', 'write']

REPO = Path(__file__).resolve().parents[2]
CONTROLLERS = ('ftsmc', 'smc', 'etasmc', 'pid', 'fixed_time_smc', 'dobc', 'asmc')
TOPOLOGIES = ('chain', 'ring', 'star')
SIZES = (3, 5, 10)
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

    @property
    def name(self) -> str:
        return (f'{self.topology}{self.n}-{self.pinning}-{self.controller}-{self.disturbance}'
                f'{"-S3" if self.nonideal == "S3" else ""}')


def _disturbance(kind: str) -> dict[str, Any]:
    if kind == 'steps':
        times = [T_D + k for k in range(int(DURATION - T_D))]
        return {'kind': 'steps', 'times': times, 'levels': [0.0] + [0.8 * (-1) ** k for k in range(len(times))]}
    return {'kind': 'sinusoid', 'amplitude': [2.0], 'omega': 2.0, 'start': T_D}


def case_scenario(case: StudyCase, duration: float = DURATION, seed: int = 1) -> Scenario:
    """The scenario of one study case (``duration`` shortens it, the disturbance times stay)."""
    scenarios = REPO / 'config' / 'scenarios'
    d = copy.deepcopy(_load_with_bases(scenarios / 's0_step_disturbances.yaml'))
    n = case.n
    d.update(name=case.name, description='topology study', duration=duration, seed=seed,
             topology={'preset': case.topology, 'n': n, 'pinned': case.pinning},
             disturbance=_disturbance(case.disturbance), controller={'name': case.controller},
             metrics={'follower': 1, 'eps': 0.025, 't_w': 1.0, 't_d': T_D, 'st2_all': False})
    d['plant']['initial_positions'] = [round(0.1 * math.cos(2.0 * math.pi * i / n), 6) for i in range(n)]
    d['plant']['initial_velocities'] = [0.0] * n
    d['plant'].pop('heterogeneity', None)
    if case.nonideal == 'S3':
        d['nonideal'] = copy.deepcopy(_load_with_bases(scenarios / 's3_nonideal.yaml')['nonideal'])
    return scenario_from_dict(d, case.name)


def study_cases(topologies: Iterable[str] = TOPOLOGIES, sizes: Iterable[int] = SIZES,
                pinnings: Iterable[str] = PINNINGS, controllers: Iterable[str] = CONTROLLERS,
                disturbances: Iterable[str] = DISTURBANCES, nonideal: Iterable[str] = NONIDEAL) -> list[StudyCase]:
    return [StudyCase(*c) for c in itertools.product(topologies, sizes, pinnings, controllers, disturbances, nonideal)]


def study_scenarios(cases: Sequence[StudyCase], duration: float = DURATION) -> list[tuple[StudyCase, Scenario]]:
    return [(c, case_scenario(c, duration)) for c in cases]


def _run_batch(items: list[tuple[StudyCase, Scenario]]) -> list[dict[str, Any]]:
    logs = simulate_batch([sc for _, sc in items])
    rows = []
    for (case, sc), log in zip(items, logs):
        m = sc.metrics
        check = smoothness(log, sc.topology.pinning, m.eps, m.t_w, m.t_d)
        rows.append({
            **case.__dict__, 'name': case.name, 'status': log.metadata['status'], 'passed': check.passed,
            'failures': list(check.failures),
            'tv_per_s': [f.tv for f in check.followers], 'tv_ratio': [f.tv_ratio for f in check.followers],
            'envelope_ratio': [f.envelope_ratio for f in check.followers],
            'energy': [f.energy for f in check.followers], 'st1': [f.st1 for f in check.followers],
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
    return sorted(rows, key=lambda r: order[r['name']])


def _fmt(v: float, spec: str = '.2f') -> str:
    return 'NaN' if v != v else ('inf' if v == math.inf else format(v, spec))


def render(rows: Sequence[dict[str, Any]], *, wall_s: float | None = None, command: str = '') -> str:
    """The study's Markdown report: the rule counts, then one line per case."""
    n_pass = sum(r['passed'] for r in rows)
    lines = ['# Topology study: the distributed laws on chains, rings and stars', '',
             f'Generated by `{command or "make study"}`' + (f' in {wall_s:.0f} s' if wall_s else '') + '; '
             'do not edit by hand. What is run and how each run is judged: '
             '`hydro_sync_nodes/evaluation/topology_study.py` and `smoothness.py`.', '',
             f'Rules per run: finite; no follower\'s TV(u) above {LIMITS["tv_ratio"]:g}x the pinned followers\' '
             f'mean; the envelope of |u| in the last quarter at most {LIMITS["envelope_ratio"]:g}x the second '
             'quarter\'s; every follower settles before t_d (ST1 finite, eps = 0.025, T_w = 1 s, t_d = 4 s).', '',
             f'**{n_pass} of {len(rows)} runs pass every rule.**', '']
    rules = ('not finite', 'tv_ratio', 'envelope_ratio', 'ST1 NaN')
    lines += ['## Failed rules by controller and non-idealities', '']
    table = []
    for ctrl in sorted({r['controller'] for r in rows}, key=lambda c: CONTROLLERS.index(c) if c in CONTROLLERS else 99):
        for ni in NONIDEAL:
            sel = [r for r in rows if r['controller'] == ctrl and r['nonideal'] == ni]
            if not sel:
                continue
            counts = [sum(any(f.startswith(rule) for f in r['failures']) for r in sel) for rule in rules]
            table.append([ctrl, ni, len(sel), sum(r['passed'] for r in sel), *counts,
                          _fmt(max(max(r['tv_ratio']) for r in sel)), _fmt(max(max(r['envelope_ratio']) for r in sel))])
    lines += md_table(['controller', 'non-ideal', 'runs', 'pass', 'not finite', 'TV ratio > 3', 'envelope > 1.5',
                       'ST1 NaN', 'worst TV ratio', 'worst envelope'], table)
    lines += ['', '## Every run', '',
              'Worst follower of each run: TV ratio, envelope ratio, largest ST1 [s] (NaN: a follower never '
              'settled), mean energy over the followers.', '']
    table = []
    for r in rows:
        st1 = r['st1']
        table.append([r['name'], 'pass' if r['passed'] else 'FAIL', _fmt(max(r['tv_ratio'])),
                      _fmt(max(r['envelope_ratio'])), 'NaN' if any(v != v for v in st1) else _fmt(max(st1)),
                      _fmt(float(np.mean(r['energy'])), '.1f'), '; '.join(r['failures'])])
    lines += md_table(['run', 'result', 'TV ratio', 'envelope', 'ST1 max', 'energy', 'failed rules'], table)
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
