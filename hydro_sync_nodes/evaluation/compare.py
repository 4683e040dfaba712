"""Controller comparison: every controller on every scenario, one bag per run, one results table.

A comparison is a list of *gain sets* (``spec``: every controller's ``Params`` defaults, i.e.
the values of the specification; or a directory of gain files), a list of scenarios and a list
of controllers. :func:`run_comparison` runs every applicable (gain set, scenario, controller,
seed) combination in the offline engine, writes each run as a bag under ``DIR/bags/`` and
scores it in memory with :func:`~hydro_sync_nodes.evaluation.score.score_trace` (the same
numbers ``hydrosync score`` gives for the bag). A controller whose ``stages`` do not include the
scenario's plant stage is skipped and the skip is recorded.

Seeds: a scenario with measurement noise (any ``nonideal.noise_*`` > 0) runs ``seeds`` times,
with seeds ``seed, seed + 1, ...`` from its own ``seed``; its rows are followed by ``mean`` and
``std`` rows (sample standard deviation, ``ddof = 1``; NaN if any seed's value is NaN). A
deterministic scenario runs once with its own seed.

Results (:func:`write_results`): ``results.csv``, ``results.json`` and ``results.md`` with rows
in a fixed order (gain set, scenario, controller as configured, then seed) and floats printed
with a fixed number of significant digits, so that two comparisons diff line by line.

:func:`tune_gains` is the equal-budget tuning of the comparison config's ``tuning`` section: the
same Latin-hypercube design of multiplicative factors around the spec defaults for every
controller, objective RMSE on one scenario with a fixed seed, subject to one energy cap.
"""
from __future__ import annotations

import copy
import csv
import dataclasses
import io
import json
import math
import multiprocessing
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ..core import metrics
from ..core.controllers import CONTROLLERS, make_params
from ..core.errors import ConfigError
from ..core.plants import plant_class
from ..engine.scenario import Scenario, load_scenario, merge_config, scenario_from_dict
from ..engine.yamlio import dump_yaml, load_yaml_file

__all__ = [
    'CSV_FIELDS',
    'DEFAULT_CONTROLLERS',
    'METRIC_FIELDS',
    'SPEC_GAINS',
    'ComparisonConfig',
    'ComparisonResult',
    'GainSet',
    'RunTask',
    'ScenarioEntry',
    'TuningSpec',
    'bag_name',
    'batches',
    'display_path',
    'execute',
    'execute_batch',
    'format_csv',
    'format_json',
    'format_markdown',
    'gain_set_from_dir',
    'latin_hypercube',
    'load_comparison',
    'merge_results',
    'parse_controllers',
    'plan_runs',
    'read_gain_file',
    'read_results',
    'run_comparison',
    'run_tasks',
    'score_run',
    'summarize',
    'tune_gains',
    'tuning_candidates',
    'write_results',
]

#: Name of the built-in gain set: every controller's ``Params`` defaults (spec values).
SPEC_GAINS = 'spec'
#: Controllers compared by default: every registered law except the feedforward-only reference.
DEFAULT_CONTROLLERS: tuple[str, ...] = tuple(name for name in CONTROLLERS if name != 'nominal')
#: Default number of seeds of a noise-driven scenario.
DEFAULT_SEEDS = 10
#: Metric columns of a results row, in order.
METRIC_FIELDS = ('rmse', 'st1', 'st2', 'st2_max', 'energy_u2', 'energy_l2', 'peak_error', 'events')
#: Columns of ``results.csv``, in order.
CSV_FIELDS = ('gains', 'scenario', 'controller', 'seed', 'stat', 'n', *METRIC_FIELDS, 'wall_s', 'status', 'bag')
#: Column labels (Markdown) and what each column means (``results.md`` and the report).
COLUMN_LABELS = {
    'rmse': 'RMSE',
    'st1': 'ST1 [s]',
    'st2': 'ST2 [s]',
    'st2_max': 'ST2 worst [s]',
    'energy_u2': 'E = ∫u²dt',
    'energy_l2': '‖u‖L2 = √E',
    'peak_error': 'peak \\|e\\|',
    'events': 'events',
    'wall_s': 'wall [s]',
}
COLUMN_HELP = {
    'rmse': 'RMSE of the original tracking error e = x_i - x_0 of the evaluated follower over the whole run',
    'st1': 'initial convergence time (enters and stays in |e| <= eps for T_w before t_d); NaN: not settled',
    'st2': 'recovery time after t_d (first time after t_d the error stays in the band for T_w, minus t_d); '
           'NaN: never settles',
    'st2_max': 'worst ST2 over every disturbance injection instant',
    'energy_u2': 'control energy ∫u²dt of the input that reached the plant (after saturation/rate limit)',
    'energy_l2': 'its square root, the L2 norm of u',
    'peak_error': 'peak |e| at or after t_d',
    'events': 'ETASMC only: final value of the cumulative event counter (updates of the held command)',
    'wall_s': 'wall time of the simulation of the run [s] (bag writing excluded)',
}
_SIGNIFICANT = 6
_MD_FORMAT = {'rmse': '.5f', 'st1': '.3f', 'st2': '.3f', 'st2_max': '.3f', 'energy_u2': '.3f',
              'energy_l2': '.4f', 'peak_error': '.5f', 'events': '.0f', 'wall_s': '.2f'}
RESULTS_FORMAT = 'hydro_sync_comparison/1'

ProgressFn = Callable[[str], None]


# --------------------------------------------------------------------------------------------
# configuration
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ScenarioEntry:
    """One scenario of a comparison.

    Attributes:
        name: label used in rows and bag names (the scenario's ``name`` unless renamed).
        source: the YAML file it came from.
        data: the resolved scenario as plain data (overrides applied; controller replaced per run).
        stage: plant stage (``'position'``, ``'angle'``, ``'arm3'``).
        seeds: seeds to run, ascending.
        noisy: True if the scenario has measurement noise (its seeds differ).
        description: what the scenario is (including what an override changed).
    """

    name: str
    source: str
    data: Mapping[str, Any]
    stage: str
    seeds: tuple[int, ...]
    noisy: bool
    description: str = ''


@dataclass(frozen=True)
class GainSet:
    """Controller gains used for a set of runs.

    Attributes:
        name: label (``'spec'`` for the built-in defaults).
        source: ``'spec'`` or the directory of gain files.
        params: controller name -> parameter overrides (empty: the ``Params`` defaults).
        scenarios: scenario names the set runs on (``None``: all).
        missing: controllers without a gain file in ``source`` (they are skipped with a note).
    """

    name: str
    source: str
    params: Mapping[str, Mapping[str, Any]]
    scenarios: tuple[str, ...] | None = None
    missing: tuple[str, ...] = ()


