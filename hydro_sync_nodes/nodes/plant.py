"""Plant node: every follower's simulated arm, a thin adapter around :class:`~hydro_sync_nodes.engine.agents.PlantSimulator`.

Publishes ``/arm_<i>/joint_states`` (the sensor output of step k: the joints), ``/arm_<i>/actuator_states``
(the measured actuator states of step k, where the plant has some), ``/arm_<i>/plant_state`` and
``/arm_<i>/plant_internals`` (true state, applied input and internals over step k),
``/clock`` (sim time t_k) and, every :func:`~hydro_sync_nodes.engine.viz.viz_every`-th step,
``/viz/arms`` (the markers of the true state, the bytes the offline export writes);
subscribes every ``/arm_<i>/command``. Topic names are relative to the node's namespace. Disturbances, perturbations,
sensor delay and noise, saturation and rate limit are all inside ``PlantSimulator``.

Per step k:

1. (before) ``joint_states`` k and ``/clock`` t_k are out;
2. the commands of step k are taken (see the modes below) and the simulator integrates
   ``[t_k, t_k+1)`` (the scenario's integrator and sub-steps);
3. it measures step k+1 and publishes ``joint_states`` k+1 and ``/clock`` t_k+1 first (they
   are on the critical path), then ``plant_state`` k and ``plant_internals`` k.

``lockstep``: step k is integrated when every follower's command of step k has arrived
(commands are buffered by stamp) and the recorder is at most ``recorder_window`` steps behind.
A follower whose liveliness is lost, or no step for ``stall_timeout`` s of wall time, fails
the run with a message naming the follower (the run never hangs).

``realtime``: a steady-clock timer ticks at 1/dt; on each tick the plant integrates the steps
that wall time has reached (at most ``max_catchup`` per tick, after which sim time slips).
A command that has not arrived when its step is integrated is *late*: the arm gets the
newest command received so far (held). An arm whose command stream missed its QoS deadline
(``DEADLINE_PERIODS`` periods without any command) gets 0, the centred valve, until commands
arrive again (counted, the first episodes logged); an arm whose follower lost liveliness is
centred for good, logged as an error and listed in the run's ``faults``, and the run ends
``degraded: ...`` instead of ``completed``; so does a run with any centred valve, slipped sim
time, or more late periods than the scenario's ``realtime.late_tolerance`` (default 1 %).
Counts and state-to-command latencies (wall time from publishing ``joint_states`` k to receiving
``command`` k) are published in the node status and end up in the bag metadata (``run_stats``).
"""
from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np

from ..bag.markers import encode_marker_array
from ..contract import ACTUATOR_LEAF, MSG_CLOCK, TOPIC_CLOCK, TOPIC_VIZ, arm_topic, joint_name
from ..core.errors import ConfigError
from ..engine.agents import PlantSimulator
from ..engine.step import diverged_status, final_status, realtime_shortfalls, step_time
from ..engine.viz import arms_view, viz_every
from .base import ERROR, OK, RUN_TERMINAL, WARN, PacingNode, main_for, msg_class
from .qos import LIVELINESS_LEASE
from .wire import clock_bytes, joint_state_wire, stamp_ns

__all__ = ['WINDOW_DIRECT', 'WINDOW_TOPICS', 'PlantNode', 'main', 'recorder_window']

_MAX_LATENCY_SAMPLES = 4_000_000
_RECENT = 2000  # steps the running figures cover


WINDOW_DIRECT = 2048
WINDOW_TOPICS = 256


def recorder_window(recording: str) -> int:
    """The default ``recorder_window`` [steps]: with direct recording the messages wait in the record socket's
    buffer, so the plant may run further ahead (the recorder's progress arrives only every 50 ms); through
    topics they wait in each publisher's DDS history (``STREAM_DEPTH`` messages), which the window must fit."""
    return WINDOW_DIRECT if recording == 'direct' else WINDOW_TOPICS


def _percentiles_ms(values: np.ndarray) -> dict[str, float | int | None]:
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {'n': 0, 'p50': None, 'p99': None, 'max': None}
    p50, p99 = np.percentile(v, [50.0, 99.0])
    return {'n': int(v.size), 'p50': round(float(p50) / 1e6, 4), 'p99': round(float(p99) / 1e6, 4),
            'max': round(float(v.max()) / 1e6, 4)}


