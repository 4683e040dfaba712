"""Studies (``hydrosync study CONFIG --out DIR``): Monte Carlo or factorial sweeps declared in YAML.

A study file (top-level ``study:``) names one base scenario and the ranges to sweep::

    study:
      name: example
      scenario: ../scenarios/s0_step_disturbances.yaml   # relative to the study file
      duration: 2.0                  # optional override [s]
      design: monte_carlo            # or factorial
      samples: 8                     # monte_carlo: points drawn
      seed: 0                        # monte_carlo: point k is drawn from the stream (seed, k)
      controllers: [ftsmc, pid]
      gains: spec                    # or a directory of gain files (relative to the study file)
      topologies: [../topologies/all_to_all_3.yaml, {preset: chain, n: 3, pinned: first}]
      factors:                       # monte_carlo: [low, high] (uniform); factorial: a list of levels
        initial_offset: [-0.2, 0.2]  # added to every follower's initial position
        disturbance_scale: [0.5, 1.5]  # factor on every disturbance level or amplitude
        mass: [0.8, 1.25]            # factor on the true plant's mass (the controller's model stays)
        damping: [0.7, 1.3]          # factor on the true plant's damping
        seed: [0, 1, 2]              # factorial only: noise seeds

Points: ``factorial`` runs the Cartesian product of the levels; ``monte_carlo`` draws ``samples``
points, point ``k`` from the random stream ``(seed, k)`` with noise seed ``k``. Every point runs
with every topology and every controller (the *arms*), so the arms are compared on the same points.

Outputs in ``DIR``: ``results.csv`` (one row per run: point, factor values, arm, metrics, status),
``summary.csv`` (per arm and metric: runs, finite values, mean and its bootstrap 95 % interval,
:func:`~.summary.bootstrap_ci`), ``study.json`` (what ran, where, how long), figures
(``arms.png``: each metric per arm; ``factors.png``: RMSE against every numeric factor) and, unless
``bags`` is off, one bag per run under ``DIR/bags/``. The runs go through :func:`~.runs.run_tasks`:
batch mode and either executor.
"""
from __future__ import annotations

import copy
import itertools
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ...core.controllers import CONTROLLERS
from ...core.errors import ConfigError, did_you_mean, reject_unknown_keys
from ...core.metrics.table import names_in
from ...engine.scenario import load_scenario, load_topology, scenario_from_dict
from ...engine.yamlio import load_yaml_file
from ..tables.cells import csv_table, is_finite
from ..tables.rows import Row, metric_fields
from ..tables.summary import bootstrap_ci
from .config import SPEC_GAINS, display_path, gain_set_from_dir, parse_controllers
from .executors import Executor, ProcessExecutor
from .runs import ProgressFn, RunTask, clear_output, run_tasks, task_from_data, tasks_alone_note

__all__ = ['DESIGNS', 'FACTORS', 'SUMMARY_METRICS', 'StudyConfig', 'StudyPoint', 'load_study', 'plan_study',
           'run_study', 'summarize_study']

DESIGNS = ('monte_carlo', 'factorial')
#: Numeric factors a study may sweep.
FACTORS = ('initial_offset', 'disturbance_scale', 'mass', 'damping', 'seed')
#: The built-in metrics of ``summary.csv`` and the figures (the metric table's ``study`` view; a metric of
#: another package joins with that view).
SUMMARY_METRICS = names_in('study', builtin=True)


@dataclass(frozen=True)
class StudyPoint:
    """One point of a study: its number, factor values and noise seed."""

    index: int
    factors: Mapping[str, float]
    seed: int


@dataclass(frozen=True)
class StudyConfig:
    """A validated study file (module docstring).

    Attributes:
        name, description, source: labels and the file it came from.
        base: the resolved base scenario (plain data).
        design: ``'monte_carlo'`` or ``'factorial'``.
        points: every point, in order.
        controllers: controllers run at every point.
        gains: gain set name and controller -> parameter overrides.
        topologies: label -> topology as plain data (``{'adjacency', 'pinning'}``).
        factors: the declared factors and their ranges or levels.
    """

    name: str
    description: str
    source: str
    base: Mapping[str, Any]
    design: str
    points: tuple[StudyPoint, ...]
    controllers: tuple[str, ...]
    gains: tuple[str, Mapping[str, Mapping[str, Any]]]
    topologies: Mapping[str, Mapping[str, Any]]
    factors: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 0


