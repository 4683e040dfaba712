"""``hydrosync compare CONFIG... --out DIR`` and ``hydrosync tune CONFIG``: controller comparison and tuning."""
from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path

from .common import EXIT_FAILURE, EXIT_OK, RunsProgress

__all__ = ['add_executor_arguments', 'add_parser', 'executor_from_args', 'run', 'run_tune']


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _cores() -> int:
    """Cores this process may run on (affinity and container limits included)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--jobs``, ``--executor``, ``--workers``, ``--scheduler``: where the runs run."""
    p.add_argument('--jobs', type=int, default=_cores(), metavar='N',
                   help='parallel runs of the process executor; default: the number of cores (%(default)s here); '
                   'results do not depend on it')
    p.add_argument('--executor', choices=('process', 'dask'), default='process',
                   help='process: a local process pool (default); dask: a Dask cluster (a LocalCluster of --workers '
                   'workers, or --scheduler); the same rows and bags either way')
    p.add_argument('--workers', type=int, metavar='N',
                   help='workers of the Dask LocalCluster (default: --jobs)')
    p.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                   help='run on an existing Dask cluster (started with `dask scheduler` and `dask worker`); '
                   'with bags, --out must be a path every worker can write')


def executor_from_args(args: argparse.Namespace):
    """The executor the arguments of :func:`add_executor_arguments` ask for (a context manager)."""
    from ..core.errors import ConfigError
    from ..evaluation.campaigns.executors import make_executor

    if args.jobs < 1:
        raise ConfigError(f'--jobs must be >= 1, got {args.jobs}')
    if args.executor != 'dask' and args.workers is not None:
        raise ConfigError('--workers needs --executor dask')
    if args.scheduler is not None and args.executor != 'dask':
        raise ConfigError('--scheduler needs --executor dask')
    return make_executor(args.executor, jobs=args.jobs, scheduler=args.scheduler, n_workers=args.workers)


def _command(name: str) -> str:
    return 'hydrosync ' + ' '.join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[1:2] == [name] else ''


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
    add_executor_arguments(p)
    p.add_argument('--no-bags', dest='bags', action='store_false',
                   help='write no bags: only the rows come back from the workers')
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
        help='equal-budget gain tuning of every controller on Optuna (writes gain files)',
        description='Tune every controller listed in the tuning section (a scenario file: every position-stage '
        'law) by the same procedure: one Optuna study per controller with the same sampler, seed and trial '
        'budget, each gain log-uniform around its spec default, trial 0 the spec default; objectives the '
        'tracking error over all followers and the recovery phase and the energy, averaged over training draws '
        'that the comparison never runs. Writes DIR/tuning.db (SQLite; --resume continues it), '
        '<controller>.yaml, tuning.csv and, for the pareto objective, pareto.csv and pareto.png.',
    )
    t.add_argument('config', type=Path, metavar='CONFIG', help='comparison YAML with a tuning section, or one '
                   'scenario file')
    t.add_argument('--out', type=Path, metavar='DIR', help='study and gain file directory (default: tuning.out)')
    t.add_argument('--controllers', metavar='A,B,...', help='tune only these controllers')
    t.add_argument('--budget', type=int, metavar='N', help='trials per controller (default: tuning.budget)')
    t.add_argument('--sampler', choices=('tpe', 'random'), help='Optuna sampler (default: tuning.sampler, tpe); '
                   'random is the baseline that shows what the tuner adds')
    t.add_argument('--objective', choices=('pareto', 'single'),
                   help='pareto: error and energy, Pareto front saved; single: error with the energy cap '
                   '(default: tuning.objective, pareto)')
    t.add_argument('--train-draws', type=int, metavar='N', help='training draws per trial (default: '
                   'tuning.train_draws)')
    t.add_argument('--duration', type=float, metavar='S', help='override the scenario\'s duration [s]')
    t.add_argument('--resume', action='store_true', help='continue the studies in DIR/tuning.db up to the budget')
    t.add_argument('--overwrite', action='store_true',
                   help='start the studies in DIR/tuning.db again (their trials are deleted)')
    t.add_argument('--no-batch', dest='batch', action='store_false',
                   help='run every run alone (default: the trials of a round as one batch per controller)')
    add_executor_arguments(t)
    t.add_argument('--quiet', action='store_true', help='no progress bar or progress lines')
    t.set_defaults(func=run_tune)


