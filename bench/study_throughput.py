"""Study throughput: one Monte Carlo study on the local process pool and on a Dask LocalCluster, side by side.

Usage::

    .venv/bin/python bench/study_throughput.py [--runs 1000] [--workers 2] [--duration 2] [--tune-budget 8] [--json FILE]

The study (:mod:`hydro_sync_nodes.evaluation.campaigns.study`) is S0 for ``--duration`` seconds, FTSMC and
PID at ``--runs / 2`` Monte Carlo points (initial offset, disturbance size, true mass drawn), no
bags (only rows come back), batch mode. It runs first with a process pool of ``--workers``
processes, then on a LocalCluster of ``--workers`` single-threaded workers (cluster start-up
included in its wall time, measured apart too), and checks that both give the same rows. Printed:
runs/s of each, their ratio and Dask's overhead per run; then tuner trials/s (two controllers,
``--tune-budget`` trials each, on the process pool). Nothing here asserts a timing.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _common  # noqa: E402


def _study_file(folder: Path, runs: int, duration: float) -> Path:
    path = folder / 'throughput.yaml'
    path.write_text(
        'study:\n  name: throughput\n'
        f'  scenario: {_common.S0}\n  duration: {duration}\n  design: monte_carlo\n  samples: {max(runs // 2, 1)}\n'
        '  seed: 0\n  controllers: [ftsmc, pid]\n'
        '  factors: {initial_offset: [-0.2, 0.2], disturbance_scale: [0.5, 1.5], mass: [0.8, 1.25]}\n',
        encoding='utf-8')
    return path


def _rows(result: dict[str, Any]) -> list[tuple]:
    return [(r.controller, r['point'], r.status, repr(r['rmse']), repr(r['energy_u2'])) for r in result['rows']]


def run(runs: int = 1000, workers: int = 2, duration: float = 2.0, tune_budget: int = 8) -> dict[str, Any]:
    from hydro_sync_nodes.evaluation.campaigns.executors import DaskExecutor, ProcessExecutor
    from hydro_sync_nodes.evaluation.campaigns.study import load_study, run_study

    out: dict[str, Any] = {'runs_requested': runs, 'workers': workers, 'duration_s': duration}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        config = load_study(_study_file(folder, runs, duration))
        n = len(config.points) * len(config.controllers)
        out['runs'] = n
        with _common.measured_phase() as phase:
            t0 = time.perf_counter()
            with ProcessExecutor(workers) as pool:
                pooled = run_study(config, folder / 'pool', executor=pool, bags=False)
            wall_pool = time.perf_counter() - t0
        out['process'] = {'wall_s': round(wall_pool, 3), 'runs_per_s': round(n / wall_pool, 2), 'phase': phase}
        print(f'process pool ({workers} processes): {n} runs in {wall_pool:.1f} s, {n / wall_pool:.2f} runs/s',
              flush=True)
        with _common.measured_phase() as phase:
            t0 = time.perf_counter()
            with DaskExecutor(n_workers=workers) as dask:
                _ = dask.client  # start the cluster
                startup = time.perf_counter() - t0
                dist = run_study(config, folder / 'dask', executor=dask, bags=False)
            wall_dask = time.perf_counter() - t0
        same = _rows(dist) == _rows(pooled)
        out['dask'] = {'wall_s': round(wall_dask, 3), 'startup_s': round(startup, 3),
                       'runs_per_s': round(n / wall_dask, 2), 'phase': phase}
        out['ratio_dask_to_process'] = round(wall_pool / wall_dask, 3)
        out['dask_overhead_per_run_ms'] = round(1000.0 * (wall_dask - wall_pool) / n, 2)
        out['same_rows'] = same
        print(f'dask LocalCluster ({workers} workers): {n} runs in {wall_dask:.1f} s (start-up {startup:.1f} s), '
              f'{n / wall_dask:.2f} runs/s', flush=True)
        print(f'ratio dask/process (runs/s): {wall_pool / wall_dask:.2f}; dask overhead per run: '
              f'{1000.0 * (wall_dask - wall_pool) / n:.1f} ms; same rows: {same}', flush=True)
        if tune_budget > 0:
            out['tuning'] = _tuning(folder, tune_budget, duration, workers)
    return out


def _tuning(folder: Path, budget: int, duration: float, workers: int) -> dict[str, Any]:
    from hydro_sync_nodes.evaluation.campaigns.compare import load_comparison
    from hydro_sync_nodes.evaluation.campaigns.executors import ProcessExecutor
    from hydro_sync_nodes.evaluation.campaigns.tuning import tune_gains

    config = load_comparison([_common.S0], duration=duration)
    t0 = time.perf_counter()
    with ProcessExecutor(workers) as pool:
        result = tune_gains(config, controllers=['ftsmc', 'pid'], budget=budget, train_draws=4,
                            out_dir=folder / 'tuned', executor=pool)
    wall = time.perf_counter() - t0
    trials = result['trials']
    print(f'tuner: {trials} trials ({result["runs"]} runs of {duration:g} s) in {wall:.1f} s, '
          f'{trials / wall:.2f} trials/s', flush=True)
    return {'trials': trials, 'runs': result['runs'], 'wall_s': round(wall, 3), 'trials_per_s': round(trials / wall, 3)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=1000, help='runs of the study (default 1000)')
    parser.add_argument('--workers', type=int, default=2, help='processes and Dask workers (default 2)')
    parser.add_argument('--duration', type=float, default=2.0, help='simulated seconds per run (default 2)')
    parser.add_argument('--tune-budget', type=int, default=8, help='trials per controller of the tuner '
                        'measurement (0: leave it out; default 8)')
    parser.add_argument('--json', type=Path, help='write the figures as JSON')
    args = parser.parse_args()
    result = run(args.runs, args.workers, args.duration, args.tune_budget)
    _common.write_json(args.json, result)
    return 0 if result['same_rows'] else 1


if __name__ == '__main__':
    sys.exit(main())
