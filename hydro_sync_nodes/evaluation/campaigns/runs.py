"""The runs of a comparison: planning, batches, running them (an executor) and scoring each one.

:func:`plan_runs` turns a :class:`~.config.ComparisonConfig` into :class:`RunTask` s in row order
(gain set, scenario, controller as configured, then seed) and the skipped combinations: a
controller whose ``stages`` do not include the scenario's plant stage, or without a gain file.
:func:`run_tasks` simulates them in the offline engine on an executor (:mod:`.executors`: the local
process pool or Dask), writes each run as a bag and scores it in memory with
:func:`~hydro_sync_nodes.evaluation.scoring.score.score_trace` (the numbers ``hydrosync score`` gives for
the bag).
"""
from __future__ import annotations

import copy
import math
import shutil
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ...core.controllers import CONTROLLERS
from ...core.errors import ConfigError
from ...core.metrics.table import MetricError, computed_in
from ...core.plants import plant_class
from ...engine.scenario import Scenario, scenario_from_dict
from ..tables.cells import sig
from ..tables.rows import Row, metric_fields, per_follower_fields
from .config import SPEC_GAINS, ComparisonConfig, ScenarioEntry
from .executors import Executor, ProcessExecutor

__all__ = ['BATCH_MAX_RUNS', 'ProgressFn', 'RunTask', 'alone_note', 'bag_name', 'batches', 'clear_output',
           'estimated_cost', 'execute', 'execute_batch', 'make_task', 'plan_runs', 'run_tasks', 'runs_alone',
           'score_run', 'task_from_data', 'tasks_alone_note']

ProgressFn = Callable[[str], None]

BATCH_MAX_RUNS = 24
"""Most runs in one batch (its log holds every step of every run until the batch ends)."""


@dataclass(frozen=True)
class RunTask:
    """One run: a validated scenario as plain data and where its bag goes.

    Attributes:
        index: position in the plan (rows keep this order).
        gains, scenario, controller, seed: the row key.
        data: resolved scenario data with controller and seed set.
        bag: bag directory, relative to the output directory (``None``: no bag).
        batch: its :func:`~hydro_sync_nodes.engine.batch.batch_key` (``None``: it runs alone).
    """

    index: int
    gains: str
    scenario: str
    controller: str
    seed: int
    data: Mapping[str, Any]
    bag: str | None
    batch: str | None = None


def bag_name(scenario: str, controller: str, seed: int, gains: str = SPEC_GAINS) -> str:
    """``<scenario>__<controller>__seed<k>`` (``__<gains>`` appended for a non-spec gain set)."""
    name = f'{scenario}__{controller}__seed{seed}'
    return name if gains == SPEC_GAINS else f'{name}__{gains}'


def make_task(index: int, entry: ScenarioEntry, controller: str, params: Mapping[str, Any], seed: int, gains: str,
              bag: str | None, context: str) -> RunTask:
    """The task of ``controller`` with parameter overrides ``params`` on ``entry`` with ``seed``,
    validated (``context`` names it in an error)."""
    return task_from_data(index, entry.run_data(seed), entry.name, controller, params, seed, gains, bag,
                          f'{entry.source} ({entry.name}, {controller}, {context})')


def task_from_data(index: int, data: Mapping[str, Any], label: str, controller: str, params: Mapping[str, Any],
                   seed: int, gains: str, bag: str | None, context: str) -> RunTask:
    """The task of ``controller`` with overrides ``params`` on the resolved scenario ``data`` (its
    seed set to ``seed``), validated (``context`` names it in an error); ``label`` is its row's scenario."""
    data = copy.deepcopy(dict(data))
    data['seed'] = seed
    data['controller'] = {'name': controller, 'params': copy.deepcopy(dict(params))}
    sc = scenario_from_dict(data, context)
    return RunTask(index, gains, label, controller, seed, data, bag, _batch_of(sc))


def plan_runs(config: ComparisonConfig, *, bags: bool = True) -> tuple[list[RunTask], list[dict[str, str]]]:
    """Every run of ``config`` in row order, and the skipped combinations with their reason.

    Each run's scenario is validated here, so a bad gain value fails before anything runs.
    """
    tasks: list[RunTask] = []
    skipped: list[dict[str, str]] = []
    for gs in config.gain_sets:
        for entry in config.scenarios:
            if gs.scenarios is not None and entry.name not in gs.scenarios:
                continue
            for c in config.controllers:
                stages = CONTROLLERS[c].stages
                if entry.stage not in stages:
                    skipped.append({'gains': gs.name, 'scenario': entry.name, 'controller': c,
                                    'reason': f'applies to plant stages {", ".join(stages)}; '
                                              f'{entry.name} is a {entry.stage!r} plant'})
                    continue
                if c in gs.missing:
                    skipped.append({'gains': gs.name, 'scenario': entry.name, 'controller': c,
                                    'reason': f'no gain file {c}.yaml in {gs.source}'})
                    continue
                for seed in entry.seeds:
                    # of a drawn scenario only the first draw's bag is written (the others give rows)
                    keep = bags and (entry.draws is None or seed == entry.seeds[0])
                    bag = f'bags/{bag_name(entry.name, c, seed, gs.name)}' if keep else None
                    tasks.append(make_task(len(tasks), entry, c, gs.params.get(c, {}), seed, gs.name, bag,
                                           f'gains {gs.name}'))
    return tasks, skipped