def _split(text: str | None) -> list[str] | None:
    return None if text is None else [s.strip() for s in text.split(',') if s.strip()]


def run(args: argparse.Namespace) -> int:
    from ..evaluation.campaigns.compare import load_comparison, run_comparison

    config = load_comparison(args.configs, controllers=args.controllers, seeds=args.seeds,
                             duration=args.duration, gains=_split(args.gains))
    start = time.perf_counter()
    bar = RunsProgress('compare', quiet=args.quiet)
    try:
        with executor_from_args(args) as executor:
            where = executor.describe()
            result = run_comparison(config, args.out, jobs=args.jobs, overwrite=args.overwrite, bags=args.bags,
                                    progress=None if args.quiet else bar, command=_command('compare'),
                                    batch=args.batch, executor=executor)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    runs = result.runs()
    print(f'{len(runs)} runs in {wall:.1f} s ({_where(where)}); '
          f'results: {args.out / "results.md"}, {args.out / "results.csv"}, {args.out / "results.json"}')
    for s in result.skipped:
        print(f'skipped {s["controller"]} on {s["scenario"]} (gains {s["gains"]}): {s["reason"]}')
    for note in result.info.get('notes', []):
        print(note)
    bad = [r for r in runs if r.status != 'completed']
    if args.report is not None:
        from ..evaluation.paper.report import generate_report

        # from the results file just written, as `hydrosync report` reads it: the same figures either way
        paths = generate_report([args.out / 'results.json'], args.report, figures_dir=args.figures,
                                progress=None if args.quiet else _log)
        print(f'report: {paths["report"]}' + ''.join(f', {p}' for p in paths.get('figures', [])))
    if bad:
        for r in bad:
            print(f'run {r.scenario}/{r.controller}/seed {r.seed} ({r.gains}): {r.status}',
                  file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_OK


def _where(d: dict) -> str:
    if d.get('executor') == 'process':
        return f'{d["jobs"]} job{"s" if d["jobs"] != 1 else ""}'
    return f'dask, {d.get("scheduler")}, {d.get("workers")} workers'


def run_tune(args: argparse.Namespace) -> int:
    from ..evaluation.campaigns.compare import display_path, load_comparison, parse_controllers, tune_gains

    config = load_comparison([args.config], gains=['spec'], duration=args.duration)
    chosen = parse_controllers(args.controllers, '--controllers')
    bar = RunsProgress('tune', quiet=args.quiet)
    try:
        with executor_from_args(args) as executor:
            result = tune_gains(config, controllers=chosen, jobs=args.jobs, out_dir=args.out, budget=args.budget,
                                sampler=args.sampler, objective=args.objective, train_draws=args.train_draws,
                                resume=args.resume, overwrite=args.overwrite, executor=executor,
                                batch=args.batch,
                                command=_command('tune'), progress=None if args.quiet else bar)
    finally:
        bar.close()
    for name, r in result['controllers'].items():
        gains = ', '.join(f'{k} = {v:g}' for k, v in r['params'].items())
        print(f'{name}: {gains} (error {r["error"]:.5f}, E {r["energy_u2"]:.3f}; {r["note"]})')
    wall = result['wall_time_s']
    print(f'study {display_path(result["storage"])}, gain files in {display_path(result["out"])}'
          + (f', Pareto fronts {display_path(result["pareto_png"])}' if result['pareto_png'] else '')
          + f' ({result["runs"]} runs in {wall:.1f} s)')
    return EXIT_OK
