"""The comparison config: which scenarios, controllers, gain sets and seeds a comparison runs.

A comparison is a list of *gain sets* (``spec``: every controller's ``Params`` defaults, i.e.
the values of the specification; or a directory of gain files), a list of scenarios and a list
of controllers, read from one comparison YAML (top-level ``comparison:``) or from scenario YAMLs
by :func:`load_comparison` and validated there (a bad key or value fails before anything runs).

Seeds: a scenario with measurement noise (any ``nonideal.noise_*`` > 0) runs ``seeds`` times,
with seeds ``seed, seed + 1, ...`` from its own ``seed``. A deterministic scenario runs once with
its own seed.

Draws (comparison config ``draws``): what the paper did not state is drawn instead of assumed.
Draw ``k`` (``k = 0 .. count - 1``, the row's ``seed``) of a position-stage scenario gives every
follower an initial position uniform in ``initial_positions`` and scales every disturbance level
(or amplitude) by one factor uniform in ``disturbance_scale``, from the random stream
``(draws.seed, k)``, and uses ``k`` as the noise seed: draw ``k`` is the same for every scenario
and controller, so the methods are compared on the same draws. A scenario entry with
``draws: false`` runs as written (once, or over its seeds if it is noisy).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ...core.controllers import CONTROLLERS, default_controllers, make_params
from ...core.controllers.base import gain_file_path
from ...core.errors import ConfigError, did_you_mean, reject_unknown_keys
from ...engine.scenario import Scenario, load_scenario, merge_config, scenario_from_dict
from ...engine.yamlio import load_yaml_file

__all__ = [
    'DEFAULT_SEEDS',
    'DrawSpec',
    'apply_draw',
    'SPEC_GAINS',
    'ComparisonConfig',
    'GainSet',
    'ScenarioEntry',
    'TUNING_OBJECTIVES',
    'TUNING_SAMPLERS',
    'TuningSpec',
    'default_tuned_gains',
    'display_path',
    'gain_set_from_dir',
    'load_comparison',
    'parse_controllers',
    'read_gain_file',
]

#: Name of the built-in gain set: every controller's ``Params`` defaults (spec values).
SPEC_GAINS = 'spec'
#: Default number of seeds of a noise-driven scenario.
DEFAULT_SEEDS = 10


@dataclass(frozen=True)
class DrawSpec:
    """The draws of what the paper lost (module docstring).

    Attributes:
        count: draws per scenario (>= 1).
        seed: seed of the draws' random streams.
        initial_positions: ``(low, high)`` of each follower's initial position [position unit].
        disturbance_scale: ``(low, high)`` of the factor on every disturbance level or amplitude.
    """

    count: int
    seed: int = 0
    initial_positions: tuple[float, float] = (-0.25, 0.25)
    disturbance_scale: tuple[float, float] = (0.75, 1.25)


def apply_draw(data: Mapping[str, Any], spec: DrawSpec, k: int) -> dict[str, Any]:
    """The resolved scenario ``data`` with draw ``k`` applied (a new mapping)."""
    import numpy as np

    out = dict(data)
    rng = np.random.default_rng((spec.seed, k))
    plant = dict(out['plant'])
    n, nj = len(plant['initial_positions']), len(plant['initial_positions'][0])
    plant['initial_positions'] = rng.uniform(*spec.initial_positions, size=(n, nj)).round(6).tolist()
    plant['initial_velocities'] = [[0.0] * nj for _ in range(n)]
    out['plant'] = plant
    factor = float(rng.uniform(*spec.disturbance_scale))
    dist = dict(out['disturbance'])
    if 'levels' in dist:
        dist['levels'] = [round(v * factor, 9) for v in dist['levels']]
    if 'amplitude' in dist:
        amp = dist['amplitude']
        dist['amplitude'] = [round(v * factor, 9) for v in amp] if isinstance(amp, list) else round(amp * factor, 9)
    out['disturbance'] = dist
    out['seed'] = k
    return out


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
        draws: the draws it runs over (``seeds`` are then the draw numbers); None: as written.
    """

    name: str
    source: str
    data: Mapping[str, Any]
    stage: str
    seeds: tuple[int, ...]
    noisy: bool
    description: str = ''
    draws: DrawSpec | None = None

    def run_data(self, seed: int) -> dict[str, Any]:
        """The scenario of the run with ``seed`` (draw ``seed`` where the entry has draws)."""
        if self.draws is not None:
            return apply_draw(self.data, self.draws, seed)
        return {**self.data, 'seed': seed}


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