def _number_list(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                   and math.isfinite(x) for x in v)


def load_study(path: str | Path, *, samples: int | None = None, duration: float | None = None) -> StudyConfig:
    """Read and validate a study file; ``samples`` and ``duration`` override its values.

    Raises:
        ConfigError: one line naming the file, the key and what is wrong.
    """
    path = Path(path)
    doc = load_yaml_file(path)
    if isinstance(doc, Mapping) and 'study' not in doc:  # a misspelt study: is named as such
        reject_unknown_keys({k: v for k, v in doc.items() if did_you_mean(k, ['study'])}, {'study'}, str(path))
    if not isinstance(doc, Mapping) or not isinstance(doc.get('study'), Mapping):
        raise ConfigError(f'{path}: a study file must be a mapping with a top-level study: section')
    reject_unknown_keys(doc, {'study'}, str(path))
    raw = doc['study']
    where = f'{path}: study'
    allowed = {'name', 'description', 'scenario', 'duration', 'design', 'samples', 'seed', 'controllers', 'gains',
               'topologies', 'factors'}
    reject_unknown_keys(raw, allowed, where, f'; expected one of {", ".join(sorted(allowed))}')
    base_dir = path.resolve().parent
    if not isinstance(raw.get('scenario'), str):
        raise ConfigError(f'{where}.scenario: must name the base scenario file')
    scenario = load_scenario(base_dir / raw['scenario'])
    base = scenario.resolved()
    dur = duration if duration is not None else raw.get('duration')
    if dur is not None:
        if isinstance(dur, bool) or not isinstance(dur, (int, float)) or not math.isfinite(dur) or dur <= 0:
            raise ConfigError(f'{where}.duration: must be a number > 0, got {dur!r}')
        base['duration'] = float(dur)
    design = raw.get('design', 'monte_carlo')
    if design not in DESIGNS:
        raise ConfigError(f'{where}.design: must be one of {", ".join(DESIGNS)}, got {design!r}')
    seed = raw.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f'{where}.seed: must be an integer >= 0, got {seed!r}')
    n = samples if samples is not None else raw.get('samples')
    if design == 'monte_carlo':
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ConfigError(f'{where}.samples: a monte_carlo design needs an integer >= 1, got {n!r}')
    elif samples is not None or raw.get('samples') is not None:
        raise ConfigError(f'{where}.samples: only a monte_carlo design draws samples (factorial runs every level)')
    controllers = parse_controllers(raw.get('controllers') or ['ftsmc'], f'{where}.controllers')
    assert controllers is not None
    for c in controllers:
        if scenario.nominal_plant(0).stage not in CONTROLLERS[c].stages:
            raise ConfigError(f'{where}.controllers: {c!r} does not apply to the {scenario.nominal_plant(0).stage!r} '
                              f'plant of {raw["scenario"]}')
    gains_raw = raw.get('gains', SPEC_GAINS)
    if not isinstance(gains_raw, str):
        raise ConfigError(f'{where}.gains: must be spec or a directory of gain files, got {gains_raw!r}')
    if gains_raw == SPEC_GAINS:
        gains: tuple[str, Mapping[str, Mapping[str, Any]]] = (SPEC_GAINS, {})
    else:
        gs = gain_set_from_dir(Path(gains_raw).name, base_dir / gains_raw, controllers)
        if gs.missing:
            raise ConfigError(f'{where}.gains: {gs.source} has no gain file for {", ".join(gs.missing)}')
        gains = (gs.name, gs.params)
    topologies = _topologies(raw.get('topologies'), f'{where}.topologies', base_dir, base, str(path))
    factors = raw.get('factors') or {}
    if not isinstance(factors, Mapping):
        raise ConfigError(f'{where}.factors: must map factor names to ranges or levels')
    reject_unknown_keys(factors, FACTORS, f'{where}.factors', f'; expected one of {", ".join(FACTORS)}')
    for name, v in factors.items():
        w = f'{where}.factors.{name}'
        if design == 'monte_carlo':
            if name == 'seed':
                raise ConfigError(f'{w}: a monte_carlo design gives point k the noise seed k; list seeds only in a '
                                  f'factorial design')
            if not _number_list(v) or len(v) != 2 or v[0] > v[1]:
                raise ConfigError(f'{w}: a monte_carlo factor is a range [low, high], got {v!r}')
        elif not _number_list(v):
            raise ConfigError(f'{w}: a factorial factor is a non-empty list of levels, got {v!r}')
        if name == 'seed' and not all(isinstance(x, int) and x >= 0 for x in v):
            raise ConfigError(f'{w}: seeds must be integers >= 0, got {v!r}')
        if name == 'mass' and min(v) <= 0 or name in ('disturbance_scale', 'damping') and min(v) < 0:
            raise ConfigError(f'{w}: must be {"> 0" if name == "mass" else ">= 0"}, got {v!r}')
    points = _points(design, dict(factors), n, seed, int(base.get('seed', 0)))
    config = StudyConfig(name=str(raw.get('name', path.stem)), description=str(raw.get('description', '')),
                         source=display_path(path), base=base, design=design, points=points,
                         controllers=controllers, gains=gains, topologies=topologies, factors=dict(factors), seed=seed)
    for t_label in topologies:  # the points differ only in numbers; the first one checks the structure
        scenario_from_dict(point_data(config, points[0], t_label), f'{where} (point 0, topology {t_label})')
    return config