@dataclass(frozen=True)
class TuningSpec:
    """The equal-budget tuning procedure (comparison config ``tuning`` section).

    Attributes:
        scenario: name of the scenario entry whose RMSE is the objective.
        seed: seed of the objective run.
        budget: candidates per controller, the spec default included (>= 1).
        box: ``(low, high)`` multiplicative range around each spec default (log-uniform).
        sample_seed: seed of the Latin-hypercube design shared by every controller.
        energy_cap: a candidate is feasible only if ``∫u²dt <= energy_cap`` on the objective run.
        gains: controller -> names of the tuned parameters (2-3 main gains).
        out: directory the gain files are written to.
        digits: significant digits of a candidate gain (the file holds exactly what was run).
    """

    scenario: str
    seed: int
    budget: int
    box: tuple[float, float]
    sample_seed: int
    energy_cap: float
    gains: Mapping[str, tuple[str, ...]]
    out: Path
    digits: int = 3


@dataclass(frozen=True)
class ComparisonConfig:
    """A whole comparison: scenarios x controllers x gain sets (see module docstring)."""

    name: str
    description: str
    scenarios: tuple[ScenarioEntry, ...]
    controllers: tuple[str, ...]
    gain_sets: tuple[GainSet, ...]
    seeds: int
    source: str
    tuning: TuningSpec | None = None
    report: Mapping[str, Any] = field(default_factory=dict)

    def scenario(self, name: str) -> ScenarioEntry:
        for s in self.scenarios:
            if s.name == name:
                return s
        raise ConfigError(f'{self.source}: no scenario named {name!r}; have {[s.name for s in self.scenarios]}')


def display_path(path: str | Path) -> str:
    """``path`` relative to the working directory when it lies below it (portable results), else as given."""
    p = Path(path)
    try:
        return p.resolve().relative_to(Path.cwd().resolve()).as_posix()
    except (ValueError, OSError):
        return p.as_posix()


def _is_noisy(sc: Scenario) -> bool:
    s = sc.sensor
    return s.noise_position > 0.0 or s.noise_velocity > 0.0 or s.noise_extra > 0.0


def _entry(path: Path, *, name: str | None = None, description: str | None = None,
           override: Mapping[str, Any] | None = None, duration: float | None = None,
           seeds: int = DEFAULT_SEEDS, where: str | None = None) -> ScenarioEntry:
    """Load one scenario file, apply an override mapping and a duration, and validate it."""
    base = load_scenario(path)
    data = base.resolved()
    label = where or str(path)
    if override:
        data = merge_config(data, dict(override))
    if name is not None:
        data['name'] = name
    if description is not None:
        data['description'] = description
    if duration is not None:
        data['duration'] = float(duration)
    sc = scenario_from_dict(data, label if (override or duration is not None or name) else str(path))
    data = sc.resolved()
    noisy = _is_noisy(sc)
    seed_list = tuple(sc.seed + k for k in range(seeds)) if noisy else (sc.seed,)
    return ScenarioEntry(name=sc.name, source=display_path(path), data=data, stage=str(sc.nominal_plant(0).stage),
                         seeds=seed_list, noisy=noisy, description=sc.description)


def parse_controllers(text: str | Sequence[str] | None, source: str = 'controllers') -> tuple[str, ...] | None:
    """``'a,b'`` or a list -> validated tuple of registered controller names (``'all'``: every one)."""
    if text is None:
        return None
    names = [n.strip() for n in text.split(',')] if isinstance(text, str) else [str(n).strip() for n in text]
    names = [n for n in names if n]
    if not names:
        raise ConfigError(f'{source}: no controller named')
    if names == ['all']:
        return tuple(CONTROLLERS)
    for n in names:
        if n not in CONTROLLERS:
            raise ConfigError(f'{source}: unknown controller {n!r}; expected one of {sorted(CONTROLLERS)}')
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise ConfigError(f'{source}: controller {dup!r} is listed twice')
    return tuple(names)


def read_gain_file(path: Path, controller: str) -> dict[str, Any]:
    """Parameter overrides of ``controller`` from a gain file (``controller:``, ``params:``)."""
    data = load_yaml_file(path)
    if not isinstance(data, Mapping):
        raise ConfigError(f'{path}: a gain file must be a mapping with controller and params')
    name = data.get('controller')
    if name != controller:
        raise ConfigError(f'{path}: controller: expected {controller!r}, got {name!r}')
    params = data.get('params') or {}
    if not isinstance(params, Mapping):
        raise ConfigError(f'{path}: params: must be a mapping, got {params!r}')
    try:
        make_params(controller, params)
    except ConfigError as exc:
        raise ConfigError(f'{path}: params: {exc}') from None
    return dict(params)


def _gain_set(raw: Any, where: str, base_dir: Path, controllers: Sequence[str]) -> GainSet:
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{where}: must be a mapping with name (and dir), got {raw!r}')
    unknown = sorted(set(raw) - {'name', 'dir', 'scenarios', 'description'})
    if unknown:
        raise ConfigError(f'{where}.{unknown[0]}: unknown key')
    name = raw.get('name')
    if not isinstance(name, str) or not name or '/' in name or name.startswith('.'):
        raise ConfigError(f'{where}.name: must be a plain name, got {name!r}')
    scenarios = raw.get('scenarios')
    if scenarios is not None and (not isinstance(scenarios, list) or not all(isinstance(s, str) for s in scenarios)):
        raise ConfigError(f'{where}.scenarios: must be a list of scenario names, got {scenarios!r}')
    if raw.get('dir') is None:
        if name != SPEC_GAINS:
            raise ConfigError(f'{where}.dir: gain set {name!r} needs a directory of gain files')
        return GainSet(name, SPEC_GAINS, {}, tuple(scenarios) if scenarios else None)
    return gain_set_from_dir(name, base_dir / str(raw['dir']), controllers, tuple(scenarios) if scenarios else None)