def default_tuned_gains() -> dict[str, tuple[str, ...]]:
    """Tuned gains of every law that declares them (``Controller.tuned_gains``), for a config that names none."""
    return {name: cls.tuned_gains for name, cls in CONTROLLERS.items() if cls.tuned_gains}


#: Samplers of the tuning studies: Optuna's TPE, and random search as the baseline.
TUNING_SAMPLERS = ('tpe', 'random')
#: Tuning objectives: ``pareto`` (tracking error and energy, two objectives), ``single`` (error, energy capped).
TUNING_OBJECTIVES = ('pareto', 'single')


@dataclass(frozen=True)
class TuningSpec:
    """The equal-budget tuning procedure (comparison config ``tuning`` section; :mod:`.tuning`).

    Attributes:
        scenario: name of the scenario entry the objective runs on.
        budget: trials per controller, the spec default (trial 0) included (>= 1).
        box: ``(low, high)`` multiplicative range around each spec default (log-uniform).
        sample_seed: seed of the sampler, the same for every controller.
        energy_cap: chosen gains must have ``∫u²dt <= energy_cap`` (mean over the training draws).
        gains: controller -> names of the tuned parameters (2-3 main gains).
        out: directory the study database and the gain files are written to.
        digits: significant digits of a tried gain (the file holds exactly what was run).
        train_draws: training draws every trial runs (the objective is their mean).
        train_seed: number of the first training draw: draws ``train_seed, train_seed + 1, ...``
            of the comparison's draw spec, disjoint from the comparison's draws ``0 .. count - 1``.
        sampler: ``'tpe'`` or ``'random'`` (:data:`TUNING_SAMPLERS`).
        objective: ``'pareto'`` or ``'single'`` (:data:`TUNING_OBJECTIVES`).
        batch_trials: trials asked of each study at once and run as one batch.
    """

    scenario: str
    budget: int
    box: tuple[float, float]
    sample_seed: int
    energy_cap: float
    gains: Mapping[str, tuple[str, ...]]
    out: Path
    digits: int = 3
    train_draws: int = 4
    train_seed: int = 1000
    sampler: str = 'tpe'
    objective: str = 'pareto'
    batch_trials: int = 4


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
    draws: DrawSpec | None = None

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
           seeds: int = DEFAULT_SEEDS, where: str | None = None, draws: DrawSpec | None = None) -> ScenarioEntry:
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
    stage = str(sc.nominal_plant(0).stage)
    if draws is not None and stage == 'position':
        for k in range(draws.count):  # every draw must be a valid scenario
            scenario_from_dict(apply_draw(data, draws, k), f'{label} (draw {k})')
        return ScenarioEntry(name=sc.name, source=display_path(path), data=data, stage=stage,
                             seeds=tuple(range(draws.count)), noisy=noisy, description=sc.description, draws=draws)
    seed_list = tuple(sc.seed + k for k in range(seeds)) if noisy else (sc.seed,)
    return ScenarioEntry(name=sc.name, source=display_path(path), data=data, stage=stage,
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
        try:
            CONTROLLERS.lookup(n)
        except ConfigError as exc:
            raise ConfigError(f'{source}: {exc}') from None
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
    reject_unknown_keys(raw, {'name', 'dir', 'scenarios', 'description'}, where)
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
    """Gain set from ``directory/<controller>.yaml`` files, else the law's own tuned gains
    (``Controller.gain_file``); controllers with neither are ``missing``."""
    if not directory.is_dir():
        raise ConfigError(f'{directory}: gain directory not found (`hydrosync tune CONFIG` writes it)')
    params, missing = {}, []
    for c in controllers:
        path = directory / f'{c}.yaml'
        if not path.is_file():
            path = gain_file_path(CONTROLLERS[c]) or path
        if path.is_file():
            params[c] = read_gain_file(path, c)
        else:
            missing.append(c)
    return GainSet(name, display_path(directory), params, scenarios, tuple(missing))


def _tuning(raw: Any, where: str, base_dir: Path) -> TuningSpec:
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{where}: must be a mapping')
    allowed = {'scenario', 'budget', 'box', 'sample_seed', 'energy_cap', 'gains', 'out', 'digits', 'train_draws',
               'train_seed', 'sampler', 'objective', 'batch_trials'}
    if 'seed' in raw:
        raise ConfigError(f"{where}: unknown key 'seed' (the objective runs on training draws: train_seed, "
                          'train_draws)')
    reject_unknown_keys(raw, allowed, where)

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
        try:
            CONTROLLERS.lookup(c)
        except ConfigError as exc:
            raise ConfigError(f'{where}.gains: {exc}') from None
        fields = {f.name: f for f in dataclasses.fields(CONTROLLERS[c].Params)}
        if not isinstance(names, list) or not 1 <= len(names) <= 3:
            raise ConfigError(f'{where}.gains.{c}: must list 1 to 3 parameter names, got {names!r}')
        for n in names:
            if n not in fields or isinstance(fields[n].default, bool) or not isinstance(fields[n].default, (int, float)):
                suggestion = '' if n in fields else did_you_mean(n, fields)
                raise ConfigError(f'{where}.gains.{c}: {n!r} is not a numeric parameter of {c!r}{suggestion}')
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
    for key, choices, default in (('sampler', TUNING_SAMPLERS, 'tpe'), ('objective', TUNING_OBJECTIVES, 'pareto')):
        if raw.get(key, default) not in choices:
            raise ConfigError(f'{where}.{key}: must be one of {", ".join(choices)}, got {raw.get(key)!r}')
    return TuningSpec(
        scenario=scenario, budget=number('budget', 16, integer=True, low=1),
        box=(float(box[0]), float(box[1])), sample_seed=number('sample_seed', 0, integer=True, low=0),
        energy_cap=float(number('energy_cap', low=0.0)) if raw.get('energy_cap') is not None else math.inf,
        gains=checked, out=(base_dir / out), digits=number('digits', 3, integer=True, low=1),
        train_draws=number('train_draws', 4, integer=True, low=1), train_seed=number('train_seed', 1000, integer=True,
                                                                                     low=0),
        sampler=raw.get('sampler', 'tpe'), objective=raw.get('objective', 'pareto'),
        batch_trials=number('batch_trials', 4, integer=True, low=1),
    )


def _is_comparison_file(path: Path) -> bool:
    """True for a mapping with ``comparison``, or with only a misspelling of it (reported when it loads)."""
    data = load_yaml_file(path)
    if not isinstance(data, Mapping):
        return False
    return 'comparison' in data or (len(data) == 1 and bool(did_you_mean(next(iter(data)), ['comparison'])))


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
    ctrl = chosen or default_controllers()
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
    reject_unknown_keys(doc, {'comparison'}, str(path))
    raw = doc['comparison']
    where = f'{path}: comparison'
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{where}: must be a mapping')
    reject_unknown_keys(raw, {'name', 'description', 'controllers', 'seeds', 'scenarios', 'gain_sets', 'tuning',
                              'report', 'draws'}, where)
    base_dir = path.resolve().parent
    cfg_seeds = raw.get('seeds', DEFAULT_SEEDS)
    if isinstance(cfg_seeds, bool) or not isinstance(cfg_seeds, int) or cfg_seeds < 1:
        raise ConfigError(f'{where}.seeds: must be an integer >= 1, got {cfg_seeds!r}')
    n_seeds = seeds or cfg_seeds
    draw_spec = _draws(raw.get('draws'), f'{where}.draws', seeds)
    ctrl = controllers or parse_controllers(raw.get('controllers'), f'{where}.controllers') or default_controllers()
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
        reject_unknown_keys(item, {'file', 'name', 'description', 'override', 'draws'}, w)
        override = item.get('override')
        if override is not None and not isinstance(override, Mapping):
            raise ConfigError(f'{w}.override: must be a mapping of scenario keys')
        for key in ('name', 'description'):
            if item.get(key) is not None and not isinstance(item.get(key), str):
                raise ConfigError(f'{w}.{key}: must be a string')
        if not isinstance(item.get('draws', True), bool):
            raise ConfigError(f'{w}.draws: must be true or false')
        entries.append(_entry(base_dir / item['file'], name=item.get('name'), description=item.get('description'),
                              override=override, duration=duration, seeds=n_seeds, where=w,
                              draws=draw_spec if item.get('draws', True) else None))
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
    if tuning is not None and draw_spec is not None and tuning.train_seed < draw_spec.count:
        raise ConfigError(f'{where}.tuning.train_seed: {tuning.train_seed} < draws.count {draw_spec.count}: the '
                          f'training draws must not be the comparison\'s draws 0-{draw_spec.count - 1}')
    if tuning is not None:  # the same for noise seeds: what the comparison runs is held out
        entry = next(e for e in entries if e.name == tuning.scenario)
        shared = sorted(set(range(tuning.train_seed, tuning.train_seed + tuning.train_draws)) & set(entry.seeds))
        if shared and entry.noisy:
            raise ConfigError(f'{where}.tuning.train_seed: the training seeds {tuning.train_seed}-'
                              f'{tuning.train_seed + tuning.train_draws - 1} include seed {shared[0]} of the '
                              f'comparison\'s {entry.name}; start them at {max(entry.seeds) + 1} or above')
    report = raw.get('report') or {}
    if not isinstance(report, Mapping):
        raise ConfigError(f'{where}.report: must be a mapping')
    name = raw.get('name', path.stem)
    return ComparisonConfig(name=str(name), description=str(raw.get('description', '')), scenarios=tuple(entries),
                            controllers=ctrl, gain_sets=sets, seeds=n_seeds, source=display_path(path), tuning=tuning,
                            report=dict(report), draws=draw_spec)


def _draws(raw: Any, where: str, count: int | None) -> DrawSpec | None:
    """The ``draws`` section (``count`` from ``--seeds`` when given)."""
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{where}: must be a mapping with count (and seed, initial_positions, disturbance_scale)')
    reject_unknown_keys(raw, {'count', 'seed', 'initial_positions', 'disturbance_scale'}, where)
    n = raw.get('count')
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f'{where}.count: must be an integer >= 1, got {n!r}')
    seed = raw.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f'{where}.seed: must be an integer >= 0, got {seed!r}')

    def span(key: str, default: tuple[float, float], low_bound: float) -> tuple[float, float]:
        v = raw.get(key, list(default))
        if (not isinstance(v, list) or len(v) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                                              and math.isfinite(x) for x in v)
                or not low_bound <= v[0] <= v[1]):
            raise ConfigError(f'{where}.{key}: must be [low, high] with {low_bound:g} <= low <= high, got {v!r}')
        return float(v[0]), float(v[1])

    return DrawSpec(count=count or n, seed=seed, initial_positions=span('initial_positions', (-0.25, 0.25), -math.inf),
                    disturbance_scale=span('disturbance_scale', (0.75, 1.25), 0.0))
