"""Controller comparison: every controller on every scenario, one bag per run, one results table.

:func:`run_comparison` runs every applicable (gain set, scenario, controller, seed) combination
of a :class:`~.config.ComparisonConfig` (:func:`~.config.load_comparison`) in the offline engine
(:mod:`.runs`), writes each run as a bag under ``DIR/bags/`` and the results into ``DIR``
(:mod:`.formats`). Noise-driven scenarios run several seeds; each seed group's rows are followed
by its ``mean`` and ``std`` rows (:mod:`.summary`). :func:`~.tuning.tune_gains` is the equal-budget
tuning of the comparison config's ``tuning`` section (Optuna studies).

This module is the public face of the comparison: it re-exports the names of those modules.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from ...core.controllers import make_params
from ..tables.formats import (COLUMN_HELP, COLUMN_LABELS, CSV_FIELDS, RESULTS_FORMAT, csv_fields, format_csv, format_json,
                      format_markdown, read_results, write_results)
from ..tables.rows import METRIC_FIELDS, Row, metric_fields
from ..tables.summary import ComparisonResult, merge_results, summarize
from .config import (DEFAULT_SEEDS, SPEC_GAINS, ComparisonConfig, GainSet, ScenarioEntry,
                     TuningSpec, display_path, gain_set_from_dir, load_comparison, parse_controllers, read_gain_file)
from .executors import Executor, ProcessExecutor
from .runs import (BATCH_MAX_RUNS, tasks_alone_note, ProgressFn, RunTask, bag_name, batches, estimated_cost, execute, execute_batch,
                   clear_output, plan_runs, run_tasks, score_run)
from .tuning import tune_gains

__all__ = [
    'BATCH_MAX_RUNS', 'COLUMN_HELP', 'COLUMN_LABELS', 'CSV_FIELDS', 'DEFAULT_SEEDS',
    'METRIC_FIELDS', 'RESULTS_FORMAT', 'SPEC_GAINS', 'ComparisonConfig', 'ComparisonResult', 'GainSet', 'Row',
    'RunTask', 'ScenarioEntry', 'TuningSpec', 'bag_name', 'batches', 'csv_fields', 'display_path', 'estimated_cost',
    'execute', 'execute_batch', 'format_csv', 'format_json', 'format_markdown', 'gain_set_from_dir',
    'load_comparison', 'merge_results', 'metric_fields', 'parse_controllers', 'plan_runs', 'read_gain_file', 'read_results',
    'run_comparison', 'run_tasks', 'score_run', 'summarize', 'tune_gains', 'write_results',
]


def run_comparison(
    config: ComparisonConfig,
    out_dir: str | Path,
    *,
    jobs: int = 1,
    overwrite: bool = False,
    bags: bool = True,
    progress: ProgressFn | None = None,
    command: str = '',
    batch: bool = True,
    executor: Executor | None = None,
) -> ComparisonResult:
    """Run the whole comparison and write its results into ``out_dir`` (see :func:`write_results`).

    ``executor`` (:mod:`.executors`) runs the runs; default: a local pool of ``jobs`` processes.
    With ``bags`` its workers write the bags into ``out_dir/bags`` (with Dask: a path every worker
    can write); without, only rows come back.

    Raises:
        ConfigError: ``out_dir`` already holds results or bags and ``overwrite`` is False.
    """
    out = Path(out_dir)
    tasks, skipped = plan_runs(config, bags=bags)
    clear_output(out, ['bags', 'results.csv', 'results.json', 'results.md'], overwrite)
    (out / 'bags' if bags else out).mkdir(parents=True, exist_ok=True)
    if executor is None:
        executor = ProcessExecutor(jobs)
    workers = executor.describe()
    if progress is not None:
        for s in skipped:
            progress(f'skipped: {s["controller"]} on {s["scenario"]} ({s["gains"]}): {s["reason"]}')
        progress(f'{len(tasks)} runs, ' + (f'{jobs} job{"s" if jobs != 1 else ""}' if executor.name == 'process'
                                           else f'{executor.name} executor, {workers.get("workers")} workers'))
    start, cpu0, load0, kept0 = time.perf_counter(), _cpu_seconds(), _load(), executor.cpu_seconds()
    # absolute: a worker of a cluster may run in another directory (a shared path for --executor dask)
    rows = run_tasks(tasks, str(out), jobs, progress, batch=batch, executor=executor)
    wall, load1, kept1 = time.perf_counter() - start, _load(), executor.cpu_seconds()
    # this process and its finished children, plus the workers a kept pool still runs
    cpu = _cpu_seconds() - cpu0 + kept1 - kept0 if kept0 is not None and kept1 is not None else None
    info = {
        'name': config.name,
        'description': config.description,
        'config': config.source,
        'out_dir': display_path(out),
        'command': command,
        'jobs': workers.get('jobs', workers.get('workers')),
        'executor': workers,
        'batch': batch,
        'cpu_count': os.cpu_count(),
        'n_runs': len(tasks),
        'wall_time_s': wall,
        'cpu_time_s': cpu,
        'load_average': [load0, load1],
        'seeds': config.seeds,
        'controllers': list(config.controllers),
        'scenarios': [{'name': e.name, 'source': e.source, 'description': e.description, 'stage': e.stage,
                       'noisy': e.noisy, 'seeds': list(e.seeds), 'resolved': _plain_scenario(e.data)}
                      for e in config.scenarios],
        'gain_sets': [_gain_set_info(g, config.controllers) for g in config.gain_sets],
        'report': dict(config.report),
    }
    note = tasks_alone_note(tasks, batch)
    if note:
        info['notes'] = [note]
    if config.draws is not None:
        info['draws'] = {'count': config.draws.count, 'seed': config.draws.seed,
                         'initial_positions': list(config.draws.initial_positions),
                         'disturbance_scale': list(config.draws.disturbance_scale)}
    if config.tuning is not None:
        t = config.tuning
        info['tuning'] = {'scenario': t.scenario, 'seed': t.train_seed, 'train_seed': t.train_seed,
                          'train_draws': t.train_draws, 'budget': t.budget, 'box': list(t.box),
                          'sample_seed': t.sample_seed, 'sampler': t.sampler, 'objective': t.objective,
                          'energy_cap': t.energy_cap, 'gains': {c: list(v) for c, v in t.gains.items()},
                          'out': display_path(t.out), 'digits': t.digits}
    result = ComparisonResult(summarize(rows), skipped, info)
    write_results(result, out)
    return result


def _cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children [s]."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _load() -> float | None:
    """One-minute load average of the machine (None where the OS has none)."""
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return None


def _plain_scenario(data: Mapping[str, Any]) -> dict[str, Any]:
    d = {k: v for k, v in data.items() if k != 'controller'}
    return json.loads(json.dumps(d, default=str))


def _gain_set_info(g: GainSet, controllers: Sequence[str]) -> dict[str, Any]:
    params = {}
    for c in controllers:
        if c in g.missing:
            continue
        full = dataclasses.asdict(make_params(c, g.params.get(c, {})))
        params[c] = {'overrides': dict(g.params.get(c, {})), 'resolved': json.loads(json.dumps(full, default=list))}
    return {'name': g.name, 'source': g.source, 'scenarios': list(g.scenarios) if g.scenarios else None,
            'missing': list(g.missing), 'params': params}