def runs_alone(controller: str, plant_kind: str) -> bool:
    """True if runs of ``controller`` on ``plant_kind`` run one by one only because the law has no lane
    form (``Controller.lane_form``) while the plant has one."""
    return not CONTROLLERS[controller].lane_form and plant_class(plant_kind).lane_form


def alone_note(controllers: Iterable[str]) -> str | None:
    """The one line that says which controllers' runs ran one by one for want of a lane form (None: none)."""
    alone = sorted(set(controllers))
    if not alone:
        return None
    return (f'note: {", ".join(alone)} {"has" if len(alone) == 1 else "have"} no lane form: '
            f'{"its" if len(alone) == 1 else "their"} runs ran one by one (batch mode runs the others; the rows are the same)')


def tasks_alone_note(tasks: Sequence[RunTask], batch: bool = True) -> str | None:
    """:func:`alone_note` of the controllers of ``tasks`` that run alone for want of a lane form."""
    return alone_note(t.controller for t in tasks if batch and t.batch is None
                      and runs_alone(t.controller, t.data['plant']['kind']))


def _batch_of(scenario: Scenario) -> str | None:
    """The scenario's batch key, ``None`` if it cannot run in a batch."""
    from ...engine.batch import batch_key

    try:
        return batch_key(scenario)
    except ConfigError:
        return None


def score_run(log: Any, scenario: Scenario) -> dict[str, Any]:
    """Metrics of one run: the mean over its followers (:func:`~.rows.metric_fields`; ``events`` NaN if
    the law has none), its worst follower's RMSE, the share of followers settled before ``t_d``, the
    per-follower lists (:func:`~.rows.per_follower_fields`) and the mean over its followers of every
    metric added to the metric table's ``comparison`` view."""
    from ..scoring.score import ScoreSettings, score_trace
    from ..scoring.trace import trace_from_runlog

    m = scenario.metrics
    settings = ScoreSettings(eps=m.eps, t_w=m.t_w, t_d=m.t_d)
    trace = replace(trace_from_runlog(log), source=f'the run {scenario.source} seed {scenario.seed}')
    fields, lists = metric_fields(), per_follower_fields()
    undefined: dict[str, Any] = {**{k: math.nan for k in fields}, **{k: [] for k in lists}}
    if len(trace.t) < 2:
        return undefined
    try:
        score = score_trace(trace, settings, details=False)
    except MetricError:  # another package's metric failed: not a property of this run
        raise
    except ConfigError:  # a diverged run ends in non-finite samples: its metrics are undefined
        return undefined
    followers = list(score.followers.values())
    out: dict[str, Any] = {k: float(score.mean[k]) for k in fields if k in score.mean}
    out['st2_max'] = float(np.mean([s.st2_max for s in followers]))
    events = [float(f.diagnostics[-1, f.diagnostic_names.index('events')]) for f in log.followers
              if 'events' in f.diagnostic_names and len(f.diagnostics)]
    out['events'] = float(np.mean(events)) if len(events) == len(followers) else math.nan
    out['rmse_worst'] = float(score.worst['rmse'])
    out['rmse_recovery_worst'] = float(score.worst['rmse_recovery'])
    out['settled_share'] = float(np.mean([s.settled_at_td for s in followers]))
    out['rmse_per_follower'] = [float(s.rmse) for s in followers]
    out['rmse_recovery_per_follower'] = [float(s.rmse_recovery) for s in followers]
    out['st1_per_follower'] = [float(s.st1) for s in followers]
    out['energy_per_follower'] = [float(s.energy_u2) for s in followers]
    for metric in computed_in('comparison'):
        out[metric.name] = float(np.mean([c[metric.name] for c in score.computed.values()]))
    return {k: out.get(k, math.nan) for k in (*fields, *lists)}


def execute(task: RunTask, out_dir: str | None) -> Row:
    """Simulate one task, write its bag (if any) and return its results row."""
    from ...engine.simulate import simulate

    scenario = scenario_from_dict(task.data, f'{task.scenario}/{task.controller}')
    start = time.perf_counter()
    log = simulate(scenario)
    return _finish(task, scenario, log, time.perf_counter() - start, out_dir)