def _topologies(raw: Any, where: str, base_dir: Path, base: Mapping[str, Any],
                file: str) -> dict[str, dict[str, Any]]:
    n = len(base['plant']['initial_positions'])
    if raw is None:
        return {'base': dict(base['topology'])}
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f'{where}: must be a list of topology files or {{preset, n, pinned}} mappings')
    out: dict[str, dict[str, Any]] = {}
    for k, item in enumerate(raw):
        if isinstance(item, str):
            topo = load_topology({'file': item}, file, base_dir)
            label = Path(item).stem
        elif isinstance(item, Mapping):
            topo = load_topology({x: y for x, y in item.items() if x != 'name'}, f'{where}[{k}]', base_dir)
            label = str(item.get('name') or f'{item.get("preset", "graph")}{item.get("n", "")}-'
                        f'{item.get("pinned", "all")}')
        else:
            raise ConfigError(f'{where}[{k}]: must be a topology file or a {{preset, n, pinned}} mapping, got {item!r}')
        if topo.n != n:
            raise ConfigError(f'{where}[{k}]: {topo.n} followers, the base scenario has {n}')
        if label in out:
            raise ConfigError(f'{where}[{k}]: a second topology labelled {label!r}')
        out[label] = topo.to_dict()
    return out


def _points(design: str, factors: dict[str, list], samples: int | None, seed: int,
            base_seed: int) -> tuple[StudyPoint, ...]:
    names = sorted(factors)
    if design == 'factorial':
        combos = list(itertools.product(*(factors[n] for n in names))) if names else [()]
        out = []
        for k, combo in enumerate(combos):
            values = {n: float(v) for n, v in zip(names, combo)}
            s = int(values.pop('seed')) if 'seed' in values else base_seed
            out.append(StudyPoint(k, values, s))
        return tuple(out)
    assert samples is not None
    out = []
    for k in range(samples):
        rng = np.random.default_rng((seed, k))
        out.append(StudyPoint(k, {n: round(float(rng.uniform(*factors[n])), 9) for n in names}, k))
    return tuple(out)