def gain_set_from_dir(name: str, directory: Path, controllers: Sequence[str],
                      scenarios: tuple[str, ...] | None = None) -> GainSet:
    """Gain set from ``directory/<controller>.yaml`` files; controllers without a file are ``missing``."""
    if not directory.is_dir():
        raise ConfigError(f'{directory}: gain directory not found (`hydrosync tune CONFIG` writes it)')
    params, missing = {}, []
    for c in controllers:
        path = directory / f'{c}.yaml'
        if path.is_file():
            params[c] = read_gain_file(path, c)
        else:
            missing.append(c)
    return GainSet(name, display_path(directory), params, scenarios, tuple(missing))


def _tuning(raw: Any, where: str, base_dir: Path) -> TuningSpec:
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{where}: must be a mapping')
    allowed = {'scenario', 'seed', 'budget', 'box', 'sample_seed', 'energy_cap', 'gains', 'out', 'digits'}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f'{where}.{unknown[0]}: unknown key')

    def number(key: str, default: Any = None, *, integer: bool = False, low: float | None = None) -> Any:
        v = raw.get(key, default)
        if v is None:
            raise ConfigError(f'{where}.{key}: missing required key')
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            raise ConfigError(f'{where}.{key}: must be {"an integer" if integer else "a number"}, got {v!r}')
        if not math.isfinite(float(v)) or (low is not None and v < low):
            raise ConfigError(f'{where}.{key}: must be a finite number >= {low:g}, got {v!r}')
        return v

    box = raw.get('box', [0.25, 4.0])
    if (not isinstance(box, list) or len(box) != 2 or not all(isinstance(b, (int, float)) for b in box)
            or not 0.0 < box[0] <= 1.0 <= box[1]):
        raise ConfigError(f'{where}.box: must be [low, high] with 0 < low <= 1 <= high, got {box!r}')
    gains = raw.get('gains')
    if not isinstance(gains, Mapping) or not gains:
        raise ConfigError(f'{where}.gains: must map controller names to lists of parameter names')
    checked: dict[str, tuple[str, ...]] = {}
    for c, names in gains.items():
        if c not in CONTROLLERS:
            raise ConfigError(f'{where}.gains: unknown controller {c!r}; expected one of {sorted(CONTROLLERS)}')
        fields = {f.name: f for f in dataclasses.fields(CONTROLLERS[c].Params)}
        if not isinstance(names, list) or not 1 <= len(names) <= 3:
            raise ConfigError(f'{where}.gains.{c}: must list 1 to 3 parameter names, got {names!r}')
        for n in names:
            if n not in fields or isinstance(fields[n].default, bool) or not isinstance(fields[n].default, (int, float)):
                raise ConfigError(f'{where}.gains.{c}: {n!r} is not a numeric parameter of {c!r}')
            if not fields[n].default > 0:
                raise ConfigError(f'{where}.gains.{c}: {n!r} has default {fields[n].default}; only gains with a '
                                  f'positive default can be scaled')
        checked[c] = tuple(names)
    scenario = raw.get('scenario')
    if not isinstance(scenario, str):
        raise ConfigError(f'{where}.scenario: must name a scenario entry, got {scenario!r}')
    out = raw.get('out', 'controllers/tuned')
    if not isinstance(out, str):
        raise ConfigError(f'{where}.out: must be a directory path, got {out!r}')
    return TuningSpec(
        scenario=scenario, seed=number('seed', 0, integer=True, low=0), budget=number('budget', 16, integer=True, low=1),
        box=(float(box[0]), float(box[1])), sample_seed=number('sample_seed', 0, integer=True, low=0),
        energy_cap=float(number('energy_cap', low=0.0)) if raw.get('energy_cap') is not None else math.inf,
        gains=checked, out=(base_dir / out), digits=number('digits', 3, integer=True, low=1),
    )


def _is_comparison_file(path: Path) -> bool:
    data = load_yaml_file(path)
    return isinstance(data, Mapping) and 'comparison' in data


def load_comparison(
    paths: Sequence[str | Path],
    *,
    controllers: Sequence[str] | str | None = None,
    seeds: int | None = None,
    duration: float | None = None,
    gains: Sequence[str] | None = None,
) -> ComparisonConfig:
    """Comparison from one comparison YAML (top-level ``comparison:``) or from scenario YAMLs.

    Args:
        paths: one comparison file, or one or more scenario files.
        controllers: override of the controller list (names or ``'a,b'``; ``'all'``: every one).
        seeds: number of seeds of each noise-driven scenario (default: the config's, else 10).
        duration: override of every scenario's duration [s] (short test runs).
        gains: gain sets to run: names of the config's sets, or directories of gain files
            (``'spec'`` is always known). Default: the config's sets, else ``spec``.

    Raises:
        ConfigError: a file is missing or invalid, a controller is unknown, a count is < 1.
    """
    if not paths:
        raise ConfigError('compare needs at least one CONFIG file')
    paths = [Path(p) for p in paths]
    if seeds is not None and (isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1):
        raise ConfigError(f'--seeds must be an integer >= 1, got {seeds!r}')
    if duration is not None and not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f'--duration must be a finite number > 0, got {duration!r}')
    chosen = parse_controllers(controllers, '--controllers')
    kinds = [_is_comparison_file(p) for p in paths]
    if any(kinds):
        if len(paths) != 1:
            raise ConfigError(f'{paths[kinds.index(True)]}: a comparison file must be the only CONFIG')
        return _load_comparison_file(paths[0], chosen, seeds, duration, gains)
    n_seeds = seeds or DEFAULT_SEEDS
    entries = tuple(_entry(p, duration=duration, seeds=n_seeds) for p in paths)
    _check_unique(entries, 'CONFIG')
    ctrl = chosen or DEFAULT_CONTROLLERS
    sets = _resolve_gain_sets(gains, {SPEC_GAINS: GainSet(SPEC_GAINS, SPEC_GAINS, {})}, ctrl, Path('.'), 'gains')
    return ComparisonConfig(name='comparison', description='', scenarios=entries, controllers=ctrl,
                            gain_sets=sets, seeds=n_seeds, source=', '.join(display_path(p) for p in paths))


def _check_unique(entries: Sequence[ScenarioEntry], where: str) -> None:
    names = [e.name for e in entries]
    for n in names:
        if names.count(n) > 1:
            raise ConfigError(f'{where}: two scenarios are named {n!r}; rename one (scenario entry name:)')


