"""Batch mode of the offline engine: many runs of one structure, integrated together.

A batch is a list of scenarios that share their structure: followers and topology, time step
and horizon, neighbour data, integrator, plant kind and nominal parameters, controller and its
gains, sensor and actuator. They may differ in what is only numbers: seed (sensor noise),
reference, disturbance, perturbation of the true plants, initial state, name and metrics.
Every value then carries one *lane* per run on its last axis
(:mod:`hydro_sync_nodes.core.lanes`) and each step costs one pass through the same controller,
plant, sensor and actuator code the per-step engine and the nodes use. Lane ``b`` of the result
is bit for bit the run :func:`~hydro_sync_nodes.engine.simulate.simulate` makes of
``scenarios[b]`` alone (tested), metadata included.

Not supported (the per-step engine runs them): plants without a lane form (only the normalized
cylinder has one), link faults.
"""
from __future__ import annotations

import copy
import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.errors import ConfigError
from ..core.integrators import integrate
from ..core.nonideal import Actuator, LaneSensor
from ..core.types import LeaderSample
from .agents import FollowerAgent, Leader, PlantSimulator, PlantStep, rejection_lines
from .runlog import FollowerLog, RunLog
from .scenario import Scenario
from .simulate import ProgressFn, run_metadata

__all__ = ['BATCH_VARYING', 'batch_key', 'check_batchable', 'simulate_batch']

BATCH_VARYING = ('name', 'description', 'seed', 'reference', 'disturbance', 'perturbation', 'metrics',
                 'plant.initial_positions', 'plant.initial_velocities')
"""Resolved-scenario entries that may differ between the runs of one batch."""


def batch_key(scenario: Scenario) -> str:
    """What runs of one batch must share: the resolved scenario without :data:`BATCH_VARYING`."""
    data = scenario.resolved()
    for name in BATCH_VARYING:
        section, _, key = name.partition('.')
        if key:
            data[section].pop(key, None)
        else:
            data.pop(section, None)
    return json.dumps(data, sort_keys=True)


def check_batchable(scenarios: Sequence[Scenario]) -> None:
    """Raise ConfigError (one line, naming the first difference) unless ``scenarios`` form one batch."""
    if not scenarios:
        raise ConfigError('a batch needs at least one scenario')
    first = scenarios[0]
    if first.links:
        raise ConfigError(f'scenario {first.name!r} has link faults, which batch mode does not support')
    type(first.true_plant(0)).lanes([first.true_plant(0)])  # raises for plants without a lane form
    key = json.loads(batch_key(first))
    for sc in scenarios[1:]:
        other = json.loads(batch_key(sc))
        if other != key:
            differs = next(k for k in sorted(set(key) | set(other)) if key.get(k) != other.get(k))
            raise ConfigError(f'scenarios {first.name!r} and {sc.name!r} cannot share a batch: their {differs!r} differs')


class LanePlantSimulator(PlantSimulator):
    """The :class:`PlantSimulator` of B runs at once: every plant state is (n_states, B)."""

    def __init__(self, scenarios: Sequence[Scenario]) -> None:
        first = scenarios[0]
        self.scenario = first
        self.n = first.n_followers
        self.dt, self.dt_ns = first.dt, first.dt_ns
        self.method, self.substeps = first.integrator.method, first.integrator.substeps
        self.lanes = B = len(scenarios)
        self.plants = [type(first.true_plant(i)).lanes([sc.true_plant(i) for sc in scenarios]) for i in range(self.n)]
        self.sensors = [LaneSensor(first.sensor, [sc.seed for sc in scenarios], i) for i in range(self.n)]
        self.actuators = [Actuator(first.actuator, p.n_inputs) for p in self.plants]
        self.disturbances = []  # replaced by the tables below
        self._tables = _disturbance_tables(scenarios)
        self.states = [
            np.stack([p.initial_state(sc.plant.initial_positions[i], sc.plant.initial_velocities[i])
                      for sc in scenarios], axis=-1)
            for i, p in enumerate(self.plants)
        ]
        self.k = 0
        self.rejected = [np.zeros(B, dtype=np.int64) for _ in range(self.n)]
        self._accepted = [np.zeros((p.n_inputs, B)) for p in self.plants]
        self._applied = [np.zeros((p.n_inputs, B)) for p in self.plants]

    def screen(self, i: int, command: np.ndarray) -> np.ndarray:
        """Per lane as :meth:`PlantSimulator.screen`; a command of the wrong shape is rejected in every lane."""
        n_in = self.plants[i].n_inputs
        u = np.asarray(command, dtype=float)
        if u.shape not in ((n_in,), (n_in, self.lanes)):
            self.rejected[i] += 1
            return self._accepted[i]
        u = np.broadcast_to(u, (n_in, self.lanes))
        ok = np.isfinite(u).all(axis=0)
        if not ok.all():
            self.rejected[i] += ~ok
            u = np.where(ok, u, self._accepted[i])
        self._accepted[i] = u
        return u

    def _within_range(self, i: int, applied: np.ndarray) -> np.ndarray:
        limit = self.plants[i].input_range
        if limit == np.inf:
            return applied
        bad = np.abs(applied).max(axis=0) > limit
        if bad.any():
            self.rejected[i] += bad
            applied = np.where(bad, self._applied[i], applied)
            self.actuators[i].hold(applied)
            self._accepted[i] = np.where(bad, applied, self._accepted[i])
        self._applied[i] = applied
        return applied.copy()

    def lane_faults(self, b: int) -> list[str]:
        """:meth:`PlantSimulator.rejection_faults` of lane ``b``."""
        return rejection_lines([int(r[b]) for r in self.rejected])

    def advance(self, commands: list[np.ndarray], repeats: Sequence[bool] | None = None) -> tuple[list[PlantStep], np.ndarray]:
        """Apply the commands and integrate one step; returns the steps and, per lane, the first
        follower whose state became non-finite (-1 where none did)."""
        if repeats is not None:
            raise ConfigError('batch mode has no held (repeated) commands')
        t = self.t
        steps = []
        diverged = np.full(self.lanes, -1)
        dt, method, substeps = self.dt, self.method, self.substeps
        for i, (plant, act) in enumerate(zip(self.plants, self.actuators)):
            x = self.states[i]
            u = self._within_range(i, act.apply(self.screen(i, commands[i]), dt))
            d = self._tables[i][self.k]
            steps.append(PlantStep(plant.positions(x), plant.velocities(x), u, d, np.asarray(plant.internals(x, u))))
            x_new = integrate(plant, t, x, u, d, dt, method, substeps)
            bad = ~np.isfinite(x_new).all(axis=0)
            if bad.any():
                diverged = np.where(bad & (diverged < 0), i, diverged)
            self.states[i] = x_new
        self.k += 1
        return steps, diverged


