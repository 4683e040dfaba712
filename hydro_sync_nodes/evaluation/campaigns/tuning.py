"""Equal-budget gain tuning on Optuna (``hydrosync tune``): the comparison config's ``tuning`` section.

One Optuna study per controller, all in one SQLite storage (``DIR/tuning.db``, study name = the
controller), each with the same sampler (TPE, or random search as the baseline; seed
``sample_seed``), the same trial budget and the same kind of search space: every tuned gain
log-uniform in ``box x`` its spec default, the spec default itself enqueued as trial 0.

Held out by construction: every trial runs on ``train_draws`` *training draws*, the draws numbered
``train_seed, train_seed + 1, ...`` of the comparison's draw spec (initial positions and a
disturbance scale from the stream ``(draws.seed, k)``, noise seed ``k``; :func:`~.config.apply_draw`).
The comparison runs draws ``0 .. count - 1``, which tuning never sees (the config loader rejects
overlapping numbers), so the comparison evaluates the chosen gains on held-out draws.

Objectives, each the mean over the followers and the training draws:

- *error*: ``(RMSE + RMSE_recovery) / 2``, the whole run and the phase from ``t_d`` on (the RMSE
  alone for a run that ends before ``t_d``);
- *energy*: ``∫u²dt``.

``objective: pareto`` minimizes both (two-objective study); the feasible Pareto front of every
study is saved (``pareto.csv``) and plotted (``pareto.png``), and the gains chosen are the front's
lowest error with energy at most ``energy_cap``. ``objective: single`` minimizes the error with
``energy <= energy_cap`` as an Optuna constraint. A trial one of whose runs does not complete (the
engine stops a diverging run where it diverges) is infeasible (constraint ``not_completed`` > 0,
values ``inf``): TPE's constrained mode steers away from it and it is never chosen.

Batch mode: each round asks ``batch_trials`` trials of every study (Optuna's ask/tell; TPE's
constant liar accounts for the trials still pending), runs each controller's trials x draws as one
batch (one numpy pass for all of them, :func:`~.runs.batches`) on the executor, and tells the results.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
import warnings
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ...core.controllers import CONTROLLERS, make_params
from ...core.errors import ConfigError
from ...engine.yamlio import dump_yaml
from ..tables.cells import csv_table, is_finite
from ..tables.formats import json_value
from ..tables.rows import Row
from .config import (TUNING_OBJECTIVES, TUNING_SAMPLERS, ComparisonConfig, DrawSpec,
                     ScenarioEntry, TuningSpec, default_tuned_gains, display_path)
from .executors import Executor, ProcessExecutor
from .runs import ProgressFn, RunTask, alone_note, make_task, run_tasks, runs_alone

__all__ = ['STORAGE_NAME', 'TUNING_GAINS', 'default_tuning', 'describe_executor', 'open_studies', 'plot_pareto', 'training_entry',
           'trial_values', 'tune_gains']

#: Gain-set label of the tuning runs.
TUNING_GAINS = 'tuning'
#: The study database in the output directory.
STORAGE_NAME = 'tuning.db'


def _round_sig(x: float, digits: int) -> float:
    return float(f'{x:.{digits}g}')


def default_tuning(config: ComparisonConfig) -> TuningSpec:
    """The tuning of a config without a ``tuning`` section: its one scenario, the gains of
    :func:`~.config.default_tuned_gains` (each law's ``tuned_gains``), box [1/4, 4], no energy cap, out ``controllers/tuned``.

    Raises:
        ConfigError: the config has more than one scenario (which one to tune on is not clear).
    """
    if len(config.scenarios) != 1:
        raise ConfigError(f'{config.source}: no tuning section; add comparison.tuning or tune on one scenario file')
    return TuningSpec(scenario=config.scenarios[0].name, budget=16, box=(0.25, 4.0), sample_seed=0,
                      energy_cap=math.inf, gains=default_tuned_gains(), out=Path('controllers/tuned'))


def training_entry(config: ComparisonConfig, spec: TuningSpec) -> ScenarioEntry:
    """The tuning scenario with the training draws as its seeds (module docstring).

    A position-stage scenario is drawn with the comparison's draw spec (its defaults without a
    ``draws`` section); any other runs as written with noise seeds ``train_seed, ...``.
    """
    entry = config.scenario(spec.scenario)
    seeds = tuple(range(spec.train_seed, spec.train_seed + spec.train_draws))
    if entry.stage != 'position':
        return dataclasses.replace(entry, seeds=seeds, draws=None)
    draws = config.draws or DrawSpec(count=0)
    return dataclasses.replace(entry, seeds=seeds, draws=draws)


def trial_values(rows: Sequence[Row]) -> dict[str, Any]:
    """The objectives of one trial from its runs (module docstring) and what went wrong, if anything."""
    bad = [r for r in rows if r.status != 'completed' or not is_finite(r['rmse']) or not is_finite(r['energy_u2'])]
    if bad:
        return {'error': math.inf, 'rmse': math.nan, 'rmse_recovery': math.nan, 'energy_u2': math.inf,
                'not_completed': len(bad), 'status': ', '.join(f'{r.status} (draw {r.seed})' for r in bad),
                'wall_s': float(sum(r['wall_s'] for r in rows))}
    errors = [0.5 * (r['rmse'] + r['rmse_recovery']) if is_finite(r['rmse_recovery']) else r['rmse'] for r in rows]
    rec = [r['rmse_recovery'] for r in rows if is_finite(r['rmse_recovery'])]
    return {'error': float(np.mean(errors)), 'rmse': float(np.mean([r['rmse'] for r in rows])),
            'rmse_recovery': float(np.mean(rec)) if rec else math.nan,
            'energy_u2': float(np.mean([r['energy_u2'] for r in rows])), 'not_completed': 0, 'status': 'completed',
            'wall_s': float(sum(r['wall_s'] for r in rows))}


def _procedure(spec: TuningSpec, entry: ScenarioEntry, controller: str) -> dict[str, Any]:
    """What a study was made with; a resumed study must match it."""
    out = {'scenario': entry.name, 'duration': float(entry.data['duration']), 'sampler': spec.sampler,
            'sample_seed': spec.sample_seed, 'objective': spec.objective, 'box': list(spec.box),
            'gains': list(spec.gains[controller]), 'train_draws': spec.train_draws, 'train_seed': spec.train_seed,
            'digits': spec.digits, 'energy_cap': spec.energy_cap if math.isfinite(spec.energy_cap) else None,
            'draws': ({k: v for k, v in dataclasses.asdict(entry.draws).items() if k != 'count'}
                      if entry.draws is not None else None)}
    return json.loads(json.dumps(out))  # as the storage gives it back (lists, not tuples)


def _sampler(spec: TuningSpec) -> Any:
    import optuna

    if spec.sampler == 'random':
        return optuna.samplers.RandomSampler(seed=spec.sample_seed)
    return optuna.samplers.TPESampler(seed=spec.sample_seed, constant_liar=True)


def _storage_url(path: Path) -> str:
    return f'sqlite:///{path.absolute().as_posix()}'


def open_studies(path: Path, spec: TuningSpec, entry: ScenarioEntry, controllers: Sequence[str], *,
                 resume: bool, overwrite: bool = False) -> dict[str, Any]:
    """One Optuna study per controller in the SQLite database ``path`` (created, continued with ``resume``,
    or deleted and created again with ``overwrite``).

    A new study gets the spec default as its first (enqueued) trial. On resume, trials left
    running by an interrupted tuning are marked failed (they do not count against the budget).

    Raises:
        ConfigError: a study exists and neither ``resume`` nor ``overwrite``; ``resume`` and no study
            exists; the stored study was made with another procedure; ``resume`` with ``overwrite``.
    """
    if resume and overwrite:
        raise ConfigError('--resume and --overwrite exclude each other: continue the studies or start them again')
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    url = _storage_url(path)
    existing = set(optuna.study.get_all_study_names(url)) if path.exists() else set()
    studies = {}
    directions = ['minimize', 'minimize'] if spec.objective == 'pareto' else ['minimize']
    for c in controllers:
        procedure = _procedure(spec, entry, c)
        if c in existing and overwrite:
            optuna.delete_study(study_name=c, storage=url)
            existing.discard(c)
        if c in existing and not resume:
            raise ConfigError(f'{display_path(path)} already holds a study of {c!r}; pass --resume to continue '
                              f'it, --overwrite to start it again, or choose another --out')
        if c not in existing and resume:
            raise ConfigError(f'--resume: {display_path(path)} holds no study of {c!r}')
        if c in existing:
            study = optuna.load_study(study_name=c, storage=url, sampler=_sampler(spec))
            stored = study.user_attrs.get('procedure', {})
            for key, value in procedure.items():
                if stored.get(key) != value:
                    raise ConfigError(f'--resume: the study of {c!r} was made with {key} = {stored.get(key)!r}, '
                                      f'not {value!r}')
            for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
                study.tell(t.number, state=optuna.trial.TrialState.FAIL)
            kept = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.WAITING)
            if not any(t.user_attrs.get('spec_default') for t in study.get_trials(deepcopy=False, states=kept)):
                _enqueue_default(study, spec, c)  # its first run was interrupted
        else:
            study = optuna.create_study(storage=url, study_name=c, directions=directions, sampler=_sampler(spec))
            study.set_user_attr('procedure', procedure)
            _enqueue_default(study, spec, c)
        studies[c] = study
    return studies


def _enqueue_default(study: Any, spec: TuningSpec, controller: str) -> None:
    """The spec default as the next trial of ``study``."""
    defaults = make_params(controller, {})
    study.enqueue_trial({n: float(getattr(defaults, n)) for n in spec.gains[controller]},
                        user_attrs={'spec_default': True})


def _complete(study: Any) -> list[Any]:
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def _ask(study: Any, spec: TuningSpec, controller: str) -> tuple[Any, dict[str, float]]:
    """A new trial and the gains it runs (rounded to ``digits``: the gain file holds what ran)."""
    trial = study.ask()
    defaults = make_params(controller, {})
    lo, hi = spec.box
    gains = {}
    for n in spec.gains[controller]:
        d = float(getattr(defaults, n))
        gains[n] = _round_sig(trial.suggest_float(n, lo * d, hi * d, log=True), spec.digits)
    trial.set_user_attr('gains', gains)
    return trial, gains


def _tell(study: Any, trial: Any, spec: TuningSpec, values: Mapping[str, Any]) -> None:
    for k in ('error', 'rmse', 'rmse_recovery', 'energy_u2', 'status', 'wall_s'):
        v = values[k]
        trial.set_user_attr(k, v if isinstance(v, str) or math.isfinite(v) else None)
    trial.set_constraint('not_completed', float(values['not_completed']))
    if spec.objective == 'single' and math.isfinite(spec.energy_cap):
        energy = values['energy_u2']
        trial.set_constraint('energy_over_cap', energy - spec.energy_cap if math.isfinite(energy) else 1.0)
    study.tell(trial, [values['error'], values['energy_u2']] if spec.objective == 'pareto' else values['error'])


def _feasible(trial: Any) -> bool:
    return all(v <= 0.0 for v in trial.constraints.values())


def _selection(study: Any, spec: TuningSpec) -> tuple[Any, str, list[Any]]:
    """The chosen trial, why, and the feasible Pareto front (pareto objective; else empty)."""
    trials = _complete(study)
    default = next(t for t in trials if t.user_attrs.get('spec_default'))
    front = sorted(study.best_trials, key=lambda t: (t.values[1], t.number)) if spec.objective == 'pareto' else []
    pool = front if spec.objective == 'pareto' else [t for t in trials if _feasible(t)]
    within = [t for t in pool if t.user_attrs['energy_u2'] is not None and t.user_attrs['energy_u2'] <= spec.energy_cap]
    cap = f' with energy <= {spec.energy_cap:g}' if math.isfinite(spec.energy_cap) else ''
    if not within:
        return default, (f'no completed trial{cap}; the spec default (trial {default.number}) is kept'), front
    best = min(within, key=lambda t: (t.user_attrs['error'], t.user_attrs['energy_u2'], t.number))
    where = f'on the Pareto front ({len(front)} trials)' if spec.objective == 'pareto' else 'among feasible trials'
    return best, (f'trial {best.number} of {len(trials)} (trial {default.number} = spec default): lowest error '
                  f'{where}{cap}'), front


def plot_pareto(path: Path, fronts: Mapping[str, Mapping[str, Any]], energy_cap: float) -> Path:
    """Error against energy of every feasible trial, the Pareto front and the chosen gains, one panel per controller.

    ``fronts``: controller -> ``{'trials': [(energy, error)], 'front': [(energy, error)],
    'chosen': (energy, error), 'default': (energy, error)}``.
    """
    import matplotlib

    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt

    n = max(len(fronts), 1)
    cols = min(n, 4)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.0 * rows), squeeze=False)
    for ax, (c, f) in zip(axes.flat, fronts.items()):
        if f['trials']:
            ax.scatter(*zip(*f['trials']), s=10, color='0.7', label='feasible trials')
        if f['front']:
            ax.plot(*zip(*f['front']), '-o', ms=4, color='tab:blue', label='Pareto front')
        if f.get('default'):
            ax.plot(*f['default'], 's', ms=7, mfc='none', color='tab:green', label='spec default')
        if f.get('chosen'):
            ax.plot(*f['chosen'], '*', ms=12, color='tab:red', label='chosen')
        if math.isfinite(energy_cap):
            ax.axvline(energy_cap, color='tab:red', lw=0.8, ls='--', label='energy cap')
        ax.set_title(c, fontsize=10)
        ax.set_xlabel('∫u²dt (mean over followers, draws)', fontsize=8)
        ax.set_ylabel('error [position unit]', fontsize=8)
        ax.set_yscale('log')
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[len(fronts):]:
        ax.axis('off')
    handles, labels = axes.flat[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc='lower center', ncol=len(labels), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def tune_gains(
    config: ComparisonConfig,
    *,
    controllers: Sequence[str] | None = None,
    jobs: int = 1,
    out_dir: str | Path | None = None,
    progress: ProgressFn | None = None,
    budget: int | None = None,
    sampler: str | None = None,
    objective: str | None = None,
    train_draws: int | None = None,
    resume: bool = False,
    overwrite: bool = False,
    executor: Executor | None = None,
    batch: bool = True,
    command: str = '',
) -> dict[str, Any]:
    """Equal-budget tuning (module docstring): runs the studies, writes ``DIR/tuning.db``, a gain
    file per controller, ``tuning.csv`` (every trial), and for the pareto objective ``pareto.csv``
    and ``pareto.png``. ``budget``, ``sampler``, ``objective`` and ``train_draws`` override the spec.

    Returns:
        ``{'out', 'storage', 'wall_time_s', 'trials', 'runs', 'pareto_png',
        'controllers': {name: {'params', 'error', 'rmse', 'energy_u2', 'trial', 'note'}}}``.

    Raises:
        ConfigError: no tuning section and more than one scenario, a controller without tuned
            gains or of another stage, a bad override, a study that exists (without ``resume``).
    """
    spec = config.tuning if config.tuning is not None else default_tuning(config)
    if budget is not None:
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
            raise ConfigError(f'--budget must be an integer >= 1, got {budget!r}')
        spec = dataclasses.replace(spec, budget=budget)
    if train_draws is not None:
        if isinstance(train_draws, bool) or not isinstance(train_draws, int) or train_draws < 1:
            raise ConfigError(f'--train-draws must be an integer >= 1, got {train_draws!r}')
        spec = dataclasses.replace(spec, train_draws=train_draws)
    for key, value, choices in (('sampler', sampler, TUNING_SAMPLERS), ('objective', objective, TUNING_OBJECTIVES)):
        if value is not None:
            if value not in choices:
                raise ConfigError(f'--{key} must be one of {", ".join(choices)}, got {value!r}')
            spec = dataclasses.replace(spec, **{key: value})
    spec = dataclasses.replace(spec, gains={**default_tuned_gains(), **spec.gains})  # the section's own first
    entry = config.scenario(spec.scenario)
    chosen = tuple(controllers) if controllers else tuple(c for c in config.controllers if c in spec.gains)
    if not chosen:
        raise ConfigError(f'{config.source}: none of the controllers {", ".join(config.controllers)} has tuned gains')
    for c in chosen:
        if c not in spec.gains:
            raise ConfigError(f'{config.source}: tuning.gains lists no gains for controller {c!r}')
        if entry.stage not in CONTROLLERS[c].stages:
            raise ConfigError(f'controller {c!r} does not apply to the tuning scenario {entry.name} ({entry.stage})')
    train = training_entry(config, spec)
    out = Path(out_dir) if out_dir is not None else spec.out
    out.mkdir(parents=True, exist_ok=True)
    storage = out / STORAGE_NAME
    start = time.perf_counter()
    own = executor is None
    executor = ProcessExecutor(jobs) if own else executor
    where = describe_executor(executor)
    with warnings.catch_warnings():
        warnings.filterwarnings('ignore', module='optuna')
        studies = open_studies(storage, spec, train, chosen, resume=resume, overwrite=overwrite)
        remaining = {c: max(spec.budget - len(_complete(s)), 0) for c, s in studies.items()}
        total_runs = sum(remaining.values()) * spec.train_draws
        if progress is not None:
            progress(f'tuning {len(chosen)} controllers: {spec.budget} trials each ({spec.sampler}, {spec.objective} '
                     f'objective) x {spec.train_draws} training draws on {entry.name}; {total_runs} runs')
            note = alone_note(c for c in chosen if batch and runs_alone(c, entry.data['plant']['kind']))
            if note:
                progress(note)
        runs_done = 0

        def relay(message: str) -> None:
            nonlocal runs_done
            head, sep, rest = message.partition('] ')
            if message.startswith('[') and sep:
                runs_done += 1
                progress(f'[{runs_done}/{total_runs}] {rest}')  # type: ignore[misc]
            else:
                progress(message)  # type: ignore[misc]

        try:
            if own:
                executor.__enter__()  # a process pool kept across the rounds
            while any(remaining.values()):
                asked: list[tuple[str, Any, list[int]]] = []
                tasks: list[RunTask] = []
                for c in chosen:
                    for _ in range(min(spec.batch_trials, remaining[c])):
                        trial, gains = _ask(studies[c], spec, c)
                        idx = []
                        for k in train.seeds:
                            idx.append(len(tasks))
                            tasks.append(make_task(len(tasks), train, c, gains, k, TUNING_GAINS, None,
                                                   f'trial {trial.number}'))
                        asked.append((c, trial, idx))
                    remaining[c] -= min(spec.batch_trials, remaining[c])
                rows = run_tasks(tasks, None, jobs, relay if progress is not None else None, batch=batch,
                                 executor=executor)
                for c, trial, idx in asked:
                    _tell(studies[c], trial, spec, trial_values([rows[i] for i in idx]))
        except BaseException:
            if own:  # an error or Ctrl-C: the queued runs are not waited for
                executor.close(abort=True)
                own = False
            raise
        finally:
            if own:
                executor.close()
        wall = time.perf_counter() - start
        result = _write_outputs(out, storage, spec, train, chosen, wall, where, command)
    result['runs'] = total_runs
    return result


def _write_outputs(out: Path, storage: Path, spec: TuningSpec, train: ScenarioEntry, chosen: Sequence[str],
                   wall: float, where: str, command: str) -> dict[str, Any]:
    """Gain files of ``chosen``; ``tuning.csv`` (and the Pareto files) of every study in ``storage``."""
    import optuna

    url = _storage_url(storage)
    names = sorted(optuna.study.get_all_study_names(url))
    table: list[Row] = []
    pareto: list[Row] = []
    fronts: dict[str, dict[str, Any]] = {}
    result: dict[str, Any] = {'out': str(out), 'storage': str(storage), 'wall_time_s': wall, 'controllers': {},
                              'trials': 0, 'pareto_png': None}
    draws = train.seeds
    for c in names:
        study = optuna.load_study(study_name=c, storage=url)
        proc = study.user_attrs.get('procedure', {})
        c_spec = dataclasses.replace(spec, objective=proc.get('objective', spec.objective),
                                     energy_cap=proc['energy_cap'] if proc.get('energy_cap') is not None else math.inf)
        trials = _complete(study)
        default = next((t for t in trials if t.user_attrs.get('spec_default')), None)
        if default is None:  # a study whose first round never finished (another controller's, not resumed now)
            continue
        best, note, front = _selection(study, c_spec)
        front_ids = {t.number for t in front}
        for t in trials:
            a = t.user_attrs
            table.append(Row('', proc.get('scenario', ''), c, f'{draws[0]}-{draws[-1]}', a.get('status', ''), values={
                'trial': t.number, **a.get('gains', {}), 'error': _num(a.get('error')), 'rmse': _num(a.get('rmse')),
                'rmse_recovery': _num(a.get('rmse_recovery')), 'energy_u2': _num(a.get('energy_u2')),
                'feasible': _feasible(t), 'pareto': t.number in front_ids, 'chosen': t.number == best.number,
                'wall_s': a.get('wall_s')}))
        for t in front:
            a = t.user_attrs
            pareto.append(Row('', proc.get('scenario', ''), c, '', 'completed', values={
                'trial': t.number, **a['gains'], 'error': a['error'], 'energy_u2': a['energy_u2'],
                'chosen': t.number == best.number}))
        if c_spec.objective == 'pareto':
            point = (lambda t: (t.user_attrs['energy_u2'], t.user_attrs['error']))  # noqa: E731
            fronts[c] = {'trials': [point(t) for t in trials if _feasible(t)], 'front': [point(t) for t in front],
                         'chosen': point(best) if _feasible(best) else None,
                         'default': point(default) if _feasible(default) else None}
        result['trials'] += len(trials)
        if c not in chosen:
            continue
        a, d = best.user_attrs, default.user_attrs
        cap = f' <= {spec.energy_cap:g}' if math.isfinite(spec.energy_cap) else ''
        objective = (f'mean over the followers and the {spec.train_draws} training draws on {train.name} of the '
                     f'error (RMSE + RMSE after t_d) / 2, and of the energy E = integral of u^2 dt')
        doc = {
            'controller': c,
            'gain_set': out.name,
            'params': dict(a['gains']),
            'tuning': {
                'procedure': (f'Optuna study, {spec.sampler} sampler (seed {spec.sample_seed}), the same for every '
                              f'controller: {spec.budget} trials, trial 0 the spec default, each gain log-uniform in '
                              f'[{spec.box[0]:g}, {spec.box[1]:g}] x spec default'),
                'objective': objective + (' (two objectives; Pareto front in pareto.csv)'
                                          if spec.objective == 'pareto' else f' (minimized error; energy{cap})'),
                'constraint': f'every training run completes; chosen gains: energy{cap}' if cap
                              else 'every training run completes',
                'train_draws': {'count': spec.train_draws, 'draws': f'{draws[0]}-{draws[-1]}',
                                'held_out': 'the comparison runs draws 0 to count - 1, never used here; its '
                                            'results for these gains are held out'},
                'budget': spec.budget,
                'sampler': spec.sampler,
                'sample_seed': spec.sample_seed,
                'box': f'[{spec.box[0]:g}, {spec.box[1]:g}] x spec default, log-uniform',
                'study': f'{STORAGE_NAME}, study {c!r}',
                'trial': best.number,
                'spec_default': {n: float(getattr(make_params(c, {}), n)) for n in spec.gains[c]},
                'chosen': note,
                'error': json_value(_num(a.get('error'))),
                'rmse': json_value(_num(a.get('rmse'))),
                'energy_u2': json_value(_num(a.get('energy_u2'))),
                'spec_default_error': json_value(_num(d.get('error'))),
                'spec_default_rmse': json_value(_num(d.get('rmse'))),
                'spec_default_energy_u2': json_value(_num(d.get('energy_u2'))),
            },
        }
        header = (f'# Gains of {c!r} from `{command or "hydrosync tune"}` (generated; rerun the command instead of '
                  f'editing).\n# That tuning ({len(chosen)} controller{"s" if len(chosen) != 1 else ""}) took '
                  f'{wall:.0f} s of wall time on {where}.\n')
        (out / f'{c}.yaml').write_text(header + dump_yaml(doc), encoding='utf-8')
        result['controllers'][c] = {'params': doc['params'], 'error': _num(a.get('error')),
                                    'rmse': _num(a.get('rmse')), 'energy_u2': _num(a.get('energy_u2')),
                                    'trial': best.number, 'note': note}
    gains = sorted({n for row in table for n in row.values} - {'trial', 'error', 'rmse', 'rmse_recovery', 'energy_u2',
                                                               'feasible', 'pareto', 'chosen', 'wall_s'})
    fields = ['controller', 'trial', *gains, 'error', 'rmse', 'rmse_recovery', 'energy_u2', 'status', 'feasible',
              'pareto', 'chosen', 'wall_s']
    (out / 'tuning.csv').write_text(csv_table(fields, table), encoding='utf-8')
    if fronts:
        (out / 'pareto.csv').write_text(csv_table(['controller', 'trial', *gains, 'error', 'energy_u2', 'chosen'],
                                                  pareto), encoding='utf-8')
        result['pareto_png'] = str(plot_pareto(out / 'pareto.png', fronts, spec.energy_cap))
    return result


def _num(v: Any) -> float:
    return math.nan if v is None else float(v)


def describe_executor(executor: Executor) -> str:
    """``'2 processes'`` / ``'dask (LocalCluster, 2 workers)'``: where runs ran, for a file header."""
    d = executor.describe()
    if d.get('executor') == 'process':
        return f'{d.get("jobs")} process{"es" if d.get("jobs") != 1 else ""}'
    return f'dask ({d.get("scheduler")}, {d.get("workers")} workers)'
