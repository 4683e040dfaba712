"""Conductor node: starts, paces and ends a run against an external plant (real arms), in wall time.

With ``plant: external`` no node of ours simulates the arms: the hardware (ros2_control, or any
process that speaks the topics) publishes each ``arm_<i>/joint_states`` and takes the commands.
The conductor takes the plant node's other role:

1. once every node of the run is ready, it reports ``running`` with ``start_time_ns``, the ROS
   system time of step 0; step k of the run is the period ``[start + k dt, start + (k+1) dt)``,
   and the followers number the states they receive by it;
2. it publishes ``clock`` (t_k = k dt, on a steady-clock timer at 1/dt), which paces the leader;
3. after the last period it waits for every follower's final state (at most ``stall_timeout``) and
   ends the run ``completed``, or ``degraded: ...`` with what the followers report: more periods
   without a command than the scenario's ``realtime.late_tolerance`` (the hardware held the last
   one), periods without fresh joint states (their watchdogs commanded zero), states lacking a
   mapped joint, commands clamped or not finite.

It runs in ``realtime`` mode only (the hardware's time cannot wait for a slow step).
"""
from __future__ import annotations

import sys
import time
from typing import Any

from ..contract import MSG_CLOCK, TOPIC_CLOCK
from ..core.errors import ConfigError
from ..engine.step import final_status
from .base import ERROR, OK, RUN_TERMINAL, WARN, PacingNode, main_for, msg_class
from .wire import clock_bytes

__all__ = ['ConductorNode', 'follower_faults', 'main']


def follower_faults(number: int, counts: dict[str, Any], dt: float, state_timeout: float, n_steps: int,
                    late_tolerance: float) -> list[str]:
    """The ``faults`` lines of one follower's final counts in a run against an external plant: periods it did not
    command beyond ``late_tolerance`` (the hardware then holds the last command), watchdog episodes, states
    lacking a mapped joint, commands clamped or not finite."""
    out = []
    commanded = int(counts.get('computed', 0)) + int(counts.get('stale_state_steps', 0))
    missed = max(0, n_steps - commanded)
    if missed > late_tolerance * n_steps:
        out.append(f'follower {number}: no command in {missed} of {n_steps} periods ({100.0 * missed / n_steps:.1f} %, '
                   f'tolerance {100.0 * late_tolerance:g} %); it got {int(counts.get("states", 0))} joint states')
    stale = int(counts.get('stale_state_steps', 0))
    if stale:
        out.append(f'follower {number}: no fresh joint states for {stale * dt:.3f} s in '
                   f'{int(counts.get("stale_episodes", 0))} episode(s) (older than {state_timeout:g} s): zero '
                   f'commands ({int(counts.get("zero_commands", 0))})')
    missing = int(counts.get('missing_joint_states', 0))
    if missing:
        out.append(f'follower {number}: {missing} joint_states lacked a mapped joint')
    for key, what in (('clamped_commands', 'commands clamped to the command range'),
                      ('nonfinite_commands', 'commands not finite, sent as zero')):
        n = int(counts.get(key, 0))
        if n:
            out.append(f'follower {number}: {n} {what}')
    return out


