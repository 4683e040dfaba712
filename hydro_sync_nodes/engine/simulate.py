"""Offline engine: one process, the same discrete-time semantics as the distributed system.

Per control step ``k`` (``t_k = k * dt``, stamps ``k * dt_ns`` nanoseconds):

1. the leader samples the reference at ``t_k``;
2. each follower's sensor measures its plant state (delay buffer, then noise);
3. each follower shares ``(measured position, velocity, last commanded acceleration)``;
4. each follower's controller runs on its own measurement, the shared states of its graph
   neighbours — of step ``k`` (``neighbour_data: same_step``) or of step ``k-1``
   (``previous_step``: a one-sample communication delay, ``None`` at ``k = 0``) — and the
   reference if it is pinned;
5. the actuator applies saturation and rate limit; the disturbance ``d_i(t_k)`` is sampled;
6. every plant integrates ``[t_k, t_{k+1})`` with input and disturbance held.

The follower nodes and the plant node follow the same rule with the same core objects, so a
lockstep distributed run reproduces this engine's bag.
"""
from __future__ import annotations

import dataclasses
import math
import platform
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import __version__
from ..contract import CONTRACT_VERSION
from ..core.controllers import make_controller
from ..core.controllers.base import Controller
from ..core.integrators import integrate
from ..core.nonideal import Actuator, Sensor
from ..core.plants.base import Plant
from ..core.types import AgentState, ControlInput
from .runlog import FollowerLog, RunLog
from .scenario import Scenario

__all__ = ['Follower', 'build_followers', 'run_metadata', 'simulate']

ProgressFn = Callable[[int, int], None]


@dataclass
class Follower:
    """Everything the engine keeps for follower ``index``: the plant side and the controller side."""

    index: int
    plant: Plant
    controller: Controller
    sensor: Sensor
    actuator: Actuator
    disturbance: object
    state: np.ndarray


def build_followers(scenario: Scenario) -> list[Follower]:
    """Fresh plants, controllers, sensors and actuators for every follower of the scenario."""
    out = []
    for i in range(scenario.n_followers):
        plant = scenario.true_plant(i)
        controller = make_controller(
            scenario.controller.name, scenario.controller.params, scenario.topology.local(i), scenario.nominal_plant(i)
        )
        out.append(
            Follower(
                index=i,
                plant=plant,
                controller=controller,
                sensor=Sensor(scenario.sensor, scenario.seed, i),
                actuator=Actuator(scenario.actuator, plant.n_inputs),
                disturbance=scenario.build_disturbance(i),
                state=plant.initial_state(scenario.plant.initial_positions[i], scenario.plant.initial_velocities[i]),
            )
        )
    return out


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {'hydro_sync_nodes': __version__, 'python': platform.python_version()}
    for pkg in ('numpy', 'rosbags', 'mcap', 'ros-jazzy-rclpy'):
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            pass
    return out


def run_metadata(scenario: Scenario, engine: str) -> dict[str, str]:
    """The ``hydro_sync`` metadata record: resolved config, versions and run facts (all strings)."""
    import json

    return {
        'contract_version': CONTRACT_VERSION,
        'engine': engine,
        'scenario': scenario.name,
        'controller': scenario.controller.name,
        'seed': str(scenario.seed),
        'n_followers': str(scenario.n_followers),
        'dt': repr(scenario.dt),
        'neighbour_data': scenario.neighbour_data,
        'injection_times': json.dumps(list(scenario.injection_times())),
        'metrics': json.dumps(dataclasses.asdict(scenario.metrics)),
        'config_yaml': scenario.resolved_yaml(),
        'versions': json.dumps(_versions(), sort_keys=True),
    }


