"""Simulated arms on their own, as real arms behind ros2_control would be: no part of a run.

``hydrosync_hardware_sim --ros-args -p scenario:=CONFIG [-p command_interface:=float64_multi_array]``
integrates every follower's arm of the scenario (:class:`~hydro_sync_nodes.engine.agents.PlantSimulator`:
the same plant, disturbances, sensors and actuator limits as the plant node) on its own steady-clock
timer at 1/dt, and speaks the topics a ros2_control system with a ``joint_state_broadcaster`` and a
forward command controller per arm would:

- publishes ``arm_<i>/joint_states`` (``sensor_msgs/JointState``: the joints only, under the names of
  the scenario's ``hardware.joints`` map, position and velocity, stamped with ROS time now) and, for a
  plant with actuator states (chamber pressures), ``arm_<i>/actuator_states`` (their values in
  ``position``, names mapped the same way);
- takes ``arm_<i>/command`` (``JointState`` effort) or, with ``command_interface:=float64_multi_array``,
  ``arm_<i>/effort_controller/commands`` (``std_msgs/Float64MultiArray``), and applies the newest
  command of each arm until the next one (zero before the first).

It does not take part in a run's start-up handshake and nobody paces it: ``hydrosync run CONFIG --plant
external --mode realtime`` beside it runs the leader and followers against it. Its arms hold still until
the first command arrives (time 0 of its disturbances is that moment), so a run's disturbances fall
where its scenario puts them. ``silence:=ARM:FROM:TO`` stops an arm's joint_states for a while (times
from the first command), as a failed sensor would.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..contract import ACTUATOR_LEAF, arm_topic, joint_name, relative
from ..core.errors import ConfigError
from ..engine.agents import PlantSimulator
from ..engine.scenario import load_scenario
from . import params
from .base import run_nodes
from .graph_spec import COMMAND_INTERFACES, HARDWARE_COMMANDS
from .wire import joint_state_wire

__all__ = ['HardwareSimNode', 'main', 'parse_silence']

_MAX_CATCHUP = 5


def parse_silence(text: str, n_arms: int) -> list[tuple[int, float, float]]:
    """``[(arm index, from, to)]`` of ``'ARM:FROM:TO,...'`` (seconds; TO ``inf``, or empty, for good).

    Raises:
        ConfigError: one line naming the entry.
    """
    out = []
    for entry in filter(None, (e.strip() for e in text.split(','))):
        parts = entry.split(':')
        try:
            if len(parts) not in (2, 3):
                raise ValueError
            arm = int(parts[0])
            start = float(parts[1])
            end = float(parts[2]) if len(parts) == 3 and parts[2] else math.inf
        except ValueError:
            raise ConfigError(f'hardware_sim: parameter silence: {entry!r} is not ARM:FROM:TO (e.g. 2:5.0:7.5)') from None
        if not 1 <= arm <= n_arms or not 0.0 <= start < end:
            raise ConfigError(f'hardware_sim: parameter silence: {entry!r}: arm must be 1..{n_arms} and '
                              '0 <= FROM < TO')
        out.append((arm - 1, start, end))
    return out


class HardwareSimNode(Node):
    """Run by :func:`~hydro_sync_nodes.nodes.base.run_nodes`, as the run's nodes are."""

    exit_code = 0  # also when stopped by run_for, a divergence or a signal: the arms have no run to fail

    def __init__(self) -> None:
        super().__init__('hardware_sim')
        values = {}
        for p in params.for_kind('hardware_sim'):
            values[p.name] = self.declare_parameter(p.name, p.default).value
        if not values['scenario']:
            raise ConfigError('hardware_sim: parameter scenario is required; e.g. --ros-args -p scenario:=CONFIG.yaml')
        self.interface = values['command_interface']
        if self.interface not in COMMAND_INTERFACES:
            raise ConfigError(f'hardware_sim: parameter command_interface must be one of '
                              f'{", ".join(COMMAND_INTERFACES)}, got {self.interface!r}')
        sc = self.scenario = load_scenario(values['scenario'])
        self.sim = PlantSimulator(sc)
        n = self.n = sc.n_followers
        self.silence = parse_silence(values['silence'], n)
        self.run_for = float(values['run_for'])
        self.report_file = Path(values['report_file']) if values['report_file'] else None
        self.last_command_ns = [0] * n
        hw = sc.hardware_spec()
        self.names = [[hw.hardware_name(joint_name(i, j)) for j in p.joint_names] for i, p in enumerate(self.sim.plants)]
        self.commands = [np.zeros(p.n_inputs) for p in self.sim.plants]
        self.n_commands = [0] * n
        self.n_bad = 0
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # the system default
        self.pubs = [self.create_publisher(JointState, relative(arm_topic(i, 'joint_states')), reliable)
                     for i in range(n)]
        # the bytes of each arm's JointState (names, positions, velocities; no effort), filled per step
        self.wires = [joint_state_wire(self.names[i], p.n_joints, p.n_joints, 0) for i, p in enumerate(self.sim.plants)]
        extras = [[hw.hardware_name(joint_name(i, e)) for e in p.extra_names] for i, p in enumerate(self.sim.plants)]
        self.actuator_wires = [joint_state_wire(names, len(names), 0, 0) for names in extras]
        self.actuator_pubs = [self.create_publisher(JointState, relative(arm_topic(i, ACTUATOR_LEAF)), reliable)
                              if extras[i] else None for i in range(n)]
        self.command_wires = [joint_state_wire([joint_name(i, u) for u in p.input_names], 0, 0, p.n_inputs)
                              for i, p in enumerate(self.sim.plants)]
        for i in range(n):
            if self.interface == 'float64_multi_array':
                topic = relative(HARDWARE_COMMANDS.replace('<i>', str(i + 1)))
                self.create_subscription(Float64MultiArray, topic, lambda m, i=i: self._on_command(i, m.data),
                                         reliable)
            else:
                self.create_subscription(JointState, relative(arm_topic(i, 'command')),
                                         lambda data, i=i: self._on_joint_state_command(i, data), reliable, raw=True)
        self.started_ns = 0  # steady time of the first command: time 0 of the arms' motion
        self.k = 0
        self.t_created = time.monotonic()
        self.timer = self.create_timer(sc.dt, self._on_tick, clock=self.steady)
        if self.report_file is not None:
            self.create_timer(0.1, self.write_report, clock=self.steady)
        self.finished = Future()
        self.get_logger().info(f'hardware_sim: {n} x {sc.plant.kind}, dt {sc.dt:g} s, {self.interface} commands; '
                               'the arms hold still until the first command')

    def on_interrupt(self) -> int:
        return 0

    def on_exit(self) -> None:
        self.write_report()
        print(f'hardware_sim: commands received per arm: {self.n_commands}', file=sys.stderr)

    def close(self) -> None:
        pass

    def stop(self) -> None:
        if not self.finished.done():
            self.finished.set_result(True)

    def _on_joint_state_command(self, i: int, data: bytes) -> None:
        w = self.command_wires[i]
        if w.matches(data):  # a follower's command: read without a message object
            self._on_command(i, w.read(data, 'effort'))
        else:
            self._on_command(i, deserialize_message(data, JointState).effort)

    def _on_command(self, i: int, values: Any) -> None:
        u = np.asarray(values, dtype=float)
        if u.shape != self.commands[i].shape or not np.isfinite(u).all():
            self.n_bad += 1
            if self.n_bad <= 3:
                self.get_logger().error(f'arm {i + 1}: ignored a command of {u.shape[0]} values (expected '
                                        f'{self.commands[i].shape[0]}, finite)')
            return
        self.commands[i] = u
        self.n_commands[i] += 1
        self.last_command_ns[i] = time.monotonic_ns()
        if not self.started_ns:
            self.started_ns = time.monotonic_ns()
            self.get_logger().info('first command: the arms move')

    def write_report(self) -> None:
        if self.report_file is None:
            return
        report = {'commands': self.n_commands, 'last_command': [c.tolist() for c in self.commands],
                  'last_command_ns': self.last_command_ns, 'steps': self.k, 'bad_commands': self.n_bad,
                  'written_ns': time.monotonic_ns()}
        tmp = self.report_file.with_suffix('.tmp')
        tmp.write_text(json.dumps(report))
        os.replace(tmp, self.report_file)

    def _silent(self, i: int, t: float) -> bool:
        return any(arm == i and start <= t < end for arm, start, end in self.silence)

    def _publish(self, t: float) -> None:
        stamp = time.time_ns()  # ROS system time, as ros2_control stamps its states
        for i, m in enumerate(self.sim.measure()):
            if self._silent(i, t):
                continue
            w = self.wires[i]
            w.fields['position'][:] = m.position
            w.fields['velocity'][:] = m.velocity
            w.set_stamp(stamp)
            self.pubs[i].publish(w.pack())
            if self.actuator_pubs[i] is not None:
                a = self.actuator_wires[i]
                a.fields['position'][:] = m.extra
                a.set_stamp(stamp)
                self.actuator_pubs[i].publish(a.pack())

    def _on_tick(self) -> None:
        if self.run_for and time.monotonic() - self.t_created > self.run_for:
            self.stop()
            return
        if not self.started_ns:
            self._publish(0.0)  # the arms at rest, so a controller sees where they are
            return
        due = (time.monotonic_ns() - self.started_ns) // self.sim.dt_ns
        for _ in range(min(_MAX_CATCHUP, max(0, due - self.k))):
            _, diverged = self.sim.advance(list(self.commands))
            self.k += 1
            if diverged is not None:
                self.get_logger().error(f'arm {diverged + 1} diverged at t = {self.sim.t:.3f} s; stopping')
                self.stop()
                return
        if due > self.k:  # behind by more than the catch-up: its time slips, as a real clock cannot
            self.started_ns += (due - self.k) * self.sim.dt_ns
        self._publish(self.k * self.scenario.dt)


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if params.wants_help(argv):
        print(params.help_text(['hardware_sim'], 'hydrosync_hardware_sim'))
        return 0
    return run_nodes(argv, lambda: [HardwareSimNode()])


if __name__ == '__main__':
    sys.exit(main())