def point_data(config: StudyConfig, point: StudyPoint, topology: str) -> dict[str, Any]:
    """The resolved scenario of ``point`` on ``topology`` (controller not yet set)."""
    data = copy.deepcopy(dict(config.base))
    f = point.factors
    data['name'] = f'{config.name}-p{point.index}'
    data['topology'] = copy.deepcopy(dict(config.topologies[topology]))
    data['seed'] = point.seed
    plant = data['plant']
    if 'initial_offset' in f:
        plant['initial_positions'] = [[round(x + f['initial_offset'], 9) for x in row]
                                      for row in plant['initial_positions']]
    if 'disturbance_scale' in f:
        dist = data['disturbance']
        scale = f['disturbance_scale']
        if 'levels' in dist:
            dist['levels'] = [round(v * scale, 9) for v in dist['levels']]
        if 'amplitude' in dist:
            amp = dist['amplitude']
            dist['amplitude'] = [round(v * scale, 9) for v in amp] if isinstance(amp, list) else round(amp * scale, 9)
    pert = dict(data.get('perturbation') or {})
    for key in ('mass', 'damping'):
        if key in f:
            pert[key] = round(float(pert.get(key, 1.0)) * f[key], 9)
    data['perturbation'] = pert
    return data


def plan_study(config: StudyConfig, *, bags: bool = True) -> tuple[list[RunTask], list[dict[str, Any]]]:
    """Every run of the study (point, then topology, then controller) and each run's point columns."""
    tasks: list[RunTask] = []
    meta: list[dict[str, Any]] = []
    gains_name, params = config.gains
    for p in config.points:
        for t in config.topologies:
            data = point_data(config, p, t)
            for c in config.controllers:
                bag = f'bags/{config.name}__p{p.index}__{t}__{c}' if bags else None
                tasks.append(task_from_data(len(tasks), data, data['name'], c, params.get(c, {}), p.seed, gains_name,
                                            bag, f'{config.source} (point {p.index}, {t}, {c})'))
                meta.append({'point': p.index, 'topology': t, **p.factors})
    return tasks, meta


def summarize_study(rows: Sequence[Row]) -> list[dict[str, Any]]:
    """Per arm (controller, topology) and metric: runs, finite values, mean and bootstrap 95 % interval
    of the mean over the finite values (a run that did not complete has no metrics)."""
    arms: dict[tuple[str, str], list[Row]] = {}
    for r in rows:
        arms.setdefault((r.controller, r['topology']), []).append(r)
    out = []
    for (c, t), members in arms.items():
        for m in names_in('study'):
            vals = [float(r[m]) for r in members if is_finite(r.get(m))]
            lo, hi = bootstrap_ci(vals)
            out.append({'controller': c, 'topology': t, 'metric': m, 'runs': len(members),
                        'completed': sum(r.status == 'completed' for r in members), 'finite': len(vals),
                        'mean': float(np.mean(vals)) if vals else math.nan, 'ci_low': lo, 'ci_high': hi})
    return out