def execute_batch(tasks: Sequence[RunTask], out_dir: str | None) -> list[Row]:
    """Simulate tasks of one structure as one batch (:mod:`hydro_sync_nodes.engine.batch`); each
    row's ``wall_s`` is its share of the batch's time."""
    from ...engine.batch import simulate_batch

    scenarios = [scenario_from_dict(t.data, f'{t.scenario}/{t.controller}') for t in tasks]
    start = time.perf_counter()
    logs = simulate_batch(scenarios)
    share = (time.perf_counter() - start) / len(tasks)
    return [_finish(t, sc, log, share, out_dir) for t, sc, log in zip(tasks, scenarios, logs)]


def _finish(task: RunTask, scenario: Scenario, log: Any, wall: float, out_dir: str | None) -> Row:
    """Write the run's bag (if any) and return its results row."""
    from ...bag.export import write_run

    status = log.metadata.get('status', 'completed')
    if task.bag is not None and out_dir is not None:
        write_run(log, Path(out_dir) / task.bag)
    values: dict[str, Any] = {**score_run(log, scenario), 'wall_s': wall}
    return Row(task.bag or '', task.scenario, task.controller, task.seed, status, values=values, gains=task.gains)


def batches(tasks: Sequence[RunTask], max_runs: int = BATCH_MAX_RUNS) -> list[list[RunTask]]:
    """The tasks in work items: tasks of one batch structure together (at most ``max_runs``, split
    evenly), every other task alone; items in plan order of their first task."""
    groups: dict[str, list[RunTask]] = {}
    items: list[list[RunTask]] = []
    for t in tasks:
        if t.batch is None:
            items.append([t])
            continue
        if t.batch not in groups:
            groups[t.batch] = []
            items.append(groups[t.batch])
        groups[t.batch].append(t)
    out = []
    for item in items:
        parts = -(-len(item) // max_runs)
        size = -(-len(item) // parts)
        out.extend(item[i:i + size] for i in range(0, len(item), size))
    return out


def _execute_item(args: tuple[list[RunTask], str | None]) -> list[tuple[int, Row]]:
    item, out_dir = args
    rows = execute_batch(item, out_dir) if len(item) > 1 else [execute(item[0], out_dir)]
    return [(t.index, row) for t, row in zip(item, rows)]


def clear_output(out: Path, names: Sequence[str], overwrite: bool) -> None:
    """Remove the earlier results ``names`` (files or folders) from ``out``, or refuse to.

    Raises:
        ConfigError: ``out`` holds one of them and ``overwrite`` is False.
    """
    existing = [out / name for name in names if (out / name).exists()]
    if existing and not overwrite:
        raise ConfigError(f'output {out} already holds {existing[0].name}; choose another --out or pass --overwrite')
    for p in existing:
        shutil.rmtree(p) if p.is_dir() else p.unlink()


def run_tasks(tasks: Sequence[RunTask], out_dir: str | None, jobs: int = 1,
              progress: ProgressFn | None = None, *, batch: bool = True,
              executor: Executor | None = None) -> list[Row]:
    """Run tasks on ``executor`` (default: a :class:`~.executors.ProcessExecutor` of ``jobs``
    processes; ``jobs`` is then ignored), largest work first; rows come back in plan order.

    With ``batch`` the tasks that can share a batch run as one (same rows, bit for bit: each
    batch lane equals its run alone), the others one by one. Bags go to ``out_dir`` (``None``: no
    bags, only rows), which the executor's workers must be able to write: it is made absolute here,
    since a worker of a cluster may run in another directory.
    """
    if out_dir is not None:
        out_dir = str(Path(out_dir).absolute())
    if executor is None:
        executor = ProcessExecutor(jobs)
    total = len(tasks)
    reported = 0

    def report(row: Row) -> None:
        nonlocal reported
        reported += 1
        if progress is not None:
            progress(f'[{reported}/{total}] {row.gains} {row.scenario} {row.controller} seed {row.seed}: '
                     f'RMSE {sig(row["rmse"])}, ST2 {sig(row["st2"])} s, '
                     f'E {sig(row["energy_u2"])} ({row["wall_s"]:.1f} s, {row.status})')

    items = batches(tasks) if batch else [[t] for t in tasks]
    # a batch of B runs costs about 0.65 + B / 35 runs alone (docs/performance.md, section 5)
    costs = [estimated_cost(item[0]) * (1.0 if len(item) == 1 else 0.65 + len(item) / 35.0) for item in items]
    done: list[tuple[int, Row]] = []
    for rows in executor.map_unordered(_execute_item, [(item, out_dir) for item in items], costs):
        for index, row in rows:
            done.append((index, row))
            report(row)
    done.sort(key=lambda item: item[0])
    if len(done) != total:
        raise RuntimeError(f'{total - len(done)} of {total} runs gave no row')
    return [row for _, row in done]


def estimated_cost(task: RunTask) -> float:
    """Relative cost of a run for scheduling: plant integration steps, physical plants weighted up."""
    sc = scenario_from_dict(task.data, f'{task.scenario}/{task.controller}')
    return sc.n_steps * sc.n_followers * sc.integrator.substeps * plant_class(sc.plant.kind).run_cost