def _disturbance_tables(scenarios: Sequence[Scenario]) -> list[np.ndarray]:
    """``d_i(t_k)`` of every follower, step and lane, (K, n_joints, B) per follower (one table per
    distinct disturbance, sampled by the scenario's own disturbance objects)."""
    first = scenarios[0]
    K, n = first.n_steps, first.n_followers
    times = [int(k * first.dt_ns) / 1e9 for k in range(K)]
    sampled: dict[str, list[np.ndarray]] = {}
    per_lane = []
    for sc in scenarios:
        key = json.dumps(sc.resolved()['disturbance'], sort_keys=True)
        if key not in sampled:
            dists = [sc.build_disturbance(i) for i in range(n)]
            sampled[key] = [np.array([d(t) for t in times], dtype=float).reshape(K, -1) for d in dists]
        per_lane.append(sampled[key])
    return [np.stack([lane[i] for lane in per_lane], axis=-1) for i in range(n)]


def _reference_table(scenarios: Sequence[Scenario]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The leader samples of every step: (K, n_joints) if all lanes share one reference, else (K, n_joints, B)."""
    K = scenarios[0].n_steps
    sampled: dict[str, tuple[np.ndarray, ...]] = {}
    per_lane = []
    for sc in scenarios:
        key = json.dumps(sc.resolved()['reference'], sort_keys=True)
        if key not in sampled:
            leader = Leader(sc)
            samples = [leader.sample(k) for k in range(K)]
            sampled[key] = tuple(np.array([getattr(s, f) for s in samples], dtype=float)
                                 for f in ('position', 'velocity', 'acceleration'))
        per_lane.append(sampled[key])
    if len(sampled) == 1:
        return per_lane[0]
    return tuple(np.stack([lane[f] for lane in per_lane], axis=-1) for f in range(3))  # type: ignore[return-value]


class _LaneLog:
    """One follower's log of every lane, (K, width, B) per quantity."""

    def __init__(self, K: int, B: int, widths: dict[str, int]) -> None:
        self.arrays = {name: np.empty((K, w, B)) for name, w in widths.items()}

    def lane(self, b: int, end: int) -> dict[str, np.ndarray]:
        return {name: np.ascontiguousarray(a[:end, :, b]) for name, a in self.arrays.items()}


def simulate_batch(scenarios: Sequence[Scenario], *, progress: ProgressFn | None = None) -> list[RunLog]:
    """Run every scenario of one batch (see the module docstring) and return their logs in order.

    A lane whose plant state becomes non-finite is cut there, with the status the per-step
    engine gives it; the other lanes run on.
    """
    check_batchable(scenarios)
    first = scenarios[0]
    K, B = first.n_steps, len(scenarios)
    leader = Leader(first)
    plant = LanePlantSimulator(scenarios)
    agents = [FollowerAgent(first, i) for i in range(first.n_followers)]
    ref_p, ref_v, ref_a = _reference_table(scenarios)
    lag = first.lag
    p0 = plant.plants[0]
    nj, n_in, n_internal, n_extra = p0.n_joints, p0.n_inputs, len(p0.internal_names), len(p0.extra_names)
    logs = [_LaneLog(K, B, {
        'measured_position': nj, 'measured_velocity': nj, 'measured_extra': len(p0.extra_names),
        'shared_acceleration': nj, 'command': n_in, 'diagnostics': len(a.controller.diagnostic_names),
        'true_position': nj, 'true_velocity': nj, 'applied_input': n_in,
        'internals': nj + len(p0.internal_names)}) for a in agents]
    done = np.full(B, K)
    status = ['completed'] * B
    cut_faults: dict[int, list[str]] = {}  # a diverged lane's faults when it was cut
    report_every = max(1, K // 100)
    previous: list[Any] | None = None
    with np.errstate(all='ignore'):  # a diverged lane runs on in NaN until the batch ends
        for k in range(K):
            tk = leader.time(k)
            ref = LeaderSample(ref_p[k], ref_v[k], ref_a[k])
            measured = plant.measure()
            shared = [a.share(m) for a, m in zip(agents, measured)]
            source = shared if lag == 0 else previous
            commands = []
            for a, m, log in zip(agents, measured, logs):
                own = shared[a.index]
                nbs = {j: (source[j] if source is not None else None) for j in a.neighbours}
                out = a.control(tk, own, m.extra, nbs, ref)
                commands.append(out.u)
                arr = log.arrays
                arr['measured_position'][k] = own.position
                arr['measured_velocity'][k] = own.velocity
                if n_extra:
                    arr['measured_extra'][k] = m.extra
                arr['shared_acceleration'][k] = own.acceleration
                arr['command'][k] = out.u if np.shape(out.u)[:1] == (n_in,) else np.nan
                diag = arr['diagnostics']
                for col, name in enumerate(a.controller.diagnostic_names):
                    diag[k, col] = out.diagnostics[name]
            steps, diverged = plant.advance(commands)
            for log, st in zip(logs, steps):
                arr = log.arrays
                arr['true_position'][k] = st.true_position
                arr['true_velocity'][k] = st.true_velocity
                arr['applied_input'][k] = st.applied_input
                arr['internals'][k, :nj] = st.disturbance
                if n_internal:
                    arr['internals'][k, nj:] = st.internals
            previous = shared
            for b in np.flatnonzero((diverged >= 0) & (done == K)):
                done[b] = k + 1
                status[b] = f'diverged: follower {diverged[b] + 1} state became non-finite after t = {tk:.6g} s'
                cut_faults[b] = plant.lane_faults(b)
            if progress is not None and (k % report_every == 0 or k == K - 1):
                progress(k + 1, K)

    t = np.arange(K, dtype=np.int64) * first.dt_ns / 1e9
    names = [(tuple(p.joint_names), tuple(p.input_names), tuple(a.controller.diagnostic_names),
              plant.internal_names(i), tuple(p.extra_names)) for i, (p, a) in enumerate(zip(plant.plants, agents))]
    bounds = [getattr(a.controller, 'reaching_time_bound', None) for a in agents]
    out = []
    for b, sc in enumerate(scenarios):
        end = int(done[b])
        followers = [FollowerLog(joint_names=jn, input_names=inn, diagnostic_names=dn, internal_names=itn,
                                 extra_names=en, **log.lane(b, end))
                     for (jn, inn, dn, itn, en), log in zip(names, logs)]
        metadata = run_metadata(sc, 'offline')
        faults = cut_faults[b] if b in cut_faults else plant.lane_faults(b)
        lane_status = status[b]
        if faults and lane_status == 'completed':
            lane_status = 'degraded: ' + '; '.join(faults)
        metadata['status'] = lane_status
        if faults:
            metadata['faults'] = json.dumps(faults)
        extra: dict[str, Any] = {}
        if all(callable(f) for f in bounds):
            try:
                extra['reaching_time_bound'] = {
                    'controller': sc.controller.name,
                    'per_follower': [float(_lane_view(a.controller, b, B).reaching_time_bound()) for a in agents]}
            except Exception:  # noqa: BLE001 - an optional report must never break a run
                pass
        lane_ref = [r[:end] if r.ndim == 2 else np.ascontiguousarray(r[:end, :, b]) for r in (ref_p, ref_v, ref_a)]
        out.append(RunLog(t=t[:end].copy(), dt=sc.dt, leader_joint_names=tuple(leader.joint_names),
                          reference_position=lane_ref[0].copy(), reference_velocity=lane_ref[1].copy(),
                          reference_acceleration=lane_ref[2].copy(), followers=followers, metadata=metadata,
                          extra=extra))
    return out


def _lane_view(obj: Any, b: int, B: int) -> Any:
    """A shallow copy of ``obj`` whose lane arrays (last axis B) hold only lane ``b``."""
    view = copy.copy(obj)
    for name, value in vars(obj).items():
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[-1] == B:
            lane = value[..., b]
            setattr(view, name, float(lane) if lane.ndim == 0 else lane.copy())
    return view
