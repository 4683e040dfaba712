"""Speed of the offline engine: runs alone, with and without the bag; batch mode; the comparison (prints figures).

Usage::

    .venv/bin/python bench/offline_engine.py [--controllers ftsmc pid dobc] [--duration 20] [--repeat 1]
        [--batch-sizes 1 10 100 300] [--no-target-comparison] [--json FILE]

Each run is made as ``hydrosync compare`` makes it (:func:`hydro_sync_nodes.evaluation.campaigns.compare.load_comparison`
on S0, :func:`~hydro_sync_nodes.evaluation.campaigns.compare.plan_runs`), then timed in two parts:
``simulate`` alone (what the comparison's ``wall_s`` column holds) and ``write_run`` of the same
log into a temporary bag. The figure is simulated seconds per wall second (the engine's
real-time factor), without and with the bag. If ``runs/comparison/results.json`` exists, the
wall time of that whole comparison is quoted from its ``info`` (it is not rerun here).

Batch mode (:func:`hydro_sync_nodes.engine.batch.simulate_batch`), side by side with the same
runs made alone: S3 (noise, delay, saturation) with FTSMC for B seeds at once, in runs x
simulated seconds per CPU second. Then the comparison the target names, 7 controllers on S0,
S1, S2-P1..P3 and S3 x 10 seeds, 20 s each (105 runs, no bags), run as ``hydrosync compare``
runs it (batched, every core), and a sample of those runs made alone for the per-step figure.
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, S0, write_json  # noqa: E402

from hydro_sync_nodes.evaluation.paper.numbers import PAPER_CONTROLLERS  # noqa: E402 - the paper's seven laws

COMPARISON_RESULTS = REPO / 'runs' / 'comparison' / 'results.json'
TARGET_COMPARISON_S = 10.0


def recorded_comparison(path: Path = COMPARISON_RESULTS) -> dict[str, Any] | None:
    """Wall time, CPU time, runs and jobs of the last full comparison, from its results file."""
    try:
        info = json.loads(path.read_text())['info']
    except (OSError, ValueError, KeyError):
        return None
    wall = info.get('wall_time_s')
    out = {k: info.get(k) for k in ('name', 'config', 'command', 'n_runs', 'jobs', 'cpu_count', 'wall_time_s',
                                    'cpu_time_s', 'load_average')}
    out['source'] = str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path)
    try:
        out['file_date'] = time.strftime('%Y-%m-%d', time.gmtime(path.stat().st_mtime))
    except OSError:
        pass
    if wall:
        out['target_s'] = TARGET_COMPARISON_S
        out['gap_factor'] = round(float(wall) / TARGET_COMPARISON_S, 1)
        out['per_run_s'] = round(float(wall) * (info.get('jobs') or 1) / max(1, info.get('n_runs') or 1), 2)
    return out


TARGET_SCENARIOS = ('s0_step_disturbances', 's1_continuous_disturbance', 's2_p1_mass', 's2_p2_damping', 's2_p3_both',
                    's3_nonideal')


def batch_throughput(sizes: tuple[int, ...] = (1, 10, 100, 300), duration: float = 2.0) -> dict[str, Any]:
    """Runs x simulated seconds per CPU second of S3 / FTSMC: B seeds as one batch, and runs alone."""
    from hydro_sync_nodes.engine.batch import simulate_batch
    from hydro_sync_nodes.engine.scenario import load_scenario
    from hydro_sync_nodes.engine.simulate import simulate

    base = load_scenario(REPO / 'config' / 'scenarios' / 's3_nonideal.yaml').replace(duration=duration)
    simulate(base.replace(duration=0.05))
    simulate_batch([base.replace(duration=0.05)])
    alone = []
    for seed in range(3):
        t0 = time.process_time()
        simulate(base.replace(seed=seed))
        alone.append(time.process_time() - t0)
    alone_rate = duration / statistics.median(alone)
    rows = {}
    for B in sizes:
        t0, w0 = time.process_time(), time.perf_counter()
        simulate_batch([base.replace(seed=s) for s in range(B)])
        cpu, wall = time.process_time() - t0, time.perf_counter() - w0
        rate = B * duration / cpu
        rows[str(B)] = {'runs': B, 'cpu_s': round(cpu, 3), 'wall_s': round(wall, 3), 'run_sim_s_per_cpu_s': round(rate, 1),
                        'vs_alone': round(rate / alone_rate, 1)}
        print(f'batch B = {B:>4}: {rate:7.1f} runs x sim s per CPU s ({rate / alone_rate:.1f}x runs alone)', flush=True)
    print(f'runs alone: {alone_rate:.1f} runs x sim s per CPU s', flush=True)
    return {'scenario': 'S3', 'controller': 'ftsmc', 'duration_s': duration, 'n_followers': 3,
            'alone_run_sim_s_per_cpu_s': round(alone_rate, 2), 'alone_cpu_s': [round(x, 3) for x in alone],
            'by_batch_size': rows}


def _numpy_power(x, p):
    """``lanes.power`` as it was before results were made CPU-independent: numpy's array power (a SIMD
    kernel on AVX-512 CPUs, so lanes could differ from runs alone there); kept here only to measure
    what the per-element ``math.pow`` costs."""
    import numpy as np
    if isinstance(p, np.ndarray):
        return np.power(x, p)
    if isinstance(x, np.ndarray) and p in (0.5, 2.0, -1.0, 0.0, 1.0):
        return np.power(x, np.full(x.shape, p))
    return x ** p


def power_kernel_cost(sizes: tuple[int, ...] = (10, 100), duration: float = 2.0, rounds: int = 3) -> dict[str, Any]:
    """CPU seconds of S3 batches (FTSMC, fixed-time SMC: the laws with fractional powers) with the
    per-element ``math.pow`` of ``core/lanes.py`` and with numpy's array power, alternated in one run
    (minimum of ``rounds``)."""
    from hydro_sync_nodes.core import lanes
    from hydro_sync_nodes.engine.batch import simulate_batch
    from hydro_sync_nodes.engine.scenario import scenario_from_dict
    from hydro_sync_nodes.evaluation.campaigns.compare import load_comparison, plan_runs

    current = lanes.power
    out: dict[str, Any] = {}
    config = load_comparison([REPO / 'config' / 'scenarios' / 's3_nonideal.yaml'],
                             controllers='ftsmc,fixed_time_smc', gains=['spec'], seeds=max(sizes), duration=duration)
    tasks, _ = plan_runs(config, bags=False)
    try:
        for controller in ('ftsmc', 'fixed_time_smc'):
            scenarios = [scenario_from_dict(t.data, t.scenario) for t in tasks
                         if t.controller == controller]
            for B in sizes:
                best = {'math_pow': float('inf'), 'numpy_power': float('inf')}
                for _ in range(rounds):
                    for name, fn in (('math_pow', current), ('numpy_power', _numpy_power)):
                        lanes.power = fn
                        t0 = time.process_time()
                        simulate_batch(scenarios[:B])
                        best[name] = min(best[name], time.process_time() - t0)
                lanes.power = current
                row = {k: round(v, 3) for k, v in best.items()}
                row['cost_ratio'] = round(best['math_pow'] / best['numpy_power'], 3)
                out[f'{controller}_B{B}'] = {'controller': controller, 'runs': B, **row}
                print(f'lanes.power, {controller} B = {B:>3}: math.pow {best["math_pow"]:.2f} s, numpy power '
                      f'{best["numpy_power"]:.2f} s CPU ({row["cost_ratio"]:.3f}x)', flush=True)
    finally:
        lanes.power = current
    return {'scenario': 'S3', 'duration_s': duration, 'by_case': out}


def target_comparison(duration: float = 20.0, seeds: int = 10, jobs: int | None = None) -> dict[str, Any]:
    """The comparison of the target (7 controllers x S0-S3, S3 with ``seeds`` seeds; no bags), batched,
    and two of its runs alone (FTSMC on S0 and on S3) for the per-step estimate."""
    import os

    from hydro_sync_nodes.engine.scenario import scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate
    from hydro_sync_nodes.evaluation.campaigns.compare import batches, load_comparison, plan_runs, run_tasks

    jobs = jobs or os.cpu_count() or 1
    files = [REPO / 'config' / 'scenarios' / f'{name}.yaml' for name in TARGET_SCENARIOS]
    config = load_comparison(files, controllers=','.join(PAPER_CONTROLLERS), seeds=seeds, duration=duration)
    tasks, _ = plan_runs(config, bags=False)
    sample = [t for t in tasks if t.controller == 'ftsmc' and t.scenario in ('S0', 'S3')][:2]
    alone = []
    for t in sample:
        t0 = time.perf_counter()
        simulate(scenario_from_dict(t.data, 'sample'))
        alone.append(time.perf_counter() - t0)
    per_run_alone = statistics.mean(alone)
    t0 = time.perf_counter()
    rows = run_tasks(tasks, None, jobs)
    wall = time.perf_counter() - t0
    estimate_alone = per_run_alone * len(tasks) / jobs
    items = batches(tasks)
    print(f'target comparison ({len(tasks)} runs of {duration:g} s, no bags, {jobs} jobs, {len(items)} batches): '
          f'{wall:.1f} s batched; runs alone would take about {estimate_alone:.0f} s '
          f'({per_run_alone:.2f} s per run); target {TARGET_COMPARISON_S:g} s', flush=True)
    return {'n_runs': len(tasks), 'duration_s': duration, 'seeds': seeds, 'jobs': jobs, 'bags': False,
            'batches': [len(i) for i in items], 'wall_s': round(wall, 2), 'target_s': TARGET_COMPARISON_S,
            'alone_sample_s': [round(x, 2) for x in alone], 'alone_estimate_s': round(estimate_alone, 1),
            'speedup': round(estimate_alone / wall, 1),
            'completed': sum(1 for r in rows if r['status'] == 'completed')}


def run(controllers: tuple[str, ...] = ('ftsmc', 'pid', 'dobc'), duration: float = 20.0, repeat: int = 1,
        batch_sizes: tuple[int, ...] = (1, 10, 100, 300), target: bool = True) -> dict[str, Any]:
    from hydro_sync_nodes.bag.export import write_run
    from hydro_sync_nodes.engine.scenario import scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate
    from hydro_sync_nodes.evaluation.campaigns.compare import load_comparison, plan_runs

    config = load_comparison([S0], controllers=','.join(controllers), duration=duration)
    tasks, _ = plan_runs(config, bags=True)
    rows: dict[str, Any] = {}
    tmp = Path(tempfile.mkdtemp(prefix='hydro_engine_'))
    try:
        for task in tasks:  # warm-up: imports and first-call caches of every controller, not timed
            simulate(scenario_from_dict(task.data, 'warm-up').replace(duration=0.05))
        for task in tasks:
            sc = scenario_from_dict(task.data, f'{task.scenario}/{task.controller}')
            sims, writes, messages = [], [], 0
            for r in range(repeat):
                t0 = time.perf_counter()
                log = simulate(sc)
                t1 = time.perf_counter()
                summary = write_run(log, tmp / f'{task.controller}_{r}')
                t2 = time.perf_counter()
                sims.append(t1 - t0)
                writes.append(t2 - t1)
                messages = summary.message_count
                shutil.rmtree(tmp / f'{task.controller}_{r}', ignore_errors=True)
            sim_s, write_s = statistics.median(sims), statistics.median(writes)
            rows[task.controller] = {
                'sim_s': round(sim_s, 3), 'write_s': round(write_s, 3), 'messages': messages,
                'rtf_no_bag': round(sc.duration / sim_s, 2), 'rtf_with_bag': round(sc.duration / (sim_s + write_s), 2),
                'steps_per_s': round(sc.n_steps / sim_s, 0), 'bag_msg_per_s': round(messages / write_s, 0),
                'sims_s': [round(x, 3) for x in sims], 'writes_s': [round(x, 3) for x in writes],
            }
            row = rows[task.controller]
            print(f'engine {task.controller:>6}: simulate {sim_s:.2f} s ({row["rtf_no_bag"]:.1f} sim s per s), '
                  f'+ bag {write_s:.2f} s ({row["rtf_with_bag"]:.1f} sim s per s; {row["bag_msg_per_s"]:,.0f} msg/s)',
                  flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    comparison = recorded_comparison()
    if comparison and comparison.get('wall_time_s'):
        print(f'full comparison ({comparison["n_runs"]} runs, {comparison["jobs"]} jobs) took '
              f'{comparison["wall_time_s"]:.0f} s; target {TARGET_COMPARISON_S:g} s: {comparison["gap_factor"]}x over')
    batch = batch_throughput(batch_sizes, 2.0 if duration >= 2.0 else duration)
    batch['power_kernel'] = power_kernel_cost(duration=2.0 if duration >= 2.0 else duration)
    target_run = target_comparison(duration, 10 if duration >= 20.0 else 2) if target else None
    return {'scenario': 'S0', 'duration_s': duration, 'dt_s': 0.001, 'n_followers': 3, 'repeat': repeat,
            'by_controller': rows, 'comparison': comparison, 'batch': batch, 'target_comparison': target_run}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--controllers', nargs='+', default=['ftsmc', 'pid', 'dobc'])
    parser.add_argument('--duration', type=float, default=20.0, help='simulated seconds (default 20)')
    parser.add_argument('--repeat', type=int, default=1, help='runs per controller (median; default 1)')
    parser.add_argument('--batch-sizes', type=int, nargs='+', default=[1, 10, 100, 300], metavar='B',
                        help='runs per batch to measure (default 1 10 100 300)')
    parser.add_argument('--no-target-comparison', action='store_true',
                        help='leave out the 105-run comparison of the target (about a minute on 2 cores)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    write_json(args.json, run(tuple(args.controllers), args.duration, args.repeat, tuple(args.batch_sizes),
                              not args.no_target_comparison))
    return 0


if __name__ == '__main__':
    sys.exit(main())
