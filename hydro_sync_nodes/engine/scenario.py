"""Scenario configs: YAML -> one frozen, validated :class:`Scenario` that fully determines a run.

Every error is a one-line :class:`~hydro_sync_nodes.core.errors.ConfigError` naming the file
and the key (``s0.yaml: plant.params.mass: must be a number, got 'heavy'``). An unknown key is
named with the nearest valid key (``s0.yaml: nonideal: unknown key 'saturatoin' (did you mean
'saturation'?)``), also when it stands for a missing required one. A scenario may start from
another with ``base: other.yaml`` (path relative to the file); mappings are merged key by key
(a mapping with a different ``kind`` replaces the base one whole), everything else is replaced.
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..core import graph as graph_mod
from ..core.controllers import CONTROLLERS, make_params
from ..core.disturbances import Disturbance, NoDisturbance, SinusoidDisturbance, StepDisturbance
from ..core.errors import ConfigError, did_you_mean
from ..core.integrators import METHODS
from ..core.leader_estimator import MODES as ESTIMATOR_MODES, LeaderEstimatorSpec
from ..core.links import LinkFault, LinkSchedule
from ..core.neighbours import ESTIMATES, NeighbourAccelerationSpec
from ..core.nonideal import ActuatorSpec, SensorSpec
from ..core.plants import PLANTS, make_plant
from ..core.plants.base import Plant
from ..core.references import MultiStep, Reference, Sinusoid
from ..core.types import LocalGraph
from .hardware import HardwareSpec
from .step import RealtimeSpec
from .yamlio import dump_yaml, load_yaml_file

__all__ = ['NEIGHBOUR_DATA_RULES', 'Scenario', 'load_scenario', 'load_topology', 'scenario_from_dict']

NEIGHBOUR_DATA_RULES = ('previous_step', 'same_step')
_TOP_KEYS = ('name', 'description', 'duration', 'dt', 'seed', 'neighbour_data', 'neighbour_acceleration', 'integrator',
             'topology', 'plant', 'offsets', 'perturbation', 'reference', 'disturbance', 'nonideal', 'controller',
             'metrics', 'links', 'realtime', 'leader_estimator', 'hardware')
_PLANT_KEYS = ('kind', 'params', 'initial_positions', 'initial_velocities', 'heterogeneity')
MAX_STEPS = 50_000_000
_REQUIRED = object()


class _Section:
    """Typed, strict access to one mapping of a config file.

    A key nobody asked for is reported by :meth:`done` with the nearest key that was asked for;
    a missing required key is reported as the misspelling of it when one is present.
    ``accepts`` names keys of the section that are read after a required one, so that a key
    close to a missing one (``initial_velocities`` beside a missing ``initial_positions``) is
    not taken for its misspelling.
    """

    def __init__(self, data: Any, where: str, file: str, accepts: tuple[str, ...] = ()) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(f'{file}: {where or "top level"}: must be a mapping, got {_show(data)}')
        self.data = data
        self.where = where
        self.file = file
        self.accepts = frozenset(accepts)
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        name = name if name.isprintable() else repr(name)  # a key with a newline must not break the one-line error
        return f'{self.where}.{name}' if self.where else name

    def fail(self, name: str, message: str) -> ConfigError:
        return ConfigError(f'{self.file}: {self.key(name)}: {message}')

    def unknown(self, key: Any, suggestion: str) -> ConfigError:
        """``FILE: SECTION: unknown key 'KEY' (did you mean ...?)``; repr keeps an unprintable key on one line."""
        where = f'{self.where}: ' if self.where else ''
        return ConfigError(f'{self.file}: {where}unknown key {str(key)!r}{suggestion}')

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = _REQUIRED) -> Any:
        self.used.add(name)
        if name not in self.data or self.data[name] is None:
            if default is _REQUIRED:
                if name not in self.data:  # a key written for it is named rather than the missing one
                    misspelt = next((k for k in self.data if k not in self.used and k not in self.accepts
                                     and did_you_mean(k, [name])), None)
                    if misspelt is not None:
                        raise self.unknown(misspelt, did_you_mean(misspelt, [name]))
                raise self.fail(name, 'missing required key')
            return default
        return self.data[name]

    def number(
        self, name: str, default: Any = _REQUIRED, *, low: float | None = None, high: float | None = None,
        strict_low: bool = False, allow_inf: bool = False,
    ) -> float:
        v = self.raw(name, default)
        return self._check_number(name, v, low, high, strict_low, allow_inf)

    def _check_number(self, name, v, low, high, strict_low, allow_inf) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.fail(name, f'must be a number, got {_show(v)}')
        v = float(v)
        if math.isnan(v) or (math.isinf(v) and not allow_inf):
            raise self.fail(name, f'must be a finite number, got {v}')
        if low is not None and (v < low or (strict_low and v == low)):
            raise self.fail(name, f'must be {">" if strict_low else ">="} {low:g}, got {v:g}')
        if high is not None and v > high:
            raise self.fail(name, f'must be <= {high:g}, got {v:g}')
        return v

    def integer(self, name: str, default: Any = _REQUIRED, *, low: int | None = None, high: int | None = None) -> int:
        v = self.raw(name, default)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(name, f'must be an integer, got {_show(v)}')
        if low is not None and v < low:
            raise self.fail(name, f'must be >= {low}, got {v}')
        if high is not None and v > high:
            raise self.fail(name, f'must be <= {high}, got {v}')
        return v

    def boolean(self, name: str, default: Any = _REQUIRED) -> bool:
        v = self.raw(name, default)
        if not isinstance(v, bool):
            raise self.fail(name, f'must be true or false, got {_show(v)}')
        return v

    def string(self, name: str, default: Any = _REQUIRED, *, choices: tuple[str, ...] | None = None) -> str:
        v = self.raw(name, default)
        if not isinstance(v, str):
            raise self.fail(name, f'must be a string, got {_show(v)}')
        if choices is not None and v not in choices:
            raise self.fail(name, f'must be one of {", ".join(choices)}; got {v!r}')
        return v

    def numbers(self, name: str, default: Any = _REQUIRED, *, length: int | None = None, **limits: Any) -> tuple[float, ...]:
        """A list of numbers; a scalar is broadcast when ``length`` is given."""
        v = self.raw(name, default)
        if length is not None and isinstance(v, (int, float)) and not isinstance(v, bool):
            v = [v] * length
        if not isinstance(v, (list, tuple)):
            raise self.fail(name, f'must be a list of numbers, got {_show(v)}')
        if length is not None and len(v) != length:
            raise self.fail(name, f'must have {length} values, got {len(v)}')
        return tuple(self._check_number(f'{name}[{k}]', x, limits.get('low'), limits.get('high'),
                                        limits.get('strict_low', False), limits.get('allow_inf', False))
                     for k, x in enumerate(v))

    def matrix(self, name: str, default: Any = _REQUIRED, *, rows: int | None = None, cols: int | None = None) -> np.ndarray:
        """A list of rows of numbers. A flat list is read as one column when ``cols == 1``."""
        v = self.raw(name, default)
        if not isinstance(v, (list, tuple)):
            raise self.fail(name, f'must be a list of rows, got {_show(v)}')
        if cols == 1 and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            v = [[x] for x in v]
        out = []
        for r, row in enumerate(v):
            if not isinstance(row, (list, tuple)):
                raise self.fail(f'{name}[{r}]', f'must be a list of numbers, got {_show(row)}')
            out.append([self._check_number(f'{name}[{r}][{c}]', x, None, None, False, False) for c, x in enumerate(row)])
        if rows is not None and len(out) != rows:
            raise self.fail(name, f'must have {rows} rows, got {len(out)}')
        widths = {len(row) for row in out}
        if len(widths) > 1:
            raise self.fail(name, 'rows must all have the same length')
        if cols is not None and out and widths != {cols}:
            raise self.fail(name, f'rows must have {cols} values, got {widths.pop()}')
        return np.array(out, dtype=float).reshape(len(out), cols if cols is not None and not out else -1)

    def section(self, name: str, default: Any = _REQUIRED, accepts: tuple[str, ...] = ()) -> '_Section':
        return _Section(self.raw(name, default), self.key(name), self.file, accepts)

    def mapping(self, name: str, default: Any = _REQUIRED) -> dict[str, Any]:
        v = self.raw(name, default)
        if not isinstance(v, Mapping):
            raise self.fail(name, f'must be a mapping, got {_show(v)}')
        for k in v:
            if not isinstance(k, str):
                raise self.fail(name, f'keys must be strings, got {_show(k)}')
        return dict(v)

    def done(self) -> None:
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            raise self.unknown(unknown[0], did_you_mean(unknown[0], self.used | self.accepts))


def _show(v: Any) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + '...'


# --------------------------------------------------------------------------- typed sections


@dataclass(frozen=True)
class IntegratorSpec:
    """Plant integration: method and internal sub-steps per control period."""

    method: str = 'semi_implicit_euler'
    substeps: int = 1


@dataclass(frozen=True)
class PlantSpec:
    """Follower plants.

    Attributes:
        kind: plant registry name.
        params: plant parameters as given (defaults filled by the plant).
        initial_positions, initial_velocities: (N, n_joints).
        heterogeneity: per-follower mass factor offsets eta_i (plant i uses mass factor 1 + eta_i).
    """

    kind: str
    params: Mapping[str, Any]
    initial_positions: np.ndarray
    initial_velocities: np.ndarray
    heterogeneity: tuple[float, ...]


@dataclass(frozen=True)
class Perturbation:
    """Factors applied to the true plants only; controllers keep the nominal model (spec S2)."""

    mass: float = 1.0
    damping: float = 1.0


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    params: Any  # the controller's validated Params dataclass


@dataclass(frozen=True)
class MetricsSpec:
    """Scoring settings (spec 5). ``follower`` is 1-based; 0 means every follower."""

    follower: int = 1
    eps: float = 0.025
    t_w: float = 1.0
    t_d: float = 3.0
    st2_all: bool = False


@dataclass(frozen=True)
class Scenario:
    """One fully determined run."""

    name: str
    description: str
    source: str
    duration: float
    dt: float
    seed: int
    integrator: IntegratorSpec
    neighbour_data: str
    topology: graph_mod.Topology
    plant: PlantSpec
    perturbation: Perturbation
    reference_config: Mapping[str, Any]
    disturbance_config: Mapping[str, Any]
    sensor: SensorSpec
    actuator: ActuatorSpec
    controller: ControllerSpec
    metrics: MetricsSpec
    raw: Mapping[str, Any] = field(repr=False, default_factory=dict)
    links: tuple[LinkFault, ...] = ()
    """Faulty neighbour links (one entry per directed edge with faults); every other link is perfect."""
    neighbour_acceleration: NeighbourAccelerationSpec = NeighbourAccelerationSpec()
    """How each follower estimates its neighbours' accelerations (:mod:`hydro_sync_nodes.core.neighbours`)."""
    offsets: np.ndarray | None = None
    """Formation offsets ``Delta_i`` (n_followers, n_joints) [position unit] (spec 1.2); None: 0."""
    realtime: RealtimeSpec = RealtimeSpec()
    """What a realtime distributed run may miss and still be ``completed`` (no effect on other runs)."""
    leader_estimator: LeaderEstimatorSpec = LeaderEstimatorSpec()
    """Each follower's estimate of the leader (:mod:`hydro_sync_nodes.core.leader_estimator`)."""
    hardware: HardwareSpec | None = None
    """Section ``hardware`` (:mod:`hydro_sync_nodes.engine.hardware`), for runs against real arms; ``None``: not given."""

    def hardware_spec(self) -> HardwareSpec:
        """The ``hardware`` section, or its defaults when the scenario has none."""
        return self.hardware if self.hardware is not None else HardwareSpec()

    def command_range(self) -> float:
        """The valve's command range of an external-plant run: ``hardware.command_range``, else the smaller of the
        plant's input range and the actuator saturation (``inf``: unbounded)."""
        given = self.hardware_spec().command_range
        if given is not None:
            return given
        return min(self.nominal_plant(0).input_range, self.actuator.saturation)

    @property
    def estimates_leader(self) -> bool:
        """True if the followers run leader estimators: ``mode: on``, or ``auto`` on a graph with an unpinned follower."""
        mode = self.leader_estimator.mode
        return mode == 'on' or (mode == 'auto' and bool((self.topology.pinning <= 0.0).any()))

    @property
    def n_followers(self) -> int:
        return self.topology.n

    @property
    def n_steps(self) -> int:
        """Control steps K: samples at ``t_k = k dt`` for ``k = 0 .. K-1`` with ``t_{K-1} < duration``."""
        return int(math.floor(self.duration / self.dt + 1e-9))

    @property
    def dt_ns(self) -> int:
        return int(round(self.dt * 1e9))

    def build_reference(self) -> Reference:
        return _build_reference(self.reference_config, self.nominal_plant(0).joint_names, self.source)

    def build_disturbance(self, i: int) -> Disturbance:
        return _build_disturbance(self.disturbance_config, self.nominal_plant(0).n_joints, i, self.n_followers, self.source)

    def injection_times(self) -> tuple[float, ...]:
        return tuple(t for t in self.build_disturbance(0).injection_times if t < self.duration)

    def offset(self, i: int) -> tuple[float, ...]:
        """Follower ``i``'s formation offset per joint (empty when the scenario has none)."""
        return () if self.offsets is None else tuple(self.offsets[i].tolist())

    def local_graph(self, i: int) -> LocalGraph:
        """What follower ``i`` knows: its neighbours and pinning, its and its neighbours' offsets."""
        local = self.topology.local(i)
        if self.offsets is None:
            return local
        return dataclasses.replace(local, offset=self.offset(i),
                                   neighbour_offsets={j: self.offset(j) for j in local.neighbour_weights})

    def nominal_plant(self, i: int) -> Plant:
        """Follower ``i``'s plant as its controller knows it (heterogeneity, no perturbation)."""
        plant = make_plant(self.plant.kind, self.plant.params)
        eta = self.plant.heterogeneity[i]
        return plant.perturbed(mass=1.0 + eta) if eta else plant

    def true_plant(self, i: int) -> Plant:
        """Follower ``i``'s simulated plant (heterogeneity and perturbation applied)."""
        plant = self.nominal_plant(i)
        p = self.perturbation
        if p.mass != 1.0 or p.damping != 1.0:
            plant = plant.perturbed(mass=p.mass, damping=p.damping)
        return plant

    @property
    def lag(self) -> int:
        """Steps between a neighbour's shared state and its use: 1 (``previous_step``) or 0 (``same_step``)."""
        return 0 if self.neighbour_data == 'same_step' else 1

    def link_schedule(self, target: int, source: int) -> LinkSchedule:
        """The delivery schedule of link ``source -> target`` (0-based followers)."""
        fault = next((f for f in self.links if f.source == source and f.target == target), None)
        return LinkSchedule(fault, self.n_steps, self.lag, self.dt, self.seed)

    def resolved(self) -> dict[str, Any]:
        """The scenario with every default filled in, as plain data (round-trips through the loader)."""
        plant0 = make_plant(self.plant.kind, self.plant.params)
        return {
            'name': self.name,
            'description': self.description,
            'duration': self.duration,
            'dt': self.dt,
            'seed': self.seed,
            'integrator': dataclasses.asdict(self.integrator),
            'neighbour_data': self.neighbour_data,
            'neighbour_acceleration': dataclasses.asdict(self.neighbour_acceleration),
            'offsets': (np.zeros((self.n_followers, self.nominal_plant(0).n_joints)) if self.offsets is None
                        else self.offsets).tolist(),
            'topology': self.topology.to_dict(),
            'plant': {
                'kind': self.plant.kind,
                'params': plant0.to_dict(),
                'initial_positions': self.plant.initial_positions.tolist(),
                'initial_velocities': self.plant.initial_velocities.tolist(),
                'heterogeneity': list(self.plant.heterogeneity),
            },
            'perturbation': dataclasses.asdict(self.perturbation),
            'reference': _plain(dict(self.reference_config)),
            'disturbance': _plain(dict(self.disturbance_config)),
            'nonideal': {
                'saturation': self.actuator.saturation,
                'rate_limit': self.actuator.rate_limit,
                'noise_position': self.sensor.noise_position,
                'noise_velocity': self.sensor.noise_velocity,
                'noise_extra': self.sensor.noise_extra,
                'delay_steps': self.sensor.delay_steps,
            },
            'controller': {'name': self.controller.name, 'params': _plain(dataclasses.asdict(self.controller.params))},
            'metrics': dataclasses.asdict(self.metrics),
            'realtime': dataclasses.asdict(self.realtime),
            'leader_estimator': dataclasses.asdict(self.leader_estimator),
            **({'hardware': self.hardware.to_dict()} if self.hardware is not None else {}),
            **({'links': [{'from': f.source + 1, 'to': f.target + 1, 'drop': f.drop, 'delay_steps': f.delay_steps,
                           'outages': [list(w) for w in f.outages]} for f in self.links]} if self.links else {}),
        }

    def resolved_yaml(self) -> str:
        return dump_yaml(self.resolved())

    def replace(self, **changes: Any) -> 'Scenario':
        return dataclasses.replace(self, **changes)