class ConductorNode(PacingNode):
    kind = 'conductor'

    def __init__(self) -> None:
        super().__init__()
        if self.mode != 'realtime':
            raise ConfigError('conductor: an external plant runs in realtime mode only (mode:=realtime)')
        if self.plant != 'external':
            raise ConfigError('conductor: conducts runs against an external plant only (plant:=external)')
        self.init_pacing()
        self.pub_clock = self.publisher(TOPIC_CLOCK)
        self.pub_global_clock = (self.create_publisher(msg_class(MSG_CLOCK), TOPIC_CLOCK, self.qos('clock'))
                                 if self.namespace and self.global_topics == 'absolute' else None)
        self.endpoints_done()
        self.k = 0  # periods begun
        self.start_time_ns = 0
        self._t0 = 0
        self._last_period_at: float | None = None
        self.get_logger().info(f'conductor: {self.scenario.n_followers} arms on an external plant, dt '
                               f'{self.scenario.dt:g} s, {self.n_steps} steps')

    def on_ready(self) -> None:
        self._maybe_start()

    def on_peer_status(self, name: str, st: dict[str, Any]) -> None:
        if self.state == 'ready':
            self._maybe_start()
        elif self.state == 'running' and self._last_period_at is not None:
            self._maybe_end()

    def _maybe_start(self) -> None:
        if self.state != 'ready' or not self.settled():
            return
        self.t_start = time.monotonic()
        self._t0 = time.monotonic_ns()
        self.start_time_ns = time.time_ns()
        self.state = 'running'
        self.get_logger().info(f'every node is ready after {self.t_start - self._startup_t0:.2f} s; starting the run')
        self._publish_clock(0)
        self.status_now(force=True)
        self.progress()
        self._tick = self.create_timer(self.scenario.dt, self._on_tick, clock=self.steady)

    def _publish_clock(self, k: int) -> None:
        data = clock_bytes(k * self.dt_ns)
        self.pub_clock.publish(data)
        if self.pub_global_clock is not None:
            self.pub_global_clock.publish(data)

    def _on_tick(self) -> None:
        if self.state != 'running':
            return
        due = (time.monotonic_ns() - self._t0) // self.dt_ns  # the period wall time is in
        if due >= self.n_steps:
            self.k = self.n_steps
            if self._tick is not None:
                self._tick.cancel()
            self._last_period_at = time.monotonic()
            self._maybe_end()
            return
        if due > self.k:
            self.k = int(due)
            self._publish_clock(self.k)
            self.progress()
        self.status_now()

    def _followers_final(self) -> list[dict[str, Any]] | None:
        finals = [self.peers.get(f'follower_{i + 1}', {}) for i in range(self.scenario.n_followers)]
        return finals if all(st.get('state') in ('done', 'failed') for st in finals) else None

    def _maybe_end(self) -> None:
        finals = self._followers_final()
        if finals is None:
            return
        hw = self.scenario.hardware_spec()
        faults = []
        for i, st in enumerate(finals):
            if st.get('state') == 'failed':
                faults.append(f'follower {i + 1} failed: {st.get("reason", "")}')
            faults += follower_faults(i + 1, {**(st.get('counts') or {}), 'computed': st.get('steps', 0)},
                                      self.scenario.dt, hw.state_timeout, self.n_steps,
                                      self.scenario.realtime.late_tolerance)
        self.faults = faults
        failed = any(st.get('state') == 'failed' for st in finals)
        self._end_run('failed' if failed else 'completed',
                      ('failed: ' + '; '.join(faults)) if failed else final_status(faults))

    def _end_run(self, state: str, status: str) -> None:
        if not self.end_run(state, status):
            return
        ran = f' after {self.k} periods in {self.t_end - self.t_start:.2f} s' if self.t_start else ' before it started'
        (self.get_logger().info if status == 'completed' else self.get_logger().error)(f'run {status}{ran}')

    def stats(self) -> dict[str, Any]:
        wall = (self.t_end or time.monotonic()) - self.t_start if self.t_start else 0.0
        sim_t = self.k * self.scenario.dt
        return {'mode': self.mode, 'plant': 'external', 'steps': self.k, 'n_steps': self.n_steps,
                'sim_time': round(sim_t, 9), 'wall_time': round(wall, 4),
                'rtf': round(sim_t / wall, 4) if wall > 0 else None, 'start_time_ns': self.start_time_ns,
                'published': {}}

    def on_watchdog(self, now: float) -> None:
        if self.state == 'running':
            self.status_now()
            limit = self.param['stall_timeout']
            if self._last_period_at is not None and now - self._last_period_at > limit:
                waiting = [f'follower_{i + 1}' for i in range(self.scenario.n_followers)
                           if self.peers.get(f'follower_{i + 1}', {}).get('state') not in ('done', 'failed')]
                self._end_run('failed', f'failed: no final state from {", ".join(waiting)} {limit:g} s after the '
                              'last period')
        elif self.state == 'ready':
            self.check_startup(now)

    def hardware_id(self) -> str:
        return f'arms 1-{self.scenario.n_followers} (external)'

    def diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        level, message, values = super().diagnostics()
        if self.state in ('running', *RUN_TERMINAL):
            level = ERROR if self.state in ('failed', 'stopped') else (WARN if self.faults else OK)
            message = self.run_status or f'running: period {self.k} of {self.n_steps}'
            values.update(steps=self.k, n_steps=self.n_steps)
        return level, message, values


def main(args: list[str] | None = None) -> int:
    return main_for(ConductorNode, args)


if __name__ == '__main__':
    sys.exit(main())