def _resolve_gain_sets(requested: Sequence[str] | None, known: Mapping[str, GainSet], controllers: Sequence[str],
                       base_dir: Path, where: str) -> tuple[GainSet, ...]:
    if not requested:
        return tuple(known.values())
    out = []
    for item in requested:
        if item in known:
            out.append(known[item])
        elif item == SPEC_GAINS:
            out.append(GainSet(SPEC_GAINS, SPEC_GAINS, {}))
        else:
            path = Path(item)
            if not path.is_dir():
                raise ConfigError(f'{where}: {item!r} is neither a gain set of the config ({", ".join(known)}) '
                                  f'nor a directory of gain files')
            out.append(gain_set_from_dir(path.name, path, controllers))
    names = [g.name for g in out]
    if len(set(names)) != len(names):
        raise ConfigError(f'{where}: gain set names must differ, got {names}')
    return tuple(out)


def _load_comparison_file(path: Path, controllers: tuple[str, ...] | None, seeds: int | None,
                          duration: float | None, gains: Sequence[str] | None) -> ComparisonConfig:
    doc = load_yaml_file(path)
    raw = doc['comparison']
    where = f'{path}: comparison'
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{where}: must be a mapping')
    extra_top = sorted(set(doc) - {'comparison'})
    if extra_top:
        raise ConfigError(f'{path}: {extra_top[0]}: unknown key')
    allowed = {'name', 'description', 'controllers', 'seeds', 'scenarios', 'gain_sets', 'tuning', 'report'}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f'{where}.{unknown[0]}: unknown key')
    base_dir = path.resolve().parent
    cfg_seeds = raw.get('seeds', DEFAULT_SEEDS)
    if isinstance(cfg_seeds, bool) or not isinstance(cfg_seeds, int) or cfg_seeds < 1:
        raise ConfigError(f'{where}.seeds: must be an integer >= 1, got {cfg_seeds!r}')
    n_seeds = seeds or cfg_seeds
    ctrl = controllers or parse_controllers(raw.get('controllers'), f'{where}.controllers') or DEFAULT_CONTROLLERS
    items = raw.get('scenarios')
    if not isinstance(items, list) or not items:
        raise ConfigError(f'{where}.scenarios: must be a non-empty list of {{file: ...}} entries')
    entries = []
    for k, item in enumerate(items):
        w = f'{where}.scenarios[{k}]'
        if isinstance(item, str):
            item = {'file': item}
        if not isinstance(item, Mapping) or not isinstance(item.get('file'), str):
            raise ConfigError(f'{w}: must be a mapping with file: PATH, got {item!r}')
        bad = sorted(set(item) - {'file', 'name', 'description', 'override'})
        if bad:
            raise ConfigError(f'{w}.{bad[0]}: unknown key')
        override = item.get('override')
        if override is not None and not isinstance(override, Mapping):
            raise ConfigError(f'{w}.override: must be a mapping of scenario keys')
        for key in ('name', 'description'):
            if item.get(key) is not None and not isinstance(item.get(key), str):
                raise ConfigError(f'{w}.{key}: must be a string')
        entries.append(_entry(base_dir / item['file'], name=item.get('name'), description=item.get('description'),
                              override=override, duration=duration, seeds=n_seeds, where=w))
    _check_unique(entries, f'{where}.scenarios')
    raw_sets = raw.get('gain_sets') or [{'name': SPEC_GAINS}]
    if not isinstance(raw_sets, list):
        raise ConfigError(f'{where}.gain_sets: must be a list')
    declared: dict[str, tuple[int, Any]] = {}
    for k, item in enumerate(raw_sets):
        name = item.get('name') if isinstance(item, Mapping) else None
        if name in declared:
            raise ConfigError(f'{where}.gain_sets[{k}].name: {name!r} is used twice')
        if isinstance(item, Mapping):
            scen = item.get('scenarios')
            for s_name in scen if isinstance(scen, list) else ():
                if s_name not in {e.name for e in entries}:
                    raise ConfigError(f'{where}.gain_sets[{k}].scenarios: no scenario named {s_name!r}')
        declared[str(name)] = (k, item)
    wanted = list(gains) if gains else list(declared)
    # only the gain sets that will run are read (a set's directory may not exist before tuning)
    known = {n: _gain_set(item, f'{where}.gain_sets[{k}]', base_dir, ctrl)
             for n, (k, item) in declared.items() if n in wanted}
    sets = _resolve_gain_sets(wanted, known, ctrl, base_dir, '--gains')
    tuning = _tuning(raw['tuning'], f'{where}.tuning', base_dir) if raw.get('tuning') is not None else None
    if tuning is not None and tuning.scenario not in {e.name for e in entries}:
        raise ConfigError(f'{where}.tuning.scenario: no scenario named {tuning.scenario!r}')
    report = raw.get('report') or {}
    if not isinstance(report, Mapping):
        raise ConfigError(f'{where}.report: must be a mapping')
    name = raw.get('name', path.stem)
    return ComparisonConfig(name=str(name), description=str(raw.get('description', '')), scenarios=tuple(entries),
                            controllers=ctrl, gain_sets=sets, seeds=n_seeds, source=display_path(path), tuning=tuning,
                            report=dict(report))


# --------------------------------------------------------------------------------------------
# planning and running
# --------------------------------------------------------------------------------------------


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
                    data = dict(copy.deepcopy(dict(entry.data)))
                    data['controller'] = {'name': c, 'params': copy.deepcopy(dict(gs.params.get(c, {})))}
                    data['seed'] = seed
                    sc = scenario_from_dict(data, f'{entry.source} ({entry.name}, {c}, gains {gs.name})')
                    tasks.append(RunTask(len(tasks), gs.name, entry.name, c, seed, data,
                                         f'bags/{bag_name(entry.name, c, seed, gs.name)}' if bags else None,
                                         _batch_of(sc)))
    return tasks, skipped


def _batch_of(scenario: Scenario) -> str | None:
    """The scenario's batch key, ``None`` if it cannot run in a batch."""
    from ..engine.batch import batch_key

    try:
        return batch_key(scenario)
    except ConfigError:
        return None


