"""Benchmark of the offline scorer (prints figures; not collected by pytest).

Usage::

    .venv/bin/python bench/bench_scorer.py [--duration 20] [--repeat 3] [--json FILE]

Simulates S0 (default 20 s at 1 ms, 3 followers), writes it as a bag into a temporary
directory, then alternates ``--repeat`` times between

(a) ``trace_from_bag`` + ``score_trace`` (the whole of ``hydrosync score`` minus printing), and
(b) rosbags' plain ``Reader`` + ``deserialize_cdr`` of every message of the same bag,

and prints the messages per second of each (best and median of the repeats) and their ratio.
"""
from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
from pathlib import Path

from rosbags.rosbag2 import Reader

from hydro_sync_nodes.bag import jazzy_typestore, write_run
from hydro_sync_nodes.engine.scenario import load_scenario
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag
from hydro_sync_nodes.evaluation.scoring.score import score_trace

S0 = Path(__file__).resolve().parents[1] / 'config' / 'scenarios' / 's0_step_disturbances.yaml'


def ours(path: Path) -> None:
    score_trace(trace_from_bag(path))


def rosbags_deserialize(path: Path) -> int:
    ts = jazzy_typestore()
    n = 0
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            ts.deserialize_cdr(raw, connection.msgtype)
            n += 1
    return n


def timed(fn, *args) -> float:
    start = time.perf_counter()
    fn(*args)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, help='simulated duration [s] (default 20)')
    parser.add_argument('--repeat', type=int, default=3, help='measurements of each reader (default 3)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()

    scenario = load_scenario(S0).replace(duration=args.duration)
    start = time.perf_counter()
    log = simulate(scenario)
    sim_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 's0'
        summary = write_run(log, path)
        n = summary.message_count
        print(f'S0 {args.duration:g} s at {scenario.dt * 1e3:g} ms: simulated in {sim_s:.1f} s; bag of {n} messages, '
              f'{summary.size_bytes / 1e6:.1f} MB')
        counted = rosbags_deserialize(path)  # warm-up of both paths (imports, type caches, page cache)
        assert counted == n, (counted, n)
        ours(path)
        t_ours, t_rosbags = [], []
        for _ in range(args.repeat):
            t_ours.append(timed(ours, path))
            t_rosbags.append(timed(rosbags_deserialize, path))
    figures = {}
    for label, times in (('trace_from_bag + score_trace', t_ours), ('rosbags Reader + deserialize_cdr', t_rosbags)):
        best, median = min(times), statistics.median(times)
        figures[label] = {'seconds': times, 'best_msg_per_s': n / best, 'median_msg_per_s': n / median}
        print(f'{label:<34}: best {best:.3f} s = {n / best:>11,.0f} msg/s, median {median:.3f} s = '
              f'{n / median:>11,.0f} msg/s  (runs: {", ".join(f"{t:.3f}" for t in times)})')
    ratio = min(t_rosbags) / min(t_ours)
    ratio_median = statistics.median(t_rosbags) / statistics.median(t_ours)
    print(f'ratio (ours / rosbags, messages per second): {ratio:.2f}x best, {ratio_median:.2f}x median')
    if args.json:
        payload = {'scenario': 'S0', 'duration_s': args.duration, 'dt_s': scenario.dt, 'messages': n,
                   'bag_bytes': summary.size_bytes, 'repeat': args.repeat, 'figures': figures,
                   'ratio_best': ratio, 'ratio_median': ratio_median, 'python': platform.python_version(),
                   'machine': platform.machine()}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2) + '\n')
        print(f'figures written to {args.json}')


if __name__ == '__main__':
    main()