class PlantNode(PacingNode):
    kind = 'plant'

    def __init__(self) -> None:
        super().__init__()
        sc = self.scenario
        self.sim = PlantSimulator(sc)
        n = self.n = sc.n_followers
        self.window = int(self.param['recorder_window']) or recorder_window(self.recording)
        self.max_catchup = int(self.param['max_catchup'])
        if self.window < 1 or self.max_catchup < 1:
            raise ConfigError('plant: parameter recorder_window must be >= 0 and max_catchup >= 1')
        self.init_pacing()

        self.js_out, self.as_out, self.ps_out, self.pi_out, self.cmd_in = [], [], [], [], []
        for i, p in enumerate(self.sim.plants):
            joints = [joint_name(i, j) for j in p.joint_names]
            self.js_out.append(joint_state_wire(joints, p.n_joints, p.n_joints, 0))
            extras = [joint_name(i, e) for e in p.extra_names]
            self.as_out.append(joint_state_wire(extras, len(extras), 0, 0))
            self.ps_out.append(joint_state_wire(joints, p.n_joints, p.n_joints, p.n_inputs))
            self.pi_out.append(joint_state_wire(list(self.sim.internal_names(i)), len(self.sim.internal_names(i)), 0, 0))
            self.cmd_in.append(joint_state_wire([joint_name(i, u) for u in p.input_names], 0, 0, p.n_inputs))
        self.zero_cmd = [np.zeros(p.n_inputs) for p in self.sim.plants]

        self.pub_js = [self.publisher(arm_topic(i, 'joint_states')) for i in range(n)]
        self.pub_as = [self.publisher(arm_topic(i, ACTUATOR_LEAF)) for i in range(n)] if self.actuators else []
        self.pub_ps = [self.publisher(arm_topic(i, 'plant_state')) for i in range(n)]
        self.pub_pi = [self.publisher(arm_topic(i, 'plant_internals')) for i in range(n)]
        self.pub_clock = self.publisher(TOPIC_CLOCK)  # the run's clock: paces its leader
        # where ROS tools listen (use_sim_time nodes): /clock itself, also in a namespaced run
        self.pub_global_clock = (self.create_publisher(msg_class(MSG_CLOCK), TOPIC_CLOCK, self.qos('clock'))
                                 if self.namespace and self.global_topics == 'absolute' else None)
        self.pub_viz = self.publisher(TOPIC_VIZ)
        self.viz = arms_view(sc.resolved_yaml(), n, self.sim.plants[0].joint_names)
        self.viz_every = viz_every(self.dt_ns)
        self.n_viz = 0
        for i in range(n):
            self.subscription(arm_topic(i, 'command'), lambda data, i=i: self._on_command(i, data),
                              deadline=lambda ev, i=i: self._on_deadline(i, ev),
                              liveliness=lambda ev, i=i: self._on_liveliness(i, ev))
        self.endpoints_done()

        K = self.n_steps
        self.k = 0  # next step to integrate
        self.cmd_buf: list[dict[int, np.ndarray]] = [{} for _ in range(n)]
        self.last_cmd: list[np.ndarray | None] = [None] * n
        self.last_cmd_step = [-1] * n
        self.stale = [False] * n
        self.dead = [False] * n
        self.rows = min(K, max(1, _MAX_LATENCY_SAMPLES // n))
        self.pub_wall = np.zeros((self.rows, n), dtype=np.int64)
        self.latency = np.full((self.rows, n), np.nan)
        self.recorded_steps = 0
        self.counts = {
            'late': [0] * n,  # steps integrated without that follower's command of the step (held)
            'late_arrivals': [0] * n,  # commands that arrived after their step was integrated
            'centred': [0] * n,  # steps with the valve centred (deadline missed or liveliness lost)
            'deadline_missed': [0] * n,
            'late_periods': 0,  # steps with at least one late or centred arm
            'slipped_steps': 0,  # realtime: steps sim time slipped behind wall time
            'bad_messages': 0,
        }
        self.tick_late_ns: list[int] = []
        self.stale_episodes = [0] * n
        self.n_measured = 0
        self._t0_ns = 0
        self._period_ns = self.dt_ns
        self.get_logger().info(f'plant: {n} x {sc.plant.kind}, dt {sc.dt:g} s, {K} steps, {sc.integrator.method} '
                               f'x{sc.integrator.substeps}, {self.mode}')

    # ------------------------------------------------------------------ start

    def on_ready(self) -> None:
        self._maybe_start()

    def on_peer_status(self, name: str, st: dict[str, Any]) -> None:
        if name == 'recorder':
            self.recorded_steps = int(st.get('steps', self.recorded_steps) or 0)
            if self.state == 'running' and self.mode == 'lockstep':
                self._lockstep_advance()
        if self.state == 'ready':
            self._maybe_start()

    def _maybe_start(self) -> None:
        if self.state != 'ready' or not self.settled():
            return
        self.get_logger().info(f'every node is ready after {time.monotonic() - self._startup_t0:.2f} s; '
                               f'starting the run ({self.mode})')
        self.t_start = time.monotonic()
        self.state = 'running'
        self._publish_measurement(0)
        self.status_now(force=True)
        self.progress()
        if self.mode == 'realtime':
            self._t0_ns = time.monotonic_ns()
            self._tick = self.create_timer(self.scenario.dt, self._on_tick, clock=self.steady)

    def _publish_measurement(self, k: int) -> None:
        """Measure step k (the sensor chain) and publish ``joint_states`` k and ``/clock`` t_k."""
        stamp = k * self.dt_ns
        self.n_measured = k + 1
        clock = clock_bytes(stamp)
        self.pub_clock.publish(clock)
        if self.pub_global_clock is not None:
            self.pub_global_clock.publish(clock)
        row = k if k < self.rows else -1
        for i, m in enumerate(self.sim.measure()):
            w = self.js_out[i]
            w.fields['position'][:] = m.position
            w.fields['velocity'][:] = m.velocity
            w.set_stamp(stamp)
            if row >= 0:
                self.pub_wall[row, i] = time.monotonic_ns()
            self.pub_js[i].publish(w.pack())
            if self.pub_as:
                a = self.as_out[i]
                a.fields['position'][:] = m.extra
                a.set_stamp(stamp)
                self.pub_as[i].publish(a.pack())

    # ------------------------------------------------------------------ one step

    def _advance(self, commands: list[np.ndarray], repeats: list[bool] | None = None) -> None:
        k = self.k
        before = list(self.sim.rejected)
        steps, diverged = self.sim.advance(commands, repeats)
        if self.sim.rejected != before and sum(before) < 3:  # the first few are logged, all are counted
            who = [i + 1 for i, (a, b) in enumerate(zip(before, self.sim.rejected)) if a != b]
            self.get_logger().error(f'step {k}: rejected the command of follower(s) {who} (not finite, wrong '
                                    f'length or outside the input range); holding the previous one')
        self.k = k + 1
        if diverged is None and self.k < self.n_steps:
            self._publish_measurement(self.k)
        stamp = k * self.dt_ns
        for i, st in enumerate(steps):
            w = self.ps_out[i]
            f = w.fields
            f['position'][:] = st.true_position
            f['velocity'][:] = st.true_velocity
            f['effort'][:] = st.applied_input
            w.set_stamp(stamp)
            self.pub_ps[i].publish(w.pack())
            w = self.pi_out[i]
            nj = st.disturbance.shape[0]
            w.fields['position'][:nj] = st.disturbance
            w.fields['position'][nj:] = st.internals
            w.set_stamp(stamp)
            self.pub_pi[i].publish(w.pack())
        if k % self.viz_every == 0:
            self.pub_viz.publish(encode_marker_array(stamp, self.viz.markers([st.true_position.tolist()
                                                                              for st in steps])))
            self.n_viz += 1
        self.progress()
        if (diverged is not None or self.k >= self.n_steps) and not any('rejected' in f for f in self.faults):
            self.faults.extend(self.sim.rejection_faults())  # listed as the offline engine lists them
        if diverged is not None:
            self._end_run('failed', diverged_status(diverged, step_time(k, self.dt_ns)))
        elif self.k >= self.n_steps:
            shortfalls = (realtime_shortfalls(self.counts, self.k, self.scenario.realtime)
                          if self.mode == 'realtime' else [])
            self._end_run('completed', final_status(self.faults + shortfalls))
        else:
            self.status_now()

    def _on_command(self, i: int, data: bytes) -> None:
        w = self.cmd_in[i]
        k, rest = divmod(stamp_ns(data), self.dt_ns)
        if rest or not w.matches(data):
            self.counts['bad_messages'] += 1
            if self.counts['bad_messages'] <= 3:
                self.get_logger().error(f'dropped a command of follower {i + 1} whose layout or stamp does not fit')
            return
        now = time.monotonic_ns()
        if 0 <= k < self.rows:
            self.latency[k, i] = now - self.pub_wall[k, i]
        u = w.read(data, 'effort')
        if self.stale[i]:
            self.stale[i] = False
            if sum(self.stale_episodes) <= 5:
                self.get_logger().info(f'follower {i + 1}: commands again at step {k}')
        if k > self.last_cmd_step[i] and np.isfinite(u).all():  # an invalid command is never held for late steps
            self.last_cmd[i], self.last_cmd_step[i] = u, k
        if self.state != 'running':
            return
        if k < self.k:
            self.counts['late_arrivals'][i] += 1
            return
        self.cmd_buf[i][k] = u
        if self.mode == 'lockstep' and k == self.k:
            self._lockstep_advance()

    # ------------------------------------------------------------------ lockstep

    def _lockstep_advance(self) -> None:
        while self.state == 'running':
            k = self.k
            if any(k not in buf for buf in self.cmd_buf):
                return
            if k - self.recorded_steps > self.window:
                return
            self._advance([buf.pop(k) for buf in self.cmd_buf])

    # ------------------------------------------------------------------ realtime

    def _on_tick(self) -> None:
        if self.state != 'running':
            return
        now = time.monotonic_ns()
        due = (now - self._t0_ns) // self._period_ns  # steps whose period has ended by now
        behind = due - self.k
        if behind <= 0:
            return
        if len(self.tick_late_ns) < _MAX_LATENCY_SAMPLES:
            self.tick_late_ns.append(now - (self._t0_ns + due * self._period_ns))
        if behind > self.max_catchup:
            slip = behind - self.max_catchup
            self._t0_ns += slip * self._period_ns
            self.counts['slipped_steps'] += slip
            behind = self.max_catchup
        for _ in range(behind):
            if self.state != 'running':
                return
            self._advance(*self._realtime_commands())

    def _realtime_commands(self) -> tuple[list[np.ndarray], list[bool]]:
        """The commands of step k, and which of them are the last command held for a late one."""
        k = self.k
        out = []
        repeats = []
        late_period = False
        c = self.counts
        for i, buf in enumerate(self.cmd_buf):
            u = buf.pop(k, None)
            for s in [s for s in buf if s < k]:
                del buf[s]
            held = False
            if self.dead[i] or self.stale[i]:
                u = self.zero_cmd[i]
                c['centred'][i] += 1
                late_period = True
            elif u is None:
                c['late'][i] += 1
                late_period = True
                held = self.last_cmd[i] is not None
                u = self.last_cmd[i] if held else self.zero_cmd[i]
            out.append(u)
            repeats.append(held)
        if late_period:
            c['late_periods'] += 1
        return out, repeats

    # ------------------------------------------------------------------ QoS events

    def _t_now(self) -> float:
        return step_time(self.k, self.dt_ns)

    def _on_deadline(self, i: int, ev: Any) -> None:
        if self.state != 'running' or self.mode != 'realtime':
            return
        self.counts['deadline_missed'][i] += 1
        if not self.stale[i]:
            self.stale[i] = True
            self.stale_episodes[i] += 1
            n = sum(self.stale_episodes)
            if n <= 5 or n % 100 == 0:
                self.get_logger().warning(
                    f'follower {i + 1}: no command within the deadline at t = {self._t_now():.3f} s; valve '
                    f'centred until commands resume (episode {n} of the run)')

    def _on_liveliness(self, i: int, ev: Any) -> None:
        if self.state != 'running':
            return
        if ev.not_alive_count_change > 0 and ev.alive_count == 0:
            if self.mode == 'lockstep':
                missing = [j + 1 for j, buf in enumerate(self.cmd_buf) if self.k not in buf]
                self._end_run('failed', f'failed: follower {i + 1} lost (liveliness lease {LIVELINESS_LEASE:g} s '
                              f'expired) at step {self.k} (t = {self._t_now():.6g} s); waiting for the command of '
                              f'follower(s) {missing}')
            elif not self.dead[i]:
                self.dead[i] = True
                msg = (f'follower {i + 1} lost (liveliness) at t = {self._t_now():.3f} s; its valve is centred '
                       'from then on')
                self.get_logger().error(msg)
                self.faults.append(msg)
        elif ev.alive_count_change > 0 and self.dead[i]:
            self.dead[i] = False
            msg = f'follower {i + 1} alive again at t = {self._t_now():.3f} s'
            self.get_logger().warning(msg)
            self.faults.append(msg)

    # ------------------------------------------------------------------ status and end

    def stats(self) -> dict[str, Any]:
        """Progress, counts and latencies; while running, percentiles cover the last steps only (cheap)."""
        wall = (self.t_end or time.monotonic()) - self.t_start if self.t_start else 0.0
        sim_t = self.k * self.scenario.dt
        end = min(self.k, self.rows)
        first = 0 if self.state in RUN_TERMINAL else max(0, end - _RECENT)
        ticks = self.tick_late_ns if self.state in RUN_TERMINAL else self.tick_late_ns[-_RECENT:]
        out: dict[str, Any] = {
            'mode': self.mode,
            'steps': self.k,
            'recorded_steps': self.recorded_steps,  # complete steps the recorder reported holding
            'n_steps': self.n_steps,
            'sim_time': round(sim_t, 9),
            'wall_time': round(wall, 4),
            'rtf': round(sim_t / wall, 4) if wall > 0 else None,
            'latency_ms': _percentiles_ms(self.latency[first:end].ravel()),
            'stale_episodes': self.stale_episodes,
            'rejected_commands': list(self.sim.rejected),
            **{key: value for key, value in self.counts.items()},
        }
        measured = ('joint_states', ACTUATOR_LEAF) if self.actuators else ('joint_states',)
        out['published'] = {arm_topic(i, leaf): (self.n_measured if leaf in measured else self.k)
                            for i in range(self.n) for leaf in (*measured, 'plant_state', 'plant_internals')}
        out['published'][TOPIC_VIZ] = self.n_viz
        if self.mode == 'realtime':
            out['late_period_share'] = round(self.counts['late_periods'] / self.k, 6) if self.k else None
            out['tick_lateness_ms'] = _percentiles_ms(np.array(ticks, dtype=float))
        return out

    def _end_run(self, state: str, status: str) -> None:
        if not self.end_run(state, status):
            return
        st = self.stats()
        line = (f'run {status} after {st["steps"]} steps ({st["sim_time"]:g} s sim) in {st["wall_time"]:.2f} s wall, '
                f'real-time factor {st["rtf"]}; state-to-command latency {st["latency_ms"]}')
        if self.mode == 'realtime':
            line += (f'; late periods {self.counts["late_periods"]} ({st["late_period_share"]}), late per follower '
                     f'{self.counts["late"]}, centred {self.counts["centred"]}, slipped {self.counts["slipped_steps"]}')
        (self.get_logger().info if state == 'completed' else self.get_logger().error)(line)

    def on_watchdog(self, now: float) -> None:
        if self.state == 'running':
            self.status_now()
            limit = self.param['stall_timeout']
            if now - self.last_progress > limit:
                missing = [i + 1 for i, buf in enumerate(self.cmd_buf) if self.k not in buf]
                if self.mode == 'lockstep' and not missing:
                    why = f'the recorder is {self.k - self.recorded_steps} steps behind'
                else:
                    why = f'no command from follower(s) {missing}'
                self._end_run('failed', f'failed: stalled at step {self.k} (t = {self._t_now():.6g} s): {why} '
                              f'for {limit:g} s')
        elif self.state == 'ready':
            self.check_startup(now)

    def hardware_id(self) -> str:
        return f'arms 1-{self.n} ({self.scenario.plant.kind})'

    def diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        level, message, values = super().diagnostics()
        if self.state in ('running', *RUN_TERMINAL):
            st = self.stats()
            c = self.counts
            trouble = (sum(c['late']) + sum(c['centred']) + c['bad_messages'] + c['slipped_steps']
                       + sum(self.sim.rejected))
            if self.state in ('failed', 'stopped'):
                level = ERROR
            elif trouble or any(self.dead) or self.run_status.startswith(('degraded', 'incomplete')):
                level = WARN
            else:
                level = OK
            message = self.run_status or f'running: step {self.k} of {self.n_steps}'
            keep = ('steps', 'n_steps', 'sim_time', 'wall_time', 'rtf', 'latency_ms', 'late', 'late_arrivals',
                    'centred', 'deadline_missed', 'late_periods', 'slipped_steps', 'bad_messages',
                    'rejected_commands', 'late_period_share')
            values.update({key: st[key] for key in keep if key in st})
        return level, message, values


def main(args: list[str] | None = None) -> int:
    return main_for(PlantNode, args)


if __name__ == '__main__':
    sys.exit(main())