def run_study(config: StudyConfig, out_dir: str | Path, *, jobs: int = 1, executor: Executor | None = None,
              bags: bool = True, batch: bool = True, overwrite: bool = False, progress: ProgressFn | None = None,
              command: str = '') -> dict[str, Any]:
    """Run the study and write ``results.csv``, ``summary.csv``, ``study.json`` and the figures into ``out_dir``.

    Returns:
        ``{'rows': [Row], 'summary': [dict], 'files': [Path], 'wall_time_s': s, 'n_runs': n, 'failed': n}``.

    Raises:
        ConfigError: ``out_dir`` holds a study's results and ``overwrite`` is False.
    """
    out = Path(out_dir)
    clear_output(out, ['results.csv', 'summary.csv', 'study.json', 'bags'], overwrite)
    out.mkdir(parents=True, exist_ok=True)
    tasks, meta = plan_study(config, bags=bags)
    executor = executor if executor is not None else ProcessExecutor(jobs)
    where = executor.describe()
    if progress is not None:
        progress(f'{config.name}: {len(config.points)} points x {len(config.topologies)} topologies x '
                 f'{len(config.controllers)} controllers = {len(tasks)} runs ({config.design})')
    note = tasks_alone_note(tasks, batch)
    if note and progress is not None:
        progress(note)
    start = time.perf_counter()
    rows = run_tasks(tasks, str(out), jobs, progress, batch=batch, executor=executor)
    wall = time.perf_counter() - start
    factor_names = sorted({k for m in meta for k in m} - {'point', 'topology'})
    table = []
    for r, m in zip(rows, meta):
        table.append(Row(r.bag, r.scenario, r.controller, r.seed, r.status, values={**m, **r.values}, gains=r.gains))
    fields = ['point', *factor_names, 'seed', 'topology', 'controller', 'gains', *metric_fields(), 'status', 'wall_s',
              'bag']
    files = [out / 'results.csv', out / 'summary.csv', out / 'study.json']
    files[0].write_text(csv_table(fields, table), encoding='utf-8')
    summary = summarize_study(table)
    files[1].write_text(csv_table(['controller', 'topology', 'metric', 'runs', 'completed', 'finite', 'mean',
                                   'ci_low', 'ci_high'], summary), encoding='utf-8')
    info = {'name': config.name, 'description': config.description, 'config': config.source, 'command': command,
            'design': config.design, 'seed': config.seed, 'factors': config.factors, 'n_points': len(config.points),
            'controllers': list(config.controllers), 'gains': config.gains[0], 'topologies': config.topologies,
            'n_runs': len(tasks), 'bags': bags, 'batch': batch, 'executor': where, 'cpu_count': os.cpu_count(),
            'wall_time_s': wall, 'runs_per_s': len(tasks) / wall if wall > 0 else None,
            'base_scenario': json.loads(json.dumps(config.base, default=str))}
    files[2].write_text(json.dumps(info, indent=1, default=str) + '\n', encoding='utf-8')
    files += _figures(out, table, summary, factor_names)
    return {'rows': table, 'summary': summary, 'files': files, 'wall_time_s': wall, 'n_runs': len(tasks),
            'failed': sum(r.status != 'completed' for r in table), 'executor': where}


def _figures(out: Path, table: Sequence[Row], summary: Sequence[Mapping[str, Any]],
             factor_names: Sequence[str]) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt

    arms = list(dict.fromkeys((r.controller, r['topology']) for r in table))
    labels = [c if len({t for _, t in arms}) == 1 else f'{c}\n{t}' for c, t in arms]
    paths = []
    shown = names_in('study')
    fig, axes = plt.subplots(1, len(shown), figsize=(2.6 * len(shown), 3.2), squeeze=False)
    for ax, m in zip(axes[0], shown):
        for k, arm in enumerate(arms):
            vals = [float(r[m]) for r in table if (r.controller, r['topology']) == arm and is_finite(r.get(m))]
            ax.scatter(np.full(len(vals), k) + np.linspace(-0.15, 0.15, len(vals)) if vals else [], vals, s=6,
                       color='0.6')
            s = next(x for x in summary if (x['controller'], x['topology']) == arm and x['metric'] == m)
            if is_finite(s['mean']):
                lo, hi = s['ci_low'], s['ci_high']
                err = [[s['mean'] - lo], [hi - s['mean']]] if is_finite(lo) and is_finite(hi) else None
                ax.errorbar([k], [s['mean']], yerr=err, fmt='o', color='tab:red', capsize=3)
        ax.set_xticks(range(len(arms)), labels, fontsize=7, rotation=45 if len(arms) > 3 else 0)
        ax.set_title(m, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    fig.suptitle('every run (grey), mean with bootstrap 95 % interval (red)', fontsize=9)
    fig.tight_layout()
    paths.append(out / 'arms.png')
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    numeric = [f for f in factor_names if len({r.get(f) for r in table}) > 1]
    if numeric:
        fig, axes = plt.subplots(1, len(numeric), figsize=(3.2 * len(numeric), 3.0), squeeze=False)
        for ax, f in zip(axes[0], numeric):
            for k, arm in enumerate(arms):
                pts = [(float(r[f]), float(r['rmse'])) for r in table
                       if (r.controller, r['topology']) == arm and is_finite(r.get('rmse'))]
                if pts:
                    ax.scatter(*zip(*pts), s=10, label=labels[k].replace('\n', ' '))
            ax.set_xlabel(f, fontsize=8)
            ax.set_ylabel('RMSE', fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        paths.append(out / 'factors.png')
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths
