"""``hydrosync study CONFIG --out DIR``: a Monte Carlo or factorial study (:mod:`..evaluation.campaigns.study`)."""
from __future__ import annotations

import argparse
from pathlib import Path

from .common import EXIT_FAILURE, EXIT_OK, RunsProgress
from .compare import _command, _where, add_executor_arguments, executor_from_args

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'study',
        help='Monte Carlo or factorial study over ranges declared in YAML',
        description='Run a study file (config/studies/example.yaml): every point of its design (Monte Carlo '
        'draws or the factorial product of levels of initial offset, disturbance size, plant parameter factors, '
        'seeds) with every topology and controller. Writes DIR/results.csv (one row per run), DIR/summary.csv '
        '(mean and bootstrap 95 % interval per arm and metric), DIR/study.json, figures and bags.',
    )
    p.add_argument('config', type=Path, metavar='CONFIG', help='study YAML file (top-level study:)')
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output directory')
    p.add_argument('--samples', type=int, metavar='N', help='points of a monte_carlo design (default: the file\'s)')
    p.add_argument('--duration', type=float, metavar='S', help='override the scenario\'s duration [s]')
    add_executor_arguments(p)
    p.add_argument('--no-bags', dest='bags', action='store_false',
                   help='write no bags: only the rows come back from the workers')
    p.add_argument('--no-batch', dest='batch', action='store_false',
                   help='run every run alone (default: runs of one structure as one batch; same results)')
    p.add_argument('--overwrite', action='store_true', help='replace the results already in DIR')
    p.add_argument('--quiet', action='store_true', help='no progress bar or progress lines')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..evaluation.campaigns.study import load_study, run_study

    config = load_study(args.config, samples=args.samples, duration=args.duration)
    bar = RunsProgress('study', quiet=args.quiet)
    try:
        with executor_from_args(args) as executor:
            result = run_study(config, args.out, jobs=args.jobs, executor=executor, bags=args.bags, batch=args.batch,
                               overwrite=args.overwrite, progress=None if args.quiet else bar,
                               command=_command('study'))
    finally:
        bar.close()
    wall = result['wall_time_s']
    print(f'{result["n_runs"]} runs in {wall:.1f} s ({_where(result["executor"])}; '
          f'{result["n_runs"] / wall if wall > 0 else float("nan"):.2f} runs/s); '
          + ', '.join(str(f) for f in result['files']))
    for s in result['summary']:
        if s['metric'] == 'rmse':
            print(f'{s["controller"]} on {s["topology"]}: RMSE {s["mean"]:.5f} [{s["ci_low"]:.5f}, {s["ci_high"]:.5f}] '
                  f'({s["finite"]} of {s["runs"]} runs)')
    if result['failed']:
        print(f'{result["failed"]} runs did not complete (status in results.csv)')
        return EXIT_FAILURE
    return EXIT_OK
