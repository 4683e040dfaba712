"""``hydrosync compare CONFIG... --out DIR`` and ``hydrosync tune CONFIG``: controller comparison and tuning."""
from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path

from .common import EXIT_FAILURE, EXIT_OK, RunsProgress

__all__ = ['add_parser', 'run', 'run_tune']


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _cores() -> int:
    """Cores this process may run on (affinity and container limits included)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'compare',
        help='run every controller on every scenario and tabulate the paper\'s metrics',
        description='Run every controller on every scenario (a controller whose stages do not include the '
        'plant\'s stage is skipped, with a note), write one bag per run to DIR/bags/'
        '<scenario>__<controller>__seed<k>/ and the results table to DIR/results.{csv,json,md}. CONFIG is '
        'one comparison file (config/comparison.yaml) or one or more scenario files.',
    )
    p.add_argument('configs', nargs='+', type=Path, metavar='CONFIG', help='comparison or scenario YAML file')
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output directory')
    p.add_argument('--controllers', metavar='A,B,...',
                   help='controllers to compare (default: the config\'s, else every one except nominal; '
                   '"all": every registered controller)')
    p.add_argument('--seeds', type=int, metavar='N',
                   help='seeds of each noise-driven scenario (default: the config\'s, else 10)')
    p.add_argument('--gains', metavar='SET[,SET]',
                   help='gain sets to run: names of the config\'s sets ("spec": the Params defaults) or '
                   'directories of gain files (default: every set of the config)')
    p.add_argument('--duration', type=float, metavar='S', help='override every scenario\'s duration [s]')
    p.add_argument('--jobs', type=int, default=_cores(), metavar='N',
                   help='parallel runs (processes); default: the number of cores (%(default)s here); '
                   'results do not depend on it')
    p.add_argument('--overwrite', action='store_true', help='replace the bags and results already in DIR')
    p.add_argument('--no-batch', dest='batch', action='store_false',
                   help='run every run alone (default: runs of one structure as one batch; same results)')
    p.add_argument('--report', type=Path, metavar='FILE',
                   help='also write the paper comparison report (Markdown) and its figures')
    p.add_argument('--figures', type=Path, metavar='DIR', help='figure directory of --report (default: FILE\'s '
                   'directory/figures)')
    p.add_argument('--quiet', action='store_true', help='no progress bar or progress lines')
    p.set_defaults(func=run)

    t = sub.add_parser(
        'tune',
        help='equal-budget gain tuning of every controller (writes gain files)',
        description='Tune every controller listed in the comparison file\'s tuning section by the same '
        'procedure: the same Latin-hypercube design of factors around the spec defaults, objective RMSE on '
        'the tuning scenario, one energy cap. Writes <controller>.yaml and tuning.csv to the tuning.out '
        'directory (or --out).',
    )
    t.add_argument('config', type=Path, metavar='CONFIG', help='comparison YAML file with a tuning section')
    t.add_argument('--out', type=Path, metavar='DIR', help='gain file directory (default: tuning.out)')
    t.add_argument('--controllers', metavar='A,B,...', help='tune only these controllers')
    t.add_argument('--budget', type=int, metavar='N', help='candidates per controller (default: tuning.budget)')
    t.add_argument('--jobs', type=int, default=_cores(), metavar='N',
                   help='parallel runs (processes); default: the number of cores (%(default)s here)')
    t.add_argument('--quiet', action='store_true', help='no progress bar or progress lines')
    t.set_defaults(func=run_tune)


def _split(text: str | None) -> list[str] | None:
    return None if text is None else [s.strip() for s in text.split(',') if s.strip()]


def run(args: argparse.Namespace) -> int:
    from ..core.errors import ConfigError
    from ..evaluation.compare import load_comparison, run_comparison

    if args.jobs < 1:
        raise ConfigError(f'--jobs must be >= 1, got {args.jobs}')
    config = load_comparison(args.configs, controllers=args.controllers, seeds=args.seeds,
                             duration=args.duration, gains=_split(args.gains))
    command = 'hydrosync ' + ' '.join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == ['compare'] else ''
    start = time.perf_counter()
    bar = RunsProgress('compare', quiet=args.quiet)
    try:
        result = run_comparison(config, args.out, jobs=args.jobs, overwrite=args.overwrite,
                                progress=None if args.quiet else bar, command=command, batch=args.batch)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    runs = result.runs()
    print(f'{len(runs)} runs in {wall:.1f} s ({args.jobs} job{"s" if args.jobs != 1 else ""}); '
          f'results: {args.out / "results.md"}, {args.out / "results.csv"}, {args.out / "results.json"}')
    for s in result.skipped:
        print(f'skipped {s["controller"]} on {s["scenario"]} (gains {s["gains"]}): {s["reason"]}')
    bad = [r for r in runs if r.status != 'completed']
    if args.report is not None:
        from ..evaluation.report import generate_report

        paths = generate_report([result], args.report, figures_dir=args.figures, progress=None if args.quiet else _log)
        print(f'report: {paths["report"]}' + ''.join(f', {p}' for p in paths.get('figures', [])))
    if bad:
        for r in bad:
            print(f'run {r.scenario}/{r.controller}/seed {r.seed} ({r.gains}): {r.status}',
                  file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def run_tune(args: argparse.Namespace) -> int:
    from ..core.errors import ConfigError
    from ..evaluation.compare import load_comparison, parse_controllers, tune_gains

    if args.jobs < 1:
        raise ConfigError(f'--jobs must be >= 1, got {args.jobs}')
    config = load_comparison([args.config], gains=['spec'])
    chosen = parse_controllers(args.controllers, '--controllers')
    bar = RunsProgress('tune', quiet=args.quiet)
    try:
        result = tune_gains(config, controllers=chosen, jobs=args.jobs, out_dir=args.out, budget=args.budget,
                            progress=None if args.quiet else bar)
    finally:
        bar.close()
    for name, r in result['controllers'].items():
        gains = ', '.join(f'{k} = {v:g}' for k, v in r['params'].items())
        print(f'{name}: {gains} (RMSE {r["rmse"]:.5f}, E {r["energy_u2"]:.3f}; {r["note"]})')
    print(f'gain files in {result["out"]} ({result["wall_time_s"]:.1f} s)')
    return EXIT_OK
