"""Speed of the offline engine on S0 for three controllers, with and without the bag (prints figures).

Usage::

    .venv/bin/python bench/offline_engine.py [--controllers ftsmc pid dobc] [--duration 20] [--repeat 1] [--json FILE]

Each run is made as ``hydrosync compare`` makes it (:func:`hydro_sync_nodes.evaluation.compare.load_comparison`
on S0, :func:`~hydro_sync_nodes.evaluation.compare.plan_runs`), then timed in two parts:
``simulate`` alone (what the comparison's ``wall_s`` column holds) and ``write_run`` of the same
log into a temporary bag. The figure is simulated seconds per wall second (the engine's
real-time factor), without and with the bag. If ``runs/comparison/results.json`` exists, the
wall time of that whole comparison is quoted from its ``info`` (it is not rerun here).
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


def run(controllers: tuple[str, ...] = ('ftsmc', 'pid', 'dobc'), duration: float = 20.0, repeat: int = 1) -> dict[str, Any]:
    from hydro_sync_nodes.bag.export import write_run
    from hydro_sync_nodes.engine.scenario import scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate
    from hydro_sync_nodes.evaluation.compare import load_comparison, plan_runs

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
    return {'scenario': 'S0', 'duration_s': duration, 'dt_s': 0.001, 'n_followers': 3, 'repeat': repeat,
            'by_controller': rows, 'comparison': comparison}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--controllers', nargs='+', default=['ftsmc', 'pid', 'dobc'])
    parser.add_argument('--duration', type=float, default=20.0, help='simulated seconds (default 20)')
    parser.add_argument('--repeat', type=int, default=1, help='runs per controller (median; default 1)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    write_json(args.json, run(tuple(args.controllers), args.duration, args.repeat))
    return 0


if __name__ == '__main__':
    sys.exit(main())
