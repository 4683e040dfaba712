"""Batch mode of the offline engine: many runs of one structure, integrated together.

A batch is a list of scenarios that share their structure: followers and topology, time step
and horizon, neighbour data, integrator, plant kind and nominal parameters, the controller and
its options (switch, error mode, anti-windup strategy ...). They may differ in what is only
numbers: the controller's gains, seed, sensor (delay, noise) and actuator (saturation, rate
limit), reference, disturbance, perturbation of the true plants, initial state, name and
metrics. A gain that differs becomes a lane array in the controller's Params
(:func:`~hydro_sync_nodes.core.controllers.common.stack_params`).
Every value then carries one *lane* per run on its last axis
(:mod:`hydro_sync_nodes.core.lanes`) and each step costs one pass through the same controller,
plant, sensor and actuator code the per-step engine and the nodes use. The plant side also
stacks the followers (lane ``i * B + b``: follower ``i`` of run ``b``), and so does the controller
side when every follower's local graph has the same weights slot by slot (all-to-all, rings):
one controller object then runs every follower of every run. Run ``b`` of the result is bit for
bit the run :func:`~hydro_sync_nodes.engine.simulate.simulate` makes of ``scenarios[b]`` alone
(tested), metadata included.

Not supported (the per-step engine runs them): plants without a lane form (only the normalized
cylinder has one), controllers without one (``Controller.lane_form``), link faults.
"""
from __future__ import annotations

import copy
import dataclasses
import json
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..core.controllers import CONTROLLERS
from ..core.controllers.common import lane_params, stack_params
from ..core.errors import ConfigError
from ..core.nonideal import Actuator, LaneActuator, LaneSensor
from ..core.types import AgentState, LeaderSample, LocalGraph
from .agents import FollowerAgent, Leader, PlantStep, plant_step
from .runlog import FollowerLog, RunLog
from .scenario import ControllerSpec, Scenario
from .simulate import ProgressFn, finite_time_record, leader_estimate_entry, run_metadata
from .step import CommandGate, command_row, diverged_status, final_status, rejection_lines, step_time, step_times

__all__ = ['BATCH_VARYING', 'batch_key', 'check_batchable', 'simulate_batch']

BATCH_VARYING = ('name', 'description', 'seed', 'reference', 'disturbance', 'perturbation', 'nonideal', 'metrics',
                 'plant.initial_positions', 'plant.initial_velocities')
"""Resolved-scenario entries that may differ between the runs of one batch."""


def batch_key(scenario: Scenario) -> str:
    """What runs of one batch must share: the resolved scenario without :data:`BATCH_VARYING` and
    without the controller's numeric gains (those may differ too; its options may not).

    Raises ConfigError for a scenario that cannot run in a batch at all (link faults, a plant or
    a controller without a lane form).
    """
    if scenario.links:
        raise ConfigError(f'scenario {scenario.name!r} has link faults, which batch mode does not support')
    if not CONTROLLERS.lookup(scenario.controller.name).lane_form:
        raise ConfigError(f'controller {scenario.controller.name!r} has no lane form (Controller.lane_form), '
                          'which batch mode needs')
    plant = scenario.true_plant(0)
    type(plant).lanes([plant])  # raises for plants without a lane form
    data = scenario.resolved()
    if scenario.estimates_leader:  # the estimators' feed-forward bound comes from the reference
        data['leader_estimator']['acceleration_bound'] = list(scenario.build_reference().bounds()[0])
    gains = data['controller']['params']
    data['controller']['params'] = {k: v for k, v in gains.items() if isinstance(v, (bool, str))}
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
    key = json.loads(batch_key(first))
    for sc in scenarios[1:]:
        other = json.loads(batch_key(sc))
        if other != key:
            differs = next(k for k in sorted(set(key) | set(other)) if key.get(k) != other.get(k))
            raise ConfigError(f'scenarios {first.name!r} and {sc.name!r} cannot share a batch: their {differs!r} differs')