def _finite_or_nan(v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f


def score_run(log: Any, scenario: Scenario) -> dict[str, float]:
    """Metrics of the evaluated follower of one run (``METRIC_FIELDS``; ``events`` NaN if none)."""
    from .score import ScoreSettings, score_trace
    from .trace import trace_from_runlog

    m = scenario.metrics
    settings = ScoreSettings(eps=m.eps, t_w=m.t_w, t_d=m.t_d)
    trace = trace_from_runlog(log)
    if len(trace.t) < 2:
        return {k: math.nan for k in METRIC_FIELDS}
    try:
        score = score_trace(trace, settings, [m.follower or 1])
    except ConfigError:  # a diverged run ends in non-finite samples: its metrics are undefined
        return {k: math.nan for k in METRIC_FIELDS}
    s = score.followers[score.evaluated]
    out = {k: float(getattr(s, k)) for k in METRIC_FIELDS if k != 'events'}
    f = log.followers[score.evaluated - 1]
    events = math.nan
    if 'events' in f.diagnostic_names and len(f.diagnostics):
        events = float(f.diagnostics[-1, f.diagnostic_names.index('events')])
    out['events'] = events
    return out


def execute(task: RunTask, out_dir: str | None) -> dict[str, Any]:
    """Simulate one task, write its bag (if any) and return its results row."""
    from ..engine.simulate import simulate

    scenario = scenario_from_dict(task.data, f'{task.scenario}/{task.controller}')
    start = time.perf_counter()
    log = simulate(scenario)
    return _finish(task, scenario, log, time.perf_counter() - start, out_dir)


def execute_batch(tasks: Sequence[RunTask], out_dir: str | None) -> list[dict[str, Any]]:
    """Simulate tasks of one structure as one batch (:mod:`hydro_sync_nodes.engine.batch`); each
    row's ``wall_s`` is its share of the batch's time."""
    from ..engine.batch import simulate_batch

    scenarios = [scenario_from_dict(t.data, f'{t.scenario}/{t.controller}') for t in tasks]
    start = time.perf_counter()
    logs = simulate_batch(scenarios)
    share = (time.perf_counter() - start) / len(tasks)
    return [_finish(t, sc, log, share, out_dir) for t, sc, log in zip(tasks, scenarios, logs)]


def _finish(task: RunTask, scenario: Scenario, log: Any, wall: float, out_dir: str | None) -> dict[str, Any]:
    """Write the run's bag (if any) and return its results row."""
    from ..bag.export import write_run

    status = log.metadata.get('status', 'completed')
    if task.bag is not None and out_dir is not None:
        write_run(log, Path(out_dir) / task.bag)
    row: dict[str, Any] = {'gains': task.gains, 'scenario': task.scenario, 'controller': task.controller,
                           'seed': task.seed, 'stat': 'run', 'n': 1}
    row.update(score_run(log, scenario))
    row.update({'wall_s': wall, 'status': status, 'bag': task.bag or ''})
    return row


BATCH_MAX_RUNS = 24
"""Most runs in one batch (its log holds every step of every run until the batch ends)."""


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


def _execute_item(args: tuple[list[RunTask], str | None]) -> list[tuple[int, dict[str, Any]]]:
    item, out_dir = args
    rows = execute_batch(item, out_dir) if len(item) > 1 else [execute(item[0], out_dir)]
    return [(t.index, row) for t, row in zip(item, rows)]


def run_tasks(tasks: Sequence[RunTask], out_dir: str | None, jobs: int = 1,
              progress: ProgressFn | None = None, *, batch: bool = True) -> list[dict[str, Any]]:
    """Run tasks (``jobs > 1``: a process pool, longest work first); rows come back in plan order.

    With ``batch`` the tasks that can share a batch run as one (same rows, bit for bit: each
    batch lane equals its run alone), the others one by one.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f'--jobs must be an integer >= 1, got {jobs!r}')
    total = len(tasks)
    reported = 0

    def report(row: dict[str, Any]) -> None:
        nonlocal reported
        reported += 1
        if progress is not None:
            progress(f'[{reported}/{total}] {row["gains"]} {row["scenario"]} {row["controller"]} seed {row["seed"]}: '
                     f'RMSE {_fmt_sig(row["rmse"])}, ST2 {_fmt_sig(row["st2"])} s, '
                     f'E {_fmt_sig(row["energy_u2"])} ({row["wall_s"]:.1f} s, {row["status"]})')

    items = batches(tasks) if batch else [[t] for t in tasks]
    done: list[tuple[int, dict[str, Any]]] = []
    if jobs == 1 or len(items) <= 1:
        for item in items:
            for index, row in _execute_item((item, out_dir)):
                done.append((index, row))
                report(row)
    else:
        # longest work first, so that no long item starts last and leaves the other workers idle
        # (a batch of B runs costs about 0.65 + B / 35 runs alone: docs/performance.md, section 5)
        order = sorted(items, key=lambda item: -estimated_cost(item[0]) * (1.0 if len(item) == 1
                                                                            else 0.65 + len(item) / 35.0))
        ctx = multiprocessing.get_context('spawn')
        with ctx.Pool(processes=min(jobs, len(items))) as pool:
            for rows in pool.imap_unordered(_execute_item, [(item, out_dir) for item in order], chunksize=1):
                for index, row in rows:
                    done.append((index, row))
                    report(row)
    done.sort(key=lambda item: item[0])
    return [row for _, row in done]


def estimated_cost(task: RunTask) -> float:
    """Relative cost of a run for scheduling: plant integration steps, physical plants weighted up."""
    sc = scenario_from_dict(task.data, f'{task.scenario}/{task.controller}')
    return sc.n_steps * sc.n_followers * sc.integrator.substeps * plant_class(sc.plant.kind).run_cost


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------


@dataclass
class ComparisonResult:
    """Rows of a comparison and what was skipped.

    Attributes:
        rows: per-run rows (``stat = 'run'``) followed, per seed group, by ``mean`` and ``std`` rows.
        skipped: ``{gains, scenario, controller, reason}`` of every combination not run.
        info: name, config source, command, jobs, total wall time, scenarios, gain sets.
    """

    rows: list[dict[str, Any]]
    skipped: list[dict[str, str]]
    info: dict[str, Any]

    def runs(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r['stat'] == 'run']

    def summary(self) -> list[dict[str, Any]]:
        """One row per (gains, scenario, controller): the run itself, or the mean row (with ``std``)."""
        out = []
        for key, group in _groups(self.rows):
            runs = [r for r in group if r['stat'] == 'run']
            if len(runs) == 1:
                out.append({**runs[0], 'std': None})
            else:
                mean = next(r for r in group if r['stat'] == 'mean')
                std = next(r for r in group if r['stat'] == 'std')
                finite = {k: sum(1 for r in runs if _is_finite(r.get(k))) for k in METRIC_FIELDS}
                out.append({**mean, 'std': std, 'finite': finite})
        return out

    def lookup(self, gains: str, scenario: str, controller: str) -> dict[str, Any] | None:
        for r in self.summary():
            if (r['gains'], r['scenario'], r['controller']) == (gains, scenario, controller):
                return r
        return None


def _is_finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _groups(rows: Iterable[dict[str, Any]]) -> list[tuple[tuple[str, str, str], list[dict[str, Any]]]]:
    out: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        out.setdefault((r['gains'], r['scenario'], r['controller']), []).append(r)
    return list(out.items())


def summarize(run_rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per-run rows plus ``mean`` and ``std`` rows after every group with more than one seed."""
    out: list[dict[str, Any]] = []
    for (gains, scenario, controller), group in _groups(run_rows):
        group = sorted(group, key=lambda r: r['seed'])
        out.extend(group)
        if len(group) < 2:
            continue
        seeds = f'{group[0]["seed"]}-{group[-1]["seed"]}'
        statuses = sorted({r['status'] for r in group})
        status = statuses[0] if len(statuses) == 1 else 'mixed: ' + ', '.join(statuses)
        for stat in ('mean', 'std'):
            row: dict[str, Any] = {'gains': gains, 'scenario': scenario, 'controller': controller, 'seed': seeds,
                                   'stat': stat, 'n': len(group)}
            for k in (*METRIC_FIELDS, 'wall_s'):
                vals = np.array([_finite_or_nan(r.get(k)) for r in group])
                if k == 'events' and np.all(np.isnan(vals)):
                    row[k] = math.nan
                elif stat == 'mean':
                    row[k] = float(np.mean(vals))
                else:
                    row[k] = float(np.std(vals, ddof=1))
            row.update({'status': status, 'bag': ''})
            out.append(row)
    return out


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
) -> ComparisonResult:
    """Run the whole comparison and write its results into ``out_dir`` (see :func:`write_results`).

    Raises:
        ConfigError: ``out_dir`` already holds results or bags and ``overwrite`` is False.
    """
    out = Path(out_dir)
    tasks, skipped = plan_runs(config, bags=bags)
    existing = [p for p in (out / 'bags', *(out / f'results.{ext}' for ext in ('csv', 'json', 'md'))) if p.exists()]
    if existing and not overwrite:
        raise ConfigError(f'output {out} already holds {existing[0].name}; choose another --out or pass --overwrite')
    for p in existing:
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    (out / 'bags').mkdir(parents=True, exist_ok=True)
    if progress is not None:
        for s in skipped:
            progress(f'skipped: {s["controller"]} on {s["scenario"]} ({s["gains"]}): {s["reason"]}')
        progress(f'{len(tasks)} runs, {jobs} job{"s" if jobs != 1 else ""}')
    start, cpu0, load0 = time.perf_counter(), _cpu_seconds(), _load()
    rows = run_tasks(tasks, str(out), jobs, progress, batch=batch)
    wall, cpu, load1 = time.perf_counter() - start, _cpu_seconds() - cpu0, _load()
    info = {
        'name': config.name,
        'description': config.description,
        'config': config.source,
        'out_dir': display_path(out),
        'command': command,
        'jobs': jobs,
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
    if config.tuning is not None:
        t = config.tuning
        info['tuning'] = {'scenario': t.scenario, 'seed': t.seed, 'budget': t.budget, 'box': list(t.box),
                          'sample_seed': t.sample_seed, 'energy_cap': t.energy_cap,
                          'gains': {c: list(v) for c, v in t.gains.items()}, 'out': display_path(t.out),
                          'digits': t.digits}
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


def _fmt_sig(v: Any) -> str:
    """Fixed significant digits; NaN as ``NaN``, missing as empty."""
    if v is None or v == '':
        return ''
    if isinstance(v, str):
        return v
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, int):
        return str(v)
    f = float(v)
    if math.isnan(f):
        return 'NaN'
    if math.isinf(f):
        return 'inf' if f > 0 else '-inf'
    if f == 0.0:
        return '0'
    return f'{f:.{_SIGNIFICANT}g}'