def _plain(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


# --------------------------------------------------------------------------- references and disturbances


def _build_reference(cfg: Mapping[str, Any], joints: tuple[str, ...], file: str) -> Reference:
    s = _Section(cfg, 'reference', file)
    kind = s.string('kind', choices=('sinusoid', 'multi_step'))
    n = len(joints)
    if kind == 'sinusoid':
        ref: Reference = Sinusoid(
            joint_names=joints,
            amplitude=s.numbers('amplitude', 1.0, length=n),
            omega=s.numbers('omega', 1.0, length=n),
            offset=s.numbers('offset', 0.0, length=n),
            phase=s.numbers('phase', 0.0, length=n),
        )
    else:
        times = s.numbers('times', low=0.0)
        levels = s.matrix('levels', rows=len(times) + 1, cols=n)
        ref = MultiStep(
            joint_names=joints,
            times=times,
            levels=tuple(tuple(r) for r in levels.tolist()),
            prefilter_omega=s.number('prefilter_omega', 0.0, low=0.0),
        )
    s.done()
    return ref


def _build_disturbance(cfg: Mapping[str, Any], n_joints: int, i: int, n_followers: int, file: str) -> Disturbance:
    s = _Section(cfg, 'disturbance', file)
    kind = s.string('kind', 'none', choices=('none', 'steps', 'sinusoid'))
    scale = s.numbers('scale', 1.0, length=n_followers)[i]
    if kind == 'none':
        s.raw('scale', None)
        s.done()
        return NoDisturbance(n_joints)
    if kind == 'steps':
        times = s.numbers('times', low=0.0)
        levels = s.matrix('levels', rows=len(times) + 1, cols=n_joints)
        s.done()
        return StepDisturbance(n_joints, times, tuple(tuple(r) for r in levels.tolist()), scale)
    d = SinusoidDisturbance(
        n_joints,
        amplitude=s.numbers('amplitude', length=n_joints),
        omega=s.number('omega'),
        start=s.number('start', 0.0, low=0.0),
        phase=s.number('phase', 0.0),
        scale=scale,
    )
    s.done()
    return d


# --------------------------------------------------------------------------- loading


_FORM_KEYS = ('preset', 'adjacency', 'file')  # the three ways to give a topology


def _form(m: Mapping[str, Any]) -> str | None:
    return next((k for k in _FORM_KEYS if k in m), None)


def merge_config(base: Any, over: Any) -> Any:
    """Deep merge of plain config data (``over`` wins); nothing of ``over`` is shared with the result.

    A mapping replaces the base mapping whole instead of merging into it when it names a
    different ``kind`` (a disturbance, a reference, a plant) or gives a topology in another
    form (``preset``, ``adjacency`` + ``pinning``, ``file``).
    """
    if isinstance(base, Mapping) and isinstance(over, Mapping):
        if ('kind' in over and over.get('kind') != base.get('kind')) or \
                (_form(over) is not None and _form(over) != _form(base)):
            return copy.deepcopy(dict(over))
        out = dict(base)
        for k, v in over.items():
            out[k] = merge_config(base[k], v) if k in base else copy.deepcopy(v)
        return out
    return copy.deepcopy(over)


def _load_with_bases(path: Path, seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    path = path.resolve()
    if path in seen:
        raise ConfigError(f'{path}: base: scenarios include each other in a loop')
    if len(seen) > 16:
        raise ConfigError(f'{path}: base: more than 16 nested bases')
    data = load_yaml_file(path)
    if data is None:
        raise ConfigError(f'{path}: file is empty')
    if not isinstance(data, Mapping):
        raise ConfigError(f'{path}: top level must be a mapping of keys, got {_show(data)}')
    topo = data.get('topology')
    if isinstance(topo, Mapping) and isinstance(topo.get('file'), str) and not Path(topo['file']).is_absolute():
        data = {**data, 'topology': {**topo, 'file': str(path.parent / topo['file'])}}
    if 'base' in data:
        base = data['base']
        if not isinstance(base, str):
            raise ConfigError(f'{path}: base: must be a file path string, got {_show(base)}')
        parent = _load_with_bases(path.parent / base, (*seen, path))
        data = merge_config(parent, {k: v for k, v in data.items() if k != 'base'})
    return dict(data)


def load_topology(cfg: Any, file: str, base_dir: Path | None = None) -> graph_mod.Topology:
    """Topology from an inline mapping: ``{preset, n, pinned, weight}``, ``{adjacency, pinning}`` or ``{file}``."""
    s = _Section(cfg, 'topology', file)
    if _form(s.data) is None:  # a misspelt form key is named, not reported as a missing adjacency
        misspelt = next((k for k in s.data if did_you_mean(k, _FORM_KEYS)), None)
        if misspelt is not None:
            raise s.unknown(misspelt, did_you_mean(misspelt, _FORM_KEYS))
    if s.has('file'):
        ref = s.string('file')
        s.done()
        tpath = ((base_dir or Path('.')) / ref)
        data = load_yaml_file(tpath)
        return load_topology(data, str(tpath), tpath.parent)
    try:
        if s.has('preset'):
            name = s.string('preset', choices=tuple(graph_mod.PRESETS))
            n = s.integer('n', low=1, high=graph_mod.MAX_FOLLOWERS)
            pinned_raw = s.raw('pinned', 'all')
            if isinstance(pinned_raw, str):
                if pinned_raw not in ('all', 'first', 'hub'):
                    raise s.fail('pinned', "must be 'all', 'first', 'hub' or a list of follower numbers, "
                                 f'got {pinned_raw!r}')
                pinned: Any = pinned_raw
            elif isinstance(pinned_raw, list) and all(isinstance(k, int) and not isinstance(k, bool) for k in pinned_raw):
                pinned = pinned_raw
            else:
                raise s.fail('pinned', f"must be 'all', 'first', 'hub' or a list of follower numbers, "
                             f'got {_show(pinned_raw)}')
            weight = s.number('weight', 1.0, low=0.0, strict_low=True)
            s.raw('description', '')
            s.done()
            return graph_mod.preset(name, n, pinned, weight)
        a = s.matrix('adjacency')
        b = s.numbers('pinning')
        s.raw('description', '')
        s.done()
        return graph_mod.Topology(a, np.array(b))
    except ConfigError as exc:
        msg = str(exc)
        if msg.startswith(f'{file}:'):
            raise
        raise ConfigError(f'{file}: topology: {msg}') from None


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario YAML file."""
    path = Path(path)
    data = _load_with_bases(path)
    return scenario_from_dict(data, str(path), path.resolve().parent)


def scenario_from_dict(data: Mapping[str, Any], file: str = '<config>', base_dir: Path | None = None) -> Scenario:
    """Validate plain data (as loaded from YAML) into a :class:`Scenario`."""
    top = _Section(data, '', file, _TOP_KEYS)
    name = top.string('name')
    description = top.string('description', '')
    duration = top.number('duration', low=0.0, strict_low=True)
    dt = top.number('dt', low=0.0, strict_low=True, high=1.0)
    if duration / dt > MAX_STEPS:
        raise top.fail('dt', f'duration/dt = {duration / dt:.3g} steps; at most {MAX_STEPS:g} are supported')
    if duration < dt:
        raise top.fail('duration', f'must be at least one step (dt = {dt:g}), got {duration:g}')
    seed = top.integer('seed', 0, low=0, high=2**63 - 1)
    neighbour_data = top.string('neighbour_data', 'previous_step', choices=NEIGHBOUR_DATA_RULES)
    na = top.section('neighbour_acceleration', {})
    neighbour_acceleration = NeighbourAccelerationSpec(
        estimate=na.string('estimate', NeighbourAccelerationSpec.estimate, choices=ESTIMATES),
        time_constant=na.number('time_constant', NeighbourAccelerationSpec.time_constant, low=0.0, strict_low=True,
                                high=100.0),
        gain=na.number('gain', NeighbourAccelerationSpec.gain, low=0.0, strict_low=True, high=1.0),
    )
    na.done()

    integ = top.section('integrator', {})
    integrator = IntegratorSpec(
        method=integ.string('method', 'semi_implicit_euler', choices=METHODS),
        substeps=integ.integer('substeps', 1, low=1, high=10_000),
    )
    integ.done()

    topology = load_topology(top.raw('topology'), file, base_dir)
    n = topology.n

    ps = top.section('plant', accepts=_PLANT_KEYS)
    kind = ps.string('kind', choices=tuple(sorted(PLANTS)))
    params = ps.mapping('params', {})
    try:
        probe = make_plant(kind, params)
    except ConfigError as exc:
        raise ConfigError(f'{file}: plant.params: {exc}') from None
    nj = probe.n_joints
    init_pos = ps.matrix('initial_positions', rows=n, cols=nj)
    init_vel = ps.matrix('initial_velocities', [[0.0] * nj] * n, rows=n, cols=nj)
    heterogeneity = ps.numbers('heterogeneity', 0.0, length=n, low=-0.9, high=10.0)
    ps.done()
    plant = PlantSpec(kind, params, init_pos, init_vel, heterogeneity)
    offsets = _load_offsets(top.raw('offsets', None), n, nj, file)

    pert = top.section('perturbation', {})
    perturbation = Perturbation(
        mass=pert.number('mass', 1.0, low=0.0, strict_low=True, high=100.0),
        damping=pert.number('damping', 1.0, low=0.0, high=100.0),
    )
    pert.done()

    reference_config = top.mapping('reference')
    disturbance_config = top.mapping('disturbance', {'kind': 'none'})

    ni = top.section('nonideal', {})
    sensor = SensorSpec(
        delay_steps=ni.integer('delay_steps', 0, low=0, high=100_000),
        noise_position=ni.number('noise_position', 0.0, low=0.0),
        noise_velocity=ni.number('noise_velocity', 0.0, low=0.0),
        noise_extra=ni.number('noise_extra', 0.0, low=0.0),
    )
    actuator = ActuatorSpec(
        saturation=ni.number('saturation', math.inf, low=0.0, strict_low=True, allow_inf=True),
        rate_limit=ni.number('rate_limit', math.inf, low=0.0, strict_low=True, allow_inf=True),
    )
    ni.done()

    cs = top.section('controller')
    cname = cs.string('name')
    try:
        CONTROLLERS.lookup(cname)
    except ConfigError as exc:
        raise cs.fail('name', str(exc)) from None
    cparams_raw = cs.mapping('params', {})
    try:
        cparams = make_params(cname, cparams_raw)
    except ConfigError as exc:
        raise ConfigError(f'{file}: controller.params: {exc}') from None
    cs.done()

    ms = top.section('metrics', {})
    metrics = MetricsSpec(
        follower=ms.integer('follower', 1, low=0, high=n),
        eps=ms.number('eps', 0.025, low=0.0, strict_low=True),
        t_w=ms.number('t_w', 1.0, low=0.0),
        t_d=ms.number('t_d', 3.0, low=0.0),
        st2_all=ms.boolean('st2_all', False),
    )
    ms.done()
    links = _load_links(top.raw('links', []), topology, file)
    rt = top.section('realtime', {})
    realtime = RealtimeSpec(late_tolerance=rt.number('late_tolerance', RealtimeSpec.late_tolerance, low=0.0, high=1.0))
    rt.done()
    le = top.section('leader_estimator', {})
    d = LeaderEstimatorSpec()
    leader_estimator = LeaderEstimatorSpec(
        mode=le.string('mode', d.mode, choices=ESTIMATOR_MODES),
        gain=le.number('gain', d.gain, low=0.0, strict_low=True, high=1.0),
        acceleration_time_constant=le.number('acceleration_time_constant', d.acceleration_time_constant, low=0.0,
                                             strict_low=True, high=100.0),
        leader_weight=le.number('leader_weight', d.leader_weight, low=0.0, strict_low=True, high=1e6),
        tolerance=le.number('tolerance', d.tolerance, low=0.0, strict_low=True, high=1e6),
        tracking_weight=le.number('tracking_weight', d.tracking_weight, low=0.0, strict_low=True, high=1e6),
        stale_after=le.number('stale_after', d.stale_after, low=0.0, strict_low=True, high=1e6),
    )
    le.done()
    hardware = _load_hardware(top, n, file)
    top.done()

    scenario = Scenario(
        name=name, description=description, source=file, duration=duration, dt=dt, seed=seed,
        integrator=integrator, neighbour_data=neighbour_data, topology=topology, plant=plant,
        perturbation=perturbation, reference_config=reference_config, disturbance_config=disturbance_config,
        sensor=sensor, actuator=actuator, controller=ControllerSpec(cname, cparams), metrics=metrics, raw=dict(data),
        links=links, neighbour_acceleration=neighbour_acceleration, offsets=offsets, realtime=realtime,
        leader_estimator=leader_estimator, hardware=hardware,
    )
    _check_buildable(scenario, file)
    if hardware is not None:
        joints = {f'arm_{i + 1}/{j}' for i in range(n) for j in (scenario.nominal_plant(i).joint_names
                                                                   + scenario.nominal_plant(i).extra_names)}
        try:
            hardware.validate(joints)
        except ConfigError as exc:
            raise ConfigError(f'{file}: hardware.{exc}') from None
    return scenario


def _load_hardware(top: _Section, n: int, file: str) -> HardwareSpec | None:
    if not top.has('hardware'):
        return None
    hw = top.section('hardware', {})
    joints = hw.mapping('joints', {})
    state_timeout = hw.number('state_timeout', HardwareSpec.state_timeout, low=0.0, strict_low=True)
    command_range = hw.number('command_range', None, low=0.0, strict_low=True, allow_inf=True) \
        if hw.has('command_range') else None
    hw.done()
    return HardwareSpec(joints=joints, state_timeout=state_timeout, command_range=command_range)


def _load_offsets(raw: Any, n: int, nj: int, file: str) -> np.ndarray | None:
    """``offsets``: one number per follower (every joint) or one list of ``nj`` numbers per follower."""
    if raw is None:
        return None
    shape = f'{n} numbers (one per follower) or {n} lists of {nj}'
    if not isinstance(raw, list) or len(raw) != n:
        raise ConfigError(f'{file}: offsets: must be {shape}, got {_show(raw)}')
    rows = []
    for i, item in enumerate(raw):
        row = item if isinstance(item, list) else [item] * nj
        if len(row) != nj or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                     for v in row):
            raise ConfigError(f'{file}: offsets[{i}]: must be a finite number or a list of {nj}, got {_show(item)}')
        rows.append([float(v) for v in row])
    arr = np.array(rows)
    return None if not arr.any() else arr


def _load_links(raw: Any, topology: graph_mod.Topology, file: str) -> tuple[LinkFault, ...]:
    """``links``: a list of ``{from: j, to: i | edges: all, drop, delay_steps, outages}`` (1-based followers).

    An ``edges: all`` entry applies to every edge of the graph; ``from``/``to`` entries (edges of the
    graph: follower i must hear j) override it for their link.
    """
    if not isinstance(raw, list):
        raise ConfigError(f'{file}: links: must be a list of link entries, got {_show(raw)}')
    edges = [(i, j) for i in range(topology.n) for j in range(topology.n) if topology.adjacency[i, j] > 0.0]
    default: dict[str, Any] | None = None
    explicit: dict[tuple[int, int], dict[str, Any]] = {}
    for k, entry in enumerate(raw):
        s = _Section(entry, f'links[{k}]', file)
        spec = {
            'drop': s.number('drop', 0.0, low=0.0),
            'delay_steps': s.integer('delay_steps', 0, low=0, high=100_000),
            'outages': tuple(tuple(row) for row in s.matrix('outages', [], cols=2).tolist()),
        }
        if spec['drop'] >= 1.0:
            raise s.fail('drop', f'must be below 1 (a link that never delivers is a missing edge), got {spec["drop"]:g}')
        for start, end in spec['outages']:
            if not 0.0 <= start < end:
                raise s.fail('outages', f'each window must be [start, end] with 0 <= start < end, got [{start:g}, {end:g}]')
        if s.has('edges'):
            s.string('edges', choices=('all',))
            if default is not None:
                raise s.fail('edges', 'only one "edges: all" entry is allowed')
            default = spec
        else:
            j = s.integer('from', low=1, high=topology.n) - 1
            i = s.integer('to', low=1, high=topology.n) - 1
            if (i, j) not in edges:
                raise s.fail('from', f'follower {i + 1} does not hear follower {j + 1} (adjacency[{i + 1}][{j + 1}] = 0)')
            if (i, j) in explicit:
                raise s.fail('to', f'link {j + 1} -> {i + 1} is listed twice')
            explicit[(i, j)] = spec
        s.done()
    faults = []
    for i, j in edges:
        spec = explicit.get((i, j), default)
        if spec is not None and (spec['drop'] or spec['delay_steps'] or spec['outages']):
            fault = LinkFault(j, i, spec['drop'], spec['delay_steps'], spec['outages'])
            fault.validate()
            faults.append(fault)
    return tuple(faults)


def _check_buildable(scenario: Scenario, file: str) -> None:
    """Build everything once so that every remaining error surfaces at load time."""
    from ..core.controllers import make_controller  # local: avoids a cycle at import time

    def wrap(section: str, fn: Callable[[], Any]) -> Any:
        try:
            return fn()
        except ConfigError as exc:
            msg = str(exc)
            raise ConfigError(msg if msg.startswith(f'{file}:') else f'{file}: {section}: {msg}') from None

    wrap('reference', scenario.build_reference)
    for i in range(scenario.n_followers):
        wrap('disturbance', lambda i=i: scenario.build_disturbance(i))
        plant = wrap('plant', lambda i=i: scenario.true_plant(i))
        wrap('plant', lambda i=i, plant=plant: plant.initial_state(scenario.plant.initial_positions[i],
                                                                    scenario.plant.initial_velocities[i]))
        wrap('controller', lambda i=i: make_controller(scenario.controller.name, scenario.controller.params,
                                                       scenario.topology.local(i), scenario.nominal_plant(i)))
    if scenario.metrics.t_d >= scenario.duration and scenario.injection_times():
        raise ConfigError(f'{file}: metrics.t_d: must be inside the run (duration {scenario.duration:g} s)')