def simulate(scenario: Scenario, *, progress: ProgressFn | None = None) -> RunLog:
    """Run ``scenario`` and return its :class:`RunLog`.

    If a plant state becomes non-finite the run stops there: the log is cut to the steps
    completed and ``metadata['status']`` says where it diverged (the data up to then is kept).
    """
    K = scenario.n_steps
    dt = scenario.dt
    dt_ns = scenario.dt_ns
    reference = scenario.build_reference()
    followers = build_followers(scenario)
    topology = scenario.topology
    neighbours = [topology.neighbours(i) for i in range(topology.n)]
    pinned = [topology.pinning[i] > 0.0 for i in range(topology.n)]
    same_step = scenario.neighbour_data == 'same_step'
    method, substeps = scenario.integrator.method, scenario.integrator.substeps

    nj = followers[0].plant.n_joints
    t = np.arange(K, dtype=np.int64) * dt_ns / 1e9
    ref_p = np.empty((K, nj))
    ref_v = np.empty((K, nj))
    ref_a = np.empty((K, nj))
    logs: list[FollowerLog] = []
    for f in followers:
        p, c = f.plant, f.controller
        n_in, n_ex, n_dg = p.n_inputs, len(p.extra_names), len(c.diagnostic_names)
        internal_names = tuple(f'disturbance/{j}' for j in p.joint_names) + tuple(p.internal_names)
        logs.append(
            FollowerLog(
                joint_names=tuple(p.joint_names),
                input_names=tuple(p.input_names),
                diagnostic_names=tuple(c.diagnostic_names),
                internal_names=internal_names,
                extra_names=tuple(p.extra_names),
                measured_position=np.empty((K, nj)),
                measured_velocity=np.empty((K, nj)),
                measured_extra=np.empty((K, n_ex)),
                shared_acceleration=np.empty((K, nj)),
                command=np.empty((K, n_in)),
                diagnostics=np.empty((K, n_dg)),
                true_position=np.empty((K, nj)),
                true_velocity=np.empty((K, nj)),
                applied_input=np.empty((K, n_in)),
                internals=np.empty((K, len(internal_names))),
            )
        )

    last_acc = [np.full(nj, np.nan) for _ in followers]
    prev_shared: list[AgentState | None] = [None] * len(followers)
    status = 'completed'
    done = K
    report_every = max(1, K // 100)
    for k in range(K):
        tk = int(k * dt_ns) / 1e9
        ref = reference(tk)
        ref_p[k], ref_v[k], ref_a[k] = ref.position, ref.velocity, ref.acceleration
        measured = []
        shared_now: list[AgentState | None] = []
        for f in followers:
            x = f.state
            pos, vel, extra = f.sensor.measure(f.plant.positions(x), f.plant.velocities(x), f.plant.extra_states(x))
            measured.append(extra)
            shared_now.append(AgentState(pos, vel, last_acc[f.index]))
        source = shared_now if same_step else prev_shared
        inputs = []
        for f, log in zip(followers, logs):
            i = f.index
            own = shared_now[i]
            inp = ControlInput(
                t=tk,
                dt=dt,
                own=own,
                neighbours={j: source[j] for j in neighbours[i]},
                leader=ref if pinned[i] else None,
                extra=measured[i],
            )
            out = f.controller.step(inp)
            u = f.actuator.apply(out.u, dt)
            d = f.disturbance(tk)
            x = f.state
            log.measured_position[k] = own.position
            log.measured_velocity[k] = own.velocity
            log.measured_extra[k] = measured[i]
            log.shared_acceleration[k] = own.acceleration
            log.command[k] = out.u
            log.diagnostics[k] = [out.diagnostics[name] for name in f.controller.diagnostic_names]
            log.true_position[k] = f.plant.positions(x)
            log.true_velocity[k] = f.plant.velocities(x)
            log.applied_input[k] = u
            log.internals[k, :nj] = d
            log.internals[k, nj:] = f.plant.internals(x, u)
            last_acc[i] = np.array(out.acceleration, dtype=float)
            inputs.append((u, d))
        diverged = None
        for f, (u, d) in zip(followers, inputs):
            f.state = integrate(f.plant, tk, f.state, u, d, dt, method, substeps)
            if diverged is None and not np.all(np.isfinite(f.state)):
                diverged = f.index
        prev_shared = shared_now
        if diverged is not None:
            done = k + 1
            status = f'diverged: follower {diverged + 1} state became non-finite after t = {tk:.6g} s'
            break
        if progress is not None and (k % report_every == 0 or k == K - 1):
            progress(k + 1, K)

    if done < K:
        t = t[:done]
        ref_p, ref_v, ref_a = ref_p[:done], ref_v[:done], ref_a[:done]
        for log in logs:
            for name in ('measured_position', 'measured_velocity', 'measured_extra', 'shared_acceleration',
                         'command', 'diagnostics', 'true_position', 'true_velocity', 'applied_input', 'internals'):
                setattr(log, name, getattr(log, name)[:done])
    metadata = run_metadata(scenario, 'offline')
    metadata['status'] = status
    extra = {}
    bound = getattr(followers[0].controller, 'reaching_time_bound', None)
    if callable(bound):
        try:
            extra['reaching_time_bound'] = [float(f.controller.reaching_time_bound()) for f in followers]
        except Exception:  # noqa: BLE001 - an optional report must never break a run
            pass
    return RunLog(
        t=t,
        dt=dt,
        leader_joint_names=tuple(followers[0].plant.joint_names),
        reference_position=ref_p,
        reference_velocity=ref_v,
        reference_acceleration=ref_a,
        followers=logs,
        metadata=metadata,
        extra=extra,
    )


def timed_simulate(scenario: Scenario, progress: ProgressFn | None = None) -> tuple[RunLog, float]:
    """:func:`simulate` plus its wall time [s]."""
    start = time.perf_counter()
    log = simulate(scenario, progress=progress)
    return log, time.perf_counter() - start


def is_finite_run(log: RunLog) -> bool:
    return log.metadata.get('status') == 'completed' and all(
        math.isfinite(float(np.max(np.abs(f.true_position)))) for f in log.followers
    )