def _json_value(v: Any) -> Any:
    if isinstance(v, float):
        if not math.isfinite(v):
            return None
        return float(f'{v:.{_SIGNIFICANT}g}')
    if isinstance(v, (np.floating, np.integer)):
        return _json_value(v.item())
    if isinstance(v, Mapping):
        return {str(k): _json_value(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_value(x) for x in v]
    return v


def _csv_cell(key: str, row: Mapping[str, Any]) -> str:
    v = row.get(key, '')
    if key == 'events' and isinstance(v, float) and math.isnan(v):
        return ''
    return _fmt_sig(v)


def format_csv(result: ComparisonResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    w.writerow(CSV_FIELDS)
    for r in result.rows:
        w.writerow([_csv_cell(k, r) for k in CSV_FIELDS])
    return buf.getvalue()


def format_json(result: ComparisonResult) -> str:
    payload = {
        'format': RESULTS_FORMAT,
        'info': _json_value(result.info),
        'columns': {k: COLUMN_HELP.get(k, '') for k in CSV_FIELDS if k in COLUMN_HELP},
        'definitions': metrics.METRIC_DEFINITIONS,
        'skipped': result.skipped,
        'rows': [{k: _json_value(r.get(k)) for k in CSV_FIELDS} for r in result.rows],
    }
    return json.dumps(payload, indent=1, allow_nan=False, ensure_ascii=False) + '\n'


def md_cell(key: str, value: Any, std: Any = None, finite: int | None = None, n: int | None = None) -> str:
    """One Markdown cell: fixed decimals per column, ``mean ± std`` for seed groups."""
    if value is None or value == '':
        return '–'
    if key == 'events' and isinstance(value, float) and math.isnan(value):
        return '–'
    fmt = _MD_FORMAT.get(key, '.4g')
    if isinstance(value, float) and math.isnan(value):
        return 'NaN' if finite is None or n is None or finite == 0 else f'NaN ({finite}/{n} finite)'
    text = format(float(value), fmt)
    if std is not None and _is_finite(std):
        text += f' ± {format(float(std), fmt)}'
    return text


def format_markdown(result: ComparisonResult, *, columns: Sequence[str] | None = None, heading_level: int = 2) -> str:
    """Summary tables: one per (gain set, scenario); seed groups as ``mean ± std (n)``."""
    cols = tuple(columns or (*METRIC_FIELDS, 'wall_s'))
    h = '#' * heading_level
    info = result.info
    lines = [f'{h} Results: {info.get("name", "comparison")}', '']
    if info.get('description'):
        lines += [str(info['description']), '']
    lines += [f'Config `{info.get("config", "")}`; {info.get("n_runs", len(result.runs()))} runs with '
              f'{info.get("jobs", 1)} job(s) in {_fmt_minutes(info.get("wall_time_s"))}. '
              'Metrics of the evaluated follower (scenario `metrics.follower`, follower 1); '
              'noise-driven scenarios: mean ± sample std over the seeds.', '']
    summary = result.summary()
    order: list[tuple[str, str]] = []
    for r in summary:
        if (r['gains'], r['scenario']) not in order:
            order.append((r['gains'], r['scenario']))
    scen_info = {s['name']: s for s in info.get('scenarios', [])}
    for gains, scenario in order:
        rows = [r for r in summary if (r['gains'], r['scenario']) == (gains, scenario)]
        desc = scen_info.get(scenario, {}).get('description', '')
        seeds = rows[0]['seed']
        lines += [f'{h}# {scenario}, gains `{gains}`', '']
        if desc:
            lines += [f'{desc} (seed{"s" if isinstance(seeds, str) else ""} {seeds}).', '']
        lines.append('| controller | ' + ' | '.join(COLUMN_LABELS[c] for c in cols) + ' | status |')
        lines.append('|---|' + '---:|' * len(cols) + '---|')
        for r in rows:
            std = r.get('std') or {}
            finite = r.get('finite') or {}
            cells = [md_cell(c, r.get(c), std.get(c) if std else None, finite.get(c), r.get('n')) for c in cols]
            lines.append(f'| {r["controller"]} | ' + ' | '.join(cells) + f' | {r["status"]} |')
        skipped = [s for s in result.skipped if (s['gains'], s['scenario']) == (gains, scenario)]
        if skipped:
            lines += [''] + [f'Skipped: `{s["controller"]}` ({s["reason"]}).' for s in skipped]
        lines.append('')
    orphan = [s for s in result.skipped if (s['gains'], s['scenario']) not in order]
    if orphan:
        lines += [f'{h}# Skipped', ''] + [f'- `{s["controller"]}` on {s["scenario"]} (gains `{s["gains"]}`): '
                                          f'{s["reason"]}' for s in orphan] + ['']
    lines += [f'{h}# Columns', ''] + [f'- **{COLUMN_LABELS[c]}**: {COLUMN_HELP[c]}.' for c in cols] + ['']
    return '\n'.join(lines)


def _fmt_minutes(seconds: Any) -> str:
    if not _is_finite(seconds):
        return '? s'
    s = float(seconds)
    return f'{s:.0f} s ({s / 60:.1f} min)' if s >= 60 else f'{s:.1f} s'


def write_results(result: ComparisonResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``results.csv``, ``results.json`` and ``results.md`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {ext: out / f'results.{ext}' for ext in ('csv', 'json', 'md')}
    paths['csv'].write_text(format_csv(result), encoding='utf-8')
    paths['json'].write_text(format_json(result), encoding='utf-8')
    paths['md'].write_text(format_markdown(result), encoding='utf-8')
    return paths


def read_results(path: str | Path) -> ComparisonResult:
    """Read ``results.json`` (or the directory holding it) back into a :class:`ComparisonResult`.

    Rows get NaN for null metrics, so they format as they were written.

    Raises:
        ConfigError: the file is missing, not JSON or not a comparison results file.
    """
    p = Path(path)
    if p.is_dir():
        p = p / 'results.json'
    try:
        payload = json.loads(p.read_text(encoding='utf-8'))
    except FileNotFoundError:
        raise ConfigError(f'{p}: results file not found') from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f'{p}: not a readable JSON results file ({exc})') from None
    if not isinstance(payload, dict) or payload.get('format') != RESULTS_FORMAT:
        raise ConfigError(f'{p}: not a comparison results file (format must be {RESULTS_FORMAT!r})')
    rows = []
    for r in payload.get('rows', []):
        row = dict(r)
        for k in (*METRIC_FIELDS, 'wall_s'):
            if row.get(k) is None:
                row[k] = math.nan
        rows.append(row)
    info = dict(payload.get('info', {}))
    info['results_path'] = str(p)
    return ComparisonResult(rows, list(payload.get('skipped', [])), info)


def merge_results(results: Sequence[ComparisonResult]) -> ComparisonResult:
    """One result from several (e.g. two gain sets run separately); a repeated row key is refused."""
    if len(results) == 1:
        return results[0]
    rows, skipped, seen = [], [], set()
    for res in results:
        for r in res.rows:
            key = (r['gains'], r['scenario'], r['controller'], str(r['seed']), r['stat'])
            if key in seen:
                raise ConfigError(f'results overlap: {key[0]} {key[1]} {key[2]} seed {key[3]} appears twice')
            seen.add(key)
            rows.append(r)
        skipped.extend(res.skipped)
    info = dict(results[0].info)
    info['wall_time_s'] = sum(float(r.info.get('wall_time_s') or 0.0) for r in results)
    if all(r.info.get('cpu_time_s') is not None for r in results):
        info['cpu_time_s'] = sum(float(r.info['cpu_time_s']) for r in results)
    info['n_runs'] = sum(int(r.info.get('n_runs') or 0) for r in results)
    info['gain_sets'] = [g for r in results for g in r.info.get('gain_sets', [])]
    names = {s['name'] for s in info.get('scenarios', [])}
    for r in results[1:]:
        for s in r.info.get('scenarios', []):
            if s['name'] not in names:
                info.setdefault('scenarios', []).append(s)
                names.add(s['name'])
    return ComparisonResult(rows, skipped, info)


# --------------------------------------------------------------------------------------------
# equal-budget tuning
# --------------------------------------------------------------------------------------------


def latin_hypercube(n: int, dims: int, seed: int) -> np.ndarray:
    """(n, dims) points in [0, 1): one point per stratum of every dimension, strata shuffled."""
    rng = np.random.default_rng(seed)
    u = np.empty((n, dims))
    for d in range(dims):
        u[:, d] = (rng.permutation(n) + rng.random(n)) / n
    return u


def _round_sig(x: float, digits: int) -> float:
    return float(f'{x:.{digits}g}')


def tuning_candidates(spec: TuningSpec, controller: str) -> list[dict[str, float]]:
    """The candidate gains of ``controller``: the spec default first, then the shared design.

    Every controller gets the same unit-cube design (its first ``len(gains)`` columns), mapped
    log-uniformly onto ``[box_low, box_high] x default`` of each tuned gain.
    """
    names = spec.gains[controller]
    defaults = make_params(controller, {})
    lo, hi = spec.box
    dims = max(len(v) for v in spec.gains.values())
    design = latin_hypercube(max(spec.budget - 1, 0), dims, spec.sample_seed) if spec.budget > 1 else np.zeros((0, dims))
    out = [{n: float(getattr(defaults, n)) for n in names}]
    for row in design:
        cand = {}
        for k, n in enumerate(names):
            factor = lo * (hi / lo) ** row[k]
            cand[n] = _round_sig(float(getattr(defaults, n)) * factor, spec.digits)
        out.append(cand)
    return out


def _tuning_task(entry: ScenarioEntry, controller: str, params: Mapping[str, Any], seed: int, index: int) -> RunTask:
    data = dict(copy.deepcopy(dict(entry.data)))
    data['controller'] = {'name': controller, 'params': dict(params)}
    data['seed'] = seed
    scenario = scenario_from_dict(data, f'{entry.source} ({entry.name}, {controller}, tuning)')
    return RunTask(index, 'tuning', entry.name, controller, seed, data, None, _batch_of(scenario))


def tune_gains(
    config: ComparisonConfig,
    *,
    controllers: Sequence[str] | None = None,
    jobs: int = 1,
    out_dir: str | Path | None = None,
    progress: ProgressFn | None = None,
    budget: int | None = None,
) -> dict[str, Any]:
    """Equal-budget tuning (see :class:`TuningSpec`); writes one gain file per controller and ``tuning.csv``.

    Selection: the feasible candidate (run completed, ``∫u²dt <= energy_cap``) with the lowest
    RMSE (ties: lower energy, then earlier candidate). If no candidate is feasible the spec
    default is kept and the file says so.

    Returns:
        ``{'out': dir, 'wall_time_s': s, 'controllers': {name: {'params', 'rmse', 'energy_u2', 'note'}}}``.

    Raises:
        ConfigError: the config has no ``tuning`` section, or a controller has no tuned gains listed.
    """
    spec = config.tuning
    if spec is None:
        raise ConfigError(f'{config.source}: no tuning section; add comparison.tuning to tune gains')
    if budget is not None:
        if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
            raise ConfigError(f'--budget must be an integer >= 1, got {budget!r}')
        spec = dataclasses.replace(spec, budget=budget)
    chosen = tuple(controllers) if controllers else tuple(c for c in config.controllers if c in spec.gains)
    entry = config.scenario(spec.scenario)
    for c in chosen:
        if c not in spec.gains:
            raise ConfigError(f'{config.source}: tuning.gains lists no gains for controller {c!r}')
        if entry.stage not in CONTROLLERS[c].stages:
            raise ConfigError(f'controller {c!r} does not apply to the tuning scenario {entry.name} ({entry.stage})')
    out = Path(out_dir) if out_dir is not None else spec.out
    tasks, owners = [], []
    for c in chosen:
        for k, cand in enumerate(tuning_candidates(spec, c)):
            tasks.append(_tuning_task(entry, c, cand, spec.seed, len(tasks)))
            owners.append((c, k, cand))
    if progress is not None:
        progress(f'tuning {len(chosen)} controllers x {spec.budget} candidates on {entry.name} (seed {spec.seed})')
    start = time.perf_counter()
    rows = run_tasks(tasks, None, jobs, progress)
    wall = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    table = []
    result: dict[str, Any] = {'out': str(out), 'wall_time_s': wall, 'controllers': {}}
    for c in chosen:
        cands = [(k, cand, r) for (cc, k, cand), r in zip(owners, rows) if cc == c]
        feasible = [(k, cand, r) for k, cand, r in cands
                    if r['status'] == 'completed' and _is_finite(r['rmse']) and _is_finite(r['energy_u2'])
                    and r['energy_u2'] <= spec.energy_cap]
        if feasible:
            k, cand, r = min(feasible, key=lambda x: (x[2]['rmse'], x[2]['energy_u2'], x[0]))
            note = f'candidate {k} of {len(cands)} (0 = spec default): lowest RMSE among {len(feasible)} feasible'
        else:
            k, cand, r = cands[0]
            note = f'no candidate met the energy cap {spec.energy_cap:g}; the spec default is kept'
        for kk, cc, rr in cands:
            table.append({'controller': c, 'candidate': kk, **{f'{n}': cc[n] for n in cc},
                          'rmse': rr['rmse'], 'energy_u2': rr['energy_u2'], 'status': rr['status'],
                          'feasible': any(kk == f[0] for f in feasible), 'chosen': kk == k, 'wall_s': rr['wall_s']})
        doc = {
            'controller': c,
            'gain_set': out.name,
            'params': {n: cand[n] for n in spec.gains[c]},
            'tuning': {
                'procedure': 'equal-budget Latin-hypercube search around the spec defaults',
                'objective': f'RMSE of follower 1 on {entry.name} (seed {spec.seed})',
                'constraint': f'run completed and energy E = integral of u^2 dt <= {spec.energy_cap:g}',
                'budget': spec.budget,
                'box': f'[{spec.box[0]:g}, {spec.box[1]:g}] x spec default, log-uniform',
                'sample_seed': spec.sample_seed,
                'spec_default': {n: float(getattr(make_params(c, {}), n)) for n in spec.gains[c]},
                'chosen': note,
                'rmse': _json_value(float(r['rmse'])),
                'energy_u2': _json_value(float(r['energy_u2'])),
                'spec_default_rmse': _json_value(float(cands[0][2]['rmse'])),
                'spec_default_energy_u2': _json_value(float(cands[0][2]['energy_u2'])),
            },
        }
        header = (f'# Gains of {c!r} from `hydrosync tune` (generated; rerun the command instead of editing).\n')
        (out / f'{c}.yaml').write_text(header + dump_yaml(doc), encoding='utf-8')
        result['controllers'][c] = {'params': doc['params'], 'rmse': r['rmse'], 'energy_u2': r['energy_u2'],
                                    'note': note}
    names = sorted({n for row in table for n in row} - {'controller', 'candidate', 'rmse', 'energy_u2', 'status',
                                                          'feasible', 'chosen', 'wall_s'})
    fields = ['controller', 'candidate', *names, 'rmse', 'energy_u2', 'status', 'feasible', 'chosen', 'wall_s']
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    w.writerow(fields)
    for row in table:
        w.writerow([_fmt_sig(row.get(f, '')) for f in fields])
    (out / 'tuning.csv').write_text(buf.getvalue(), encoding='utf-8')
    return result