class LanePlantSimulator:
    """The plant side of a batch: every follower plant of every run as one lane set.

    Lane ``i * B + b`` is follower ``i`` of run ``b``. Per step the same work as
    :class:`~hydro_sync_nodes.engine.agents.PlantSimulator` does (sensor, the same
    :class:`~hydro_sync_nodes.engine.step.CommandGate`, actuator, disturbance, integration), once
    for all lanes.
    """

    def __init__(self, scenarios: Sequence[Scenario]) -> None:
        first = scenarios[0]
        n, B = first.n_followers, len(scenarios)
        self.n_followers, self.runs, self.lanes = n, B, n * B
        self.dt, self.dt_ns = first.dt, first.dt_ns
        self.method, self.substeps = first.integrator.method, first.integrator.substeps
        plants = [sc.true_plant(i) for i in range(n) for sc in scenarios]
        self.plant = type(plants[0]).lanes(plants)
        lanes = [(i, sc) for i in range(n) for sc in scenarios]
        self.sensor = LaneSensor([sc.sensor for _, sc in lanes], [(sc.seed, i) for i, sc in lanes])
        actuators = [sc.actuator for _, sc in lanes]
        self.actuator = (Actuator(first.actuator, self.plant.n_inputs) if all(a == first.actuator for a in actuators)
                         else LaneActuator(actuators, self.plant.n_inputs, n * B))
        self.disturbance = _disturbance_table(scenarios, [self.time(k) for k in range(first.n_steps)])
        self.state = np.stack([p.initial_state(sc.plant.initial_positions[i], sc.plant.initial_velocities[i])
                               for p, (i, sc) in zip(plants, lanes)], axis=-1)
        self.k = 0
        self.gate = CommandGate(self.plant.n_inputs, self.plant.input_range, self.lanes)

    def time(self, k: int) -> float:
        return step_time(k, self.dt_ns)

    @property
    def t(self) -> float:
        return self.time(self.k)

    def internal_names(self) -> tuple[str, ...]:
        p = self.plant
        return tuple(f'disturbance/{j}' for j in p.joint_names) + tuple(p.internal_names)

    def measure(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sensor output (position, velocity, extra) of every lane at the current step."""
        p, x = self.plant, self.state
        return self.sensor.measure(p.positions(x), p.velocities(x), p.extra_states(x))

    def lane_faults(self, b: int) -> list[str]:
        """The rejected-command ``faults`` lines of run ``b``."""
        return rejection_lines([int(self.gate.rejected[i * self.runs + b]) for i in range(self.n_followers)])

    def advance(self, commands: np.ndarray) -> tuple[PlantStep, np.ndarray]:
        """Apply the commands (n_inputs, lanes) and integrate one step; returns what the plants did
        and, per run, the first follower whose state became non-finite (-1 where none did)."""
        step, x_new = plant_step(self.plant, self.gate, self.actuator, self.state, commands, self.disturbance[self.k],
                                 self.t, self.dt, self.method, self.substeps)
        diverged = np.full(self.runs, -1)
        if not np.isfinite(x_new).all():
            bad = ~np.isfinite(x_new).all(axis=0).reshape(self.n_followers, self.runs)
            diverged = np.where(bad.any(axis=0), bad.argmax(axis=0), -1)
        self.state = x_new
        self.k += 1
        return step, diverged


def _per_run(scenarios: Sequence[Scenario], section: str, sample: Callable[[Scenario], Any]) -> tuple[list[Any], int]:
    """``sample(sc)`` of every scenario, computed once per distinct resolved ``section``, and how
    many distinct ones there were."""
    cache: dict[str, Any] = {}
    out = []
    for sc in scenarios:
        key = json.dumps(sc.resolved()[section], sort_keys=True)
        if key not in cache:
            cache[key] = sample(sc)
        out.append(cache[key])
    return out, len(cache)


def _disturbance_table(scenarios: Sequence[Scenario], times: list[float]) -> np.ndarray:
    """``d_i(t)`` of every step time and lane, (K, n_joints, n * B), sampled by the scenarios' own
    disturbance objects."""
    n = scenarios[0].n_followers
    runs, _ = _per_run(scenarios, 'disturbance', lambda sc: [
        np.array([d(t) for t in times], dtype=float).reshape(len(times), -1)
        for d in (sc.build_disturbance(i) for i in range(n))])
    return np.stack([run[i] for i in range(n) for run in runs], axis=-1)


def _reference_table(scenarios: Sequence[Scenario], n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leader samples (position, velocity, acceleration) of every step: (K, n_joints) if all runs
    share one reference, else (K, n_joints, n * B) in lane order."""
    K = scenarios[0].n_steps

    def sample(sc: Scenario) -> tuple[np.ndarray, ...]:
        leader = Leader(sc)
        samples = [leader.sample(k) for k in range(K)]
        return tuple(np.array([getattr(s, f) for s in samples], dtype=float)
                     for f in ('position', 'velocity', 'acceleration'))

    runs, distinct = _per_run(scenarios, 'reference', sample)
    if distinct == 1:
        return runs[0]  # type: ignore[return-value]
    return tuple(np.stack([run[f] for _ in range(n) for run in runs], axis=-1)  # type: ignore[return-value]
                 for f in range(3))


class _Group:
    """Followers that one controller object runs: their lanes and, per neighbour key of the
    controller's local graph, the lanes that neighbour's data comes from."""

    def __init__(self, agent: FollowerAgent, lanes: np.ndarray | slice, sources: dict[int, np.ndarray | slice]) -> None:
        self.agent, self.lanes, self.sources = agent, lanes, sources


def _groups(gains: list[Any], actuators: list[Any], first: Scenario, B: int) -> list[_Group]:
    """One group of every follower if their local graphs agree slot by slot (same neighbour
    weights in the same order, same pinning) and so do their nominal plants, else one group per
    follower."""
    n = first.n_followers
    locals_ = [first.local_graph(i) for i in range(n)]
    weights = [tuple(loc.neighbour_weights.values()) for loc in locals_]
    stackable = (n > 1 and len(set(weights)) == 1 and len({loc.pinning for loc in locals_}) == 1
                 and len(set(first.plant.heterogeneity)) == 1)  # the nominal plants are then equal too
    n_inputs = first.nominal_plant(0).n_inputs
    if not stackable:
        per_run = first.replace(controller=ControllerSpec(first.controller.name, stack_params(gains)))
        return [_Group(FollowerAgent(per_run, i, actuator=LaneActuator(actuators, n_inputs, B)),
                       slice(i * B, (i + 1) * B), {j: slice(j * B, (j + 1) * B) for j in locals_[i].neighbour_weights})
                for i in range(n)]
    lane_run = np.tile(np.arange(B), n)
    lane_follower = np.repeat(np.arange(n), B)
    neighbour_of = [list(loc.neighbour_weights) for loc in locals_]
    slots = {m: np.array([neighbour_of[i][m] for i in lane_follower]) * B + lane_run for m in range(len(weights[0]))}
    slot_graph = LocalGraph(index=0, neighbour_weights=dict(enumerate(weights[0])), pinning=locals_[0].pinning)
    if first.offsets is not None:  # each lane's follower's offset, and its m-th neighbour's in slot m
        off, joints = first.offsets, range(first.offsets.shape[1])
        slot_neighbour = {m: np.array([neighbour_of[i][m] for i in lane_follower]) for m in slots}
        slot_graph = dataclasses.replace(
            slot_graph, offset=tuple(off[lane_follower, k] for k in joints),
            neighbour_offsets={m: tuple(off[nb, k] for k in joints) for m, nb in slot_neighbour.items()})
    every_lane = first.replace(controller=ControllerSpec(first.controller.name, stack_params(gains * n)))
    # one agent for every follower: its neighbours are the slots of a graph they all share (slot m: each
    # follower's m-th neighbour)
    actuator = LaneActuator(actuators * n, n_inputs, n * B)
    return [_Group(FollowerAgent(every_lane, 0, local=slot_graph, actuator=actuator), slice(0, n * B), slots)]


def simulate_batch(scenarios: Sequence[Scenario], *, progress: ProgressFn | None = None) -> list[RunLog]:
    """Run every scenario of one batch (see the module docstring) and return their logs in order.

    A lane whose plant state becomes non-finite is cut there, with the status the per-step
    engine gives it; the other lanes run on.
    """
    check_batchable(scenarios)
    first = scenarios[0]
    K, B, n = first.n_steps, len(scenarios), first.n_followers
    leader = Leader(first)
    plant = LanePlantSimulator(scenarios)
    groups = _groups([sc.controller.params for sc in scenarios], [sc.actuator for sc in scenarios], first, B)
    ref_p, ref_v, ref_a = _reference_table(scenarios, n)
    lag = first.lag
    p0 = plant.plant
    L = plant.lanes
    nj, n_in, n_internal, n_extra = p0.n_joints, p0.n_inputs, len(p0.internal_names), len(p0.extra_names)
    diag_names = groups[0].agent.controller.diagnostic_names
    estimating = first.estimates_leader
    log = {name: np.empty((K, w, L)) for name, w in (
        ('measured_position', nj), ('measured_velocity', nj), ('measured_extra', n_extra),
        ('command', n_in), ('diagnostics', len(diag_names)),
        ('true_position', nj), ('true_velocity', nj), ('applied_input', n_in), ('internals', nj + n_internal))}
    if estimating:
        log['leader_estimate_position'], log['leader_estimate_velocity'] = np.empty((K, nj, L)), np.empty((K, nj, L))
        log_ep, log_ev = log['leader_estimate_position'], log['leader_estimate_velocity']
        est_p, est_v = np.empty((nj, L)), np.empty((nj, L))
        log_age = np.empty((K, L), dtype=np.int64)
    mp, mv, mx = log['measured_position'], log['measured_velocity'], log['measured_extra']
    cmd, diag, tp, tv = log['command'], log['diagnostics'], log['true_position'], log['true_velocity']
    ui, internals = log['applied_input'], log['internals']
    done = np.full(B, K)
    status = ['completed'] * B
    cut_faults: dict[int, list[str]] = {}  # a diverged run's faults when it was cut
    report_every = max(1, K // 100)
    previous: np.ndarray | None = None
    commands = np.empty((n_in, L))
    with np.errstate(all='ignore'):  # a diverged lane runs on in NaN until the batch ends
        for k in range(K):
            tk = leader.time(k)
            ref = LeaderSample(ref_p[k], ref_v[k], ref_a[k])
            pos, vel, extra = plant.measure()
            if estimating:  # every estimate of step k from what was sent at step k - 1 (see simulate)
                ages = [g.agent.estimator.age for g in groups]  # of step k - 1
                for g in groups:
                    lanes = g.lanes
                    nbs = {j: (_state_of(previous[:, src], nj, k - 1, ages[0] if len(groups) == 1 else ages[j])
                               if previous is not None else None)
                           for j, src in g.sources.items()}
                    est = g.agent.advance_estimate(k, AgentState(pos[:, lanes], vel[:, lanes], _NOTHING, k), nbs)
                    est_p[:, lanes], est_v[:, lanes] = est.position, est.velocity
                    log_age[k, lanes] = g.agent.estimator.age
                shared = np.concatenate((pos, vel, est_p, est_v))  # (4 n_joints, lanes)
                log_ep[k], log_ev[k] = est_p, est_v
            else:
                shared = np.concatenate((pos, vel))  # (2 n_joints, lanes): one gather per neighbour
            source, sent = (shared, k) if lag == 0 else (previous, k - 1)
            for g in groups:
                a, lanes = g.agent, g.lanes
                own = _state_of(shared[:, lanes], nj, k)
                nbs = {j: (_state_of(source[:, src], nj, sent) if source is not None else None)
                       for j, src in g.sources.items()}
                out = a.control(k, own, extra[:, lanes], nbs, ref)
                u = command_row(out.u, n_in, lanes=True)  # NaN is rejected by the plant, as alone
                commands[:, lanes] = u
                cmd[k, :, lanes] = u
                for col, name in enumerate(diag_names):
                    diag[k, col, lanes] = out.diagnostics[name]
            mp[k] = pos
            mv[k] = vel
            if n_extra:
                mx[k] = extra
            st, diverged = plant.advance(commands)
            tp[k] = st.true_position
            tv[k] = st.true_velocity
            ui[k] = st.applied_input
            internals[k, :nj] = st.disturbance
            if n_internal:
                internals[k, nj:] = st.internals
            previous = shared
            for b in np.flatnonzero((diverged >= 0) & (done == K)):
                done[b] = k + 1
                status[b] = diverged_status(int(diverged[b]), tk)
                cut_faults[b] = plant.lane_faults(b)
            if progress is not None and (k % report_every == 0 or k == K - 1):
                progress(k + 1, K)

    t = step_times(K, first.dt_ns)
    names = dict(joint_names=tuple(p0.joint_names), input_names=tuple(p0.input_names), diagnostic_names=diag_names,
                 internal_names=plant.internal_names(), extra_names=tuple(p0.extra_names))
    out = []
    for b, sc in enumerate(scenarios):
        end = int(done[b])
        followers = [FollowerLog(**names, **{name: np.ascontiguousarray(a[:end, :, i * B + b]) for name, a in log.items()},
                                 **({'leader_estimate_age': log_age[:end, i * B + b].copy()} if estimating else {}))
                     for i in range(n)]
        metadata = run_metadata(sc, 'offline')
        faults = cut_faults[b] if b in cut_faults else plant.lane_faults(b)
        if len(groups) > 1:  # the followers that held their arms on a stale estimate (alike in every lane)
            faults = faults + [line for g in groups for line in g.agent.estimate_faults()]
        metadata['status'] = final_status(faults, status[b])
        if faults:
            metadata['faults'] = json.dumps(faults)
        run_ref = [r[:end] if r.ndim == 2 else np.ascontiguousarray(r[:end, :, b]) for r in (ref_p, ref_v, ref_a)]
        reaching = finite_time_record([_lane_view(*_controller_lane(groups, i, b, B, n)) for i in range(n)],
                                      leader_estimate_entry(sc, run_ref[0], run_ref[1], followers) if estimating else None)
        if reaching is not None:
            metadata['finite_time'] = reaching
        extra: dict[str, Any] = {}
        out.append(RunLog(t=t[:end].copy(), dt=sc.dt, leader_joint_names=tuple(leader.joint_names),
                          reference_position=run_ref[0].copy(), reference_velocity=run_ref[1].copy(),
                          reference_acceleration=run_ref[2].copy(), followers=followers, metadata=metadata,
                          extra=extra))
    return out


_NOTHING = np.zeros(0)


def _state_of(rows: np.ndarray, nj: int, step: int, age: int | None = None) -> AgentState:
    """The shared state in ``rows``, sent at ``step``: position and velocity stacked, (2 n_joints, lanes),
    and the leader estimate's position and velocity after them (its age ``age``) where the run has
    leader estimators."""
    if rows.shape[0] == 2 * nj:
        return AgentState(rows[:nj], rows[nj:], _NOTHING, step)
    return AgentState(rows[:nj], rows[nj:2 * nj], _NOTHING, step, rows[2 * nj:3 * nj], rows[3 * nj:], age)


def _controller_lane(groups: list[_Group], i: int, b: int, B: int, n: int) -> tuple[Any, int, int]:
    """The controller of follower ``i`` of run ``b``, its lane there and its number of lanes."""
    if len(groups) == 1:  # every follower in one controller
        return groups[0].agent.controller, i * B + b, n * B
    return groups[i].agent.controller, b, B


def _lane_view(obj: Any, b: int, B: int) -> Any:
    """A shallow copy of ``obj`` whose lane arrays (last axis B) and lane gains hold only lane ``b``."""
    view = copy.copy(obj)
    for name, value in vars(obj).items():
        if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[-1] == B:
            lane = value[..., b]
            setattr(view, name, float(lane) if lane.ndim == 0 else lane.copy())
        elif name == 'params' and dataclasses.is_dataclass(value):
            setattr(view, name, lane_params(value, b))
    return view
