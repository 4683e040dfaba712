"""Follower node: one follower's controller, a thin adapter around :class:`~hydro_sync_nodes.engine.agents.FollowerAgent`.

Subscribes ``/arm_<i>/joint_states`` (and ``/arm_<i>/actuator_states`` where the plant has measured actuator
states), the ``/arm_<j>/shared_state`` of its graph neighbours j
only, and ``/leader/reference`` only if pinned; publishes ``/arm_<i>/shared_state``,
``/arm_<i>/command`` and ``/arm_<i>/controller_state``. Messages are read and written as
fixed-layout CDR bytes (:mod:`hydro_sync_nodes.nodes.wire`), so values pass bit for bit.

Per step k (stamp ``k * dt_ns``), as in :func:`hydro_sync_nodes.engine.simulate.simulate`:

1. ``joint_states`` k arrives: ``FollowerAgent.share`` turns it into the shared state
   (``shared_state`` k: the measured position and velocity of step k); with ``same_step`` it
   is published at once, with ``previous_step`` (neighbours need it only in step k+1) right
   after ``command`` k, or at once if step k has to wait;
2. the control step waits until it has what step k needs: the reference of step k if pinned,
   and each neighbour's ``shared_state`` of step k-1 (``neighbour_data: previous_step``; none
   at k = 0) or of step k (``same_step``). Messages are buffered by stamp, since DDS does not
   order messages across topics (:class:`~hydro_sync_nodes.engine.step.NeighbourInbox`,
   :class:`~hydro_sync_nodes.engine.step.ReferenceInbox`: the offline engine's rule);
3. ``FollowerAgent.control`` computes; ``command`` k and ``controller_state`` k are
   published, stamped t_k.

In ``lockstep`` mode step 2 waits as long as needed (the plant waits for every command). In
``realtime`` mode it waits at most ``wait_budget`` control periods, then computes with the
freshest data it has (the newest older reference; a neighbour's newest older state, or none if
that neighbour missed its deadline); a step whose successor's ``joint_states`` arrives first is
skipped, and so is one whose budget runs out before any reference has arrived; a neighbour
whose stream missed its QoS deadline is not waited for at all (it counts as missing until its
next message). The counts of such substitutions are logged and published
in the node status.
"""
from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..contract import (ACTUATOR_LEAF, TOPIC_REFERENCE, arm_topic, joint_name, leader_estimate_name,
                        leader_joint_name, relative)
from ..core.controllers import CONTROLLERS
from ..core.errors import ConfigError
from ..core.schema import ParamSpec, schema
from ..core.types import AgentState, LeaderSample
from ..engine.agents import FollowerAgent, Measurement
from ..engine.hardware import StateMap, safe_command
from ..engine.simulate import reaching_entry
from ..engine.step import NeighbourInbox, ReferenceInbox, command_row
from .base import ERROR, OK, WARN, RunNode, main_for
from .graph_spec import HARDWARE_COMMANDS
from .wire import joint_state_wire, stamp_ns, trajectory_wire

__all__ = ['FollowerNode', 'gain_descriptor', 'main']

_NOTHING = np.zeros(0)
_WATCHDOG_MIN_PERIOD = 0.001  # the state watchdog's period: the control period, at least this [s]
_GAIN_TYPES = {'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
               'bool': ParameterType.PARAMETER_BOOL, 'str': ParameterType.PARAMETER_STRING,
               'floats': ParameterType.PARAMETER_DOUBLE_ARRAY}


def gain_descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The read-only ROS parameter descriptor of one gain: type, range and description from its schema."""
    desc = ParameterDescriptor(name=spec.name, type=_GAIN_TYPES[spec.kind], read_only=True,
                               description=spec.description + (f' [{spec.unit}]' if spec.unit else ''),
                               additional_constraints=spec.range_text())
    if spec.kind in ('float', 'floats') and (spec.low is not None or spec.high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if spec.low is None else float(spec.low),
            to_value=math.inf if spec.high is None else float(spec.high), step=0.0)]
    elif spec.kind == 'int' and (spec.low is not None or spec.high is not None):
        desc.integer_range = [IntegerRange(from_value=-2 ** 63 if spec.low is None else int(math.ceil(spec.low)),
                                           to_value=2 ** 63 - 1 if spec.high is None else int(math.floor(spec.high)),
                                           step=0)]
    return desc


class FollowerNode(RunNode):
    kind = 'follower'

    def gain_names(self) -> tuple[str, ...]:
        return tuple(spec.name for spec in schema(CONTROLLERS.lookup(self.scenario.controller.name).Params))

    def __init__(self, index: int | None = None) -> None:
        super().__init__(index)
        sc = self.scenario
        i = self.index
        assert i is not None
        self.agent = FollowerAgent(sc, i)
        model = self.agent.model  # the nominal plant: the same names as the true one (every follower's plant has one kind)
        self.nj = nj = model.n_joints
        joints = [joint_name(i, j) for j in model.joint_names]
        measured = joints + [joint_name(i, e) for e in model.extra_names]
        self.same_step = sc.neighbour_data == 'same_step'
        self.pinned = self.agent.pinned
        self.neighbours = self.agent.neighbours
        self.inbox = NeighbourInbox({j: sc.link_schedule(i, j) for j in self.neighbours})
        self.references = ReferenceInbox()
        ctrl = self.agent.controller
        self.diag_names = tuple(ctrl.diagnostic_names)
        for spec in schema(type(ctrl.params)):
            value = getattr(ctrl.params, spec.name)
            self.declare_parameter(spec.name, list(value) if spec.kind == 'floats' else value, gain_descriptor(spec))

        self.js_in = joint_state_wire(joints, nj, nj, 0)
        self.as_in = joint_state_wire(measured[nj:], len(measured) - nj, 0, 0)  # actuators: the measured extras
        self.estimating = self.agent.estimator is not None
        # position and velocity only: the measured ones, and the leader estimate's where there is one
        self.shared_out = trajectory_wire(self._shared_names(i, model.joint_names), self.shared_width, self.shared_width, 0)
        self.cmd_out = joint_state_wire([joint_name(i, u) for u in model.input_names], 0, 0, model.n_inputs)
        self.diag_out = joint_state_wire(list(self.diag_names), len(self.diag_names), 0, 0)
        self.nb_in = {j: trajectory_wire(self._shared_names(j, model.joint_names), self.shared_width, self.shared_width, 0)
                      for j in self.neighbours}
        ref_joints = [leader_joint_name(j) for j in sc.build_reference().joint_names]
        self.ref_in = trajectory_wire(ref_joints, nj, nj, nj)
        self._shared_f = self.shared_out.fields
        self._effort = self.cmd_out.fields['effort']
        self._diag = self.diag_out.fields['position']

        self.js_buf: dict[int, tuple[Measurement, AgentState]] = {}
        self.nb_stale: set[int] = set()  # realtime: neighbours past their QoS deadline
        self.next_k = 0
        self.steps_done = 0
        self.counts = {'reference_substituted': 0, 'neighbour_substituted': 0, 'steps_skipped': 0,
                       'budget_expired': 0, 'deadline_missed': 0, 'bad_messages': 0, 'reference_held': 0,
                       'safe_state_steps': 0, 'plant_lost': 0, 'estimate_held_steps': 0}
        self.leader_timeout = float(self.param['leader_timeout'])
        if not self.leader_timeout >= 0.0:
            raise ConfigError(f'follower: parameter leader_timeout must be >= 0 s, got {self.leader_timeout}')
        self.leader_lost_at: float | None = None  # steady time the leader's liveliness was lost
        self._waiting: int | None = None
        self._estimate_hold_reported = False
        self._shared_pending: bytes | None = None
        self.n_shared = 0
        self._final_sent = False
        self._joints_in: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # actuators: halves of a state, by step
        self._extras_in: dict[int, np.ndarray] = {}
        self.run_started_at = 0.0

        me = self.index
        self.external = self.plant == 'external'
        self.pub_shared = self.publisher(arm_topic(me, 'shared_state'))
        self.pub_diag = self.publisher(arm_topic(me, 'controller_state'))
        if self.external:
            self._setup_external(measured[:self.nj], measured[self.nj:])
        else:
            self.pub_cmd = self.publisher(arm_topic(me, 'command'))
            self.subscription(arm_topic(me, 'joint_states'), self._on_joint_states,
                              liveliness=self._on_plant_liveliness)
            if self.actuators:  # a step's state is its joint_states and its actuator_states, joined by stamp
                self.subscription(arm_topic(me, ACTUATOR_LEAF), self._on_actuator_states)
        for j in self.neighbours:
            self.subscription(arm_topic(j, 'shared_state'), lambda data, j=j: self._on_shared(j, data),
                              deadline=lambda ev, j=j: self._on_nb_deadline(j, ev))
        if self.pinned:
            self.subscription(TOPIC_REFERENCE, self._on_reference, liveliness=self._on_leader_liveliness)
        self.endpoints_done()
        budget = max(float(self.param['wait_budget']), 0.0) * sc.dt
        self._budget_timer = None
        if self.mode == 'realtime':
            self._budget_timer = self.create_timer(max(budget, 1e-6), self._on_budget, clock=self.steady)
            self._budget_timer.cancel()
        self.get_logger().info(
            f'follower {me + 1} of {sc.n_followers}: controller {sc.controller.name}, neighbours '
            f'{[j + 1 for j in self.neighbours]}, pinned {self.pinned}, {sc.neighbour_data}, {self.mode}')

    # ------------------------------------------------------------------ external plant

    def _setup_external(self, joints: list[str], extras: list[str]) -> None:
        """Real arms: states by joint name in wall time, a watchdog, and only safe commands."""
        sc = self.scenario
        hw = sc.hardware_spec()
        me = self.index
        self.state_map = StateMap(joints, extras, hw)
        self.state_timeout = hw.state_timeout
        self.command_range = sc.command_range()
        self.counts.update(stale_state_steps=0, stale_episodes=0, zero_commands=0, missing_joint_states=0,
                           clamped_commands=0, nonfinite_commands=0, states_early=0, states=0)
        self._last_state_k = -1  # the step and steady time [ns] of the last state taken
        self._last_state_ns = 0
        self.start_time_ns = 0  # ROS system time of step 0 (the conductor's start)
        self.last_state_at: float | None = None  # steady time of the last usable state
        self.stale = False
        self.last_command_k = -1
        self.state_problem = ''
        self._zero = np.zeros(self.agent.model.n_inputs)
        self._no_extra = np.full(len(extras), np.nan)
        if self.command_interface == 'float64_multi_array':
            topic = relative(HARDWARE_COMMANDS.replace('<i>', str(me + 1)))
            self.pub_cmd = self.publisher(topic)
            self._cmd_msg = Float64MultiArray()
            self._command_pos = self._recorded_pos[relative(arm_topic(me, 'command'))]
            if self.record_link is not None:
                self._record_command = self.record_link.send
            else:  # recorded through topics: the contract's command beside the hardware's
                recorded = self.publisher(arm_topic(me, 'command'))
                self._record_command = lambda _pos, data: recorded.publish(data)
        else:
            topic = relative(arm_topic(me, 'command'))
            self.pub_cmd = self.publisher(topic)
        self._hardware_pub = self._pubs[topic]  # the DDS publisher itself: the final zero is not recorded
        # the layout the project's hardware_sim sends is read from the bytes; any other by message and name
        self.hw_wire = joint_state_wire(self.state_map.hardware_joints, self.nj, self.nj, 0)
        self.subscription(arm_topic(me, 'joint_states'), self._on_hardware_state)
        self._actuators_in: np.ndarray | None = None  # the last actuator_states, by the extras' names
        self._actuators_at = 0.0
        if self.actuators:  # optional: a law that reads them gets NaN where the hardware sends none
            extras = self.state_map.hardware_extras
            self.hw_actuator_wire = joint_state_wire(extras, len(extras), 0, 0)
            self.subscription(arm_topic(me, ACTUATOR_LEAF), self._on_hardware_actuators)
        period = max(self.scenario.dt, _WATCHDOG_MIN_PERIOD)
        self._state_watchdog = self.create_timer(period, self._on_state_watchdog, clock=self.steady)
        if math.isinf(self.command_range):
            self.get_logger().warning('no command range (plant and actuator unbounded): commands are not clamped; '
                                      'set hardware.command_range in the scenario')

    def _step_now(self) -> int:
        """The run's period at this moment of ROS system time (the conductor's start is step 0)."""
        return (time.time_ns() - self.start_time_ns) // self.dt_ns

    def _running_period(self) -> int | None:
        """The run's period now while the external run is on; ``None`` before, or after (ending it then)."""
        if self.plant_state != 'running' or not self.start_time_ns or self.state in ('done', 'failed'):
            return None
        k_now = self._step_now()
        if k_now >= self.n_steps:
            self._end_external()
            return None
        return k_now

    def _on_hardware_state(self, data: bytes) -> None:
        if (k_now := self._running_period()) is None:
            return
        w = self.hw_wire
        if w.matches(data):
            got: Any = (w.read(data, 'position'), w.read(data, 'velocity'), self._no_extra)
        else:
            try:
                msg = deserialize_message(data, JointState)
            except Exception:  # noqa: BLE001 - bytes that are no JointState
                self._bad('joint_states')
                return
            got = self.state_map.read(msg.name, msg.position, msg.velocity)
        if isinstance(got, str):
            self.counts['missing_joint_states'] += 1
            if got != self.state_problem:
                self.state_problem = got
                self.get_logger().error(f'{got}; no command from it (check hardware.joints in the scenario)')
            return
        pos, vel, extra = got
        extra = self._with_actuators(extra)
        if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
            self.counts['bad_messages'] += 1
            return
        self.state_problem = ''
        self.last_state_at = time.monotonic()
        if self.stale:
            self.stale = False
            self.agent.reset()  # its integrators and adaptive gains saw no state meanwhile
            self.get_logger().info(f'joint states again at step {k_now}; controller state reset')
        k = self._state_step(k_now)
        if k is None:  # the hardware faster than dt: not more than a period ahead of time
            self.counts['states_early'] += 1
            return
        self.counts['states'] += 1
        self._take_state(k, Measurement(pos, vel, extra))

    def _on_hardware_actuators(self, data: bytes) -> None:
        w = self.hw_actuator_wire
        if w.matches(data):  # as for joint_states: hardware_sim's layout from the bytes, any other by name
            self._actuators_in = w.read(data, 'position')
        else:
            try:
                msg = deserialize_message(data, JointState)
            except Exception:  # noqa: BLE001 - bytes that are no JointState
                self._bad(ACTUATOR_LEAF)
                return
            self._actuators_in = self.state_map.read_actuators(msg.name, msg.position)
        self._actuators_at = time.monotonic()

    def _with_actuators(self, extra: np.ndarray) -> np.ndarray:
        """A state's actuator states: those in its joint_states, else the last ``actuator_states`` not older than
        ``state_timeout``, else NaN."""
        fresh = self._actuators_in is not None and time.monotonic() - self._actuators_at <= self.state_timeout
        if not fresh or not np.isnan(extra).any():
            return extra
        return np.where(np.isnan(extra), self._actuators_in, extra)

    def _state_step(self, k_now: int) -> int | None:
        """The step of a state arriving in period ``k_now``: the step after the previous state's, by the time
        between them (a state sent every dt gets the next step whatever its phase against the run's periods), kept
        within a period of wall time; ``None`` for a state more than a period ahead."""
        now = time.monotonic_ns()
        if self._last_state_k < 0:
            k = k_now
        else:
            k = self._last_state_k + max(1, round((now - self._last_state_ns) / self.dt_ns))
            k = min(max(k, k_now - 1), k_now + 1)
        k = max(k, self.next_k)
        if k > k_now + 1:
            return None
        self._last_state_k, self._last_state_ns = k, now
        return k

    def _on_state_watchdog(self) -> None:
        """Joint states older than ``state_timeout``: command zero (valve centred) every period until they return."""
        if (k_now := self._running_period()) is None:
            return
        since = self.last_state_at if self.last_state_at is not None else self.run_started_at
        if time.monotonic() - since <= self.state_timeout:
            return
        if not self.stale:
            self.stale = True
            self.counts['stale_episodes'] += 1
            self.get_logger().error(f'no joint states for {self.state_timeout:g} s at step {k_now}: commanding '
                                    'zero (valve centred) until they return')
            self._stop_budget()
            self.js_buf.clear()
        k = max(k_now, self.last_command_k + 1)
        self.counts['stale_state_steps'] += 1
        self._send_command(k, self._zero)
        self.next_k = max(self.next_k, k + 1)
        self.progress()

    def _send_command(self, k: int, u: np.ndarray, *, record: bool = True) -> None:
        """Publish command ``u`` of step ``k`` on the command interface (external plant), clamped; zero if not
        finite. ``record=False``: to the hardware only (the final zero after the run)."""
        u, clamped, bad = safe_command(u, self.command_range)
        self.counts['clamped_commands'] += clamped
        self.counts['nonfinite_commands'] += bad
        if bad and self.counts['nonfinite_commands'] <= 3:
            self.get_logger().error(f'step {k}: the law gave a command that is not finite; sent zero instead')
        if not u.any():
            self.counts['zero_commands'] += 1
        self._effort[:] = u
        self.cmd_out.set_stamp(k * self.dt_ns)
        if self.command_interface == 'float64_multi_array':
            self._cmd_msg.data = u.tolist()
            self.pub_cmd.publish(self._cmd_msg)
            if record:
                self._record_command(self._command_pos, self.cmd_out.pack())
        elif record:
            self.pub_cmd.publish(self.cmd_out.pack())
        else:
            self._hardware_pub.publish(self.cmd_out.pack())
        self.last_command_k = max(self.last_command_k, k)

    def _end_external(self) -> None:
        """The run's last period is over: the valve centred, and the final state reported."""
        if self.state in ('done', 'failed'):
            return
        self._stop_budget()
        self.js_buf.clear()
        self._send_command(self.n_steps, self._zero, record=False)
        self._report_done()

    def on_exit(self) -> None:
        if getattr(self, 'external', False) and not self._final_sent:
            self._final_sent = True
            try:
                self._send_command(max(self.last_command_k + 1, 0), self._zero, record=False)
                self._hardware_pub.wait_for_all_acked(Duration(seconds=0.5))
                self.get_logger().info('final command: zero (valve centred)')
            except Exception as exc:  # noqa: BLE001 - the context may be gone (a crash of the middleware)
                print(f'follower {self.index + 1}: could not send the final zero command: {exc}', file=sys.stderr)

    @property
    def shared_width(self) -> int:
        return 2 * self.nj if self.estimating else self.nj

    def _shared_names(self, index: int, joints: tuple[str, ...]) -> list[str]:
        names = [joint_name(index, n) for n in joints]
        return names + [leader_estimate_name(index, n) for n in joints] if self.estimating else names

    def _pack_shared(self, own: AgentState, k: int) -> bytes:
        f, nj = self._shared_f, self.nj
        if self.estimating:
            f['positions'][:nj], f['positions'][nj:] = own.position, own.leader_position
            f['velocities'][:nj], f['velocities'][nj:] = own.velocity, own.leader_velocity
            self.shared_out.set_time_from_start(own.leader_age * self.dt_ns)
        else:
            f['positions'][:] = own.position
            f['velocities'][:] = own.velocity
        self.shared_out.set_stamp(k * self.dt_ns)
        return self.shared_out.pack()

    # ------------------------------------------------------------------ inputs

    def _step_of(self, data: bytes) -> int:
        k, rest = divmod(stamp_ns(data), self.dt_ns)
        return k if rest == 0 else -1

    def _bad(self, what: str) -> None:
        self.counts['bad_messages'] += 1
        if self.counts['bad_messages'] <= 3:
            self.get_logger().error(f'dropped a {what} message whose layout or stamp does not fit this run')

    def _new_state_step(self, w: Any, data: bytes, what: str) -> int:
        """The step of a state message that fits ``w`` and is still wanted, else -1 (a bad one is counted)."""
        k = self._step_of(data)
        if k < 0 or not w.matches(data):
            self._bad(what)
            return -1
        return -1 if k < self.next_k or k in self.js_buf else k

    def _on_joint_states(self, data: bytes) -> None:
        w = self.js_in
        if (k := self._new_state_step(w, data, 'joint_states')) < 0:
            return
        pos, vel = w.read(data, 'position'), w.read(data, 'velocity')
        if not self.actuators:
            self._take_state(k, Measurement(pos, vel, _NOTHING))
            return
        self._joints_in[k] = (pos, vel)
        self._join(k)

    def _on_actuator_states(self, data: bytes) -> None:
        if (k := self._new_state_step(self.as_in, data, ACTUATOR_LEAF)) < 0:
            return
        self._extras_in[k] = self.as_in.read(data, 'position')
        self._join(k)

    def _join(self, k: int) -> None:
        """Step ``k``'s state once both its joint_states and its actuator_states are in (DDS orders neither)."""
        if k in self._joints_in and k in self._extras_in:
            pos, vel = self._joints_in.pop(k)
            extra = self._extras_in.pop(k)
            for buf in (self._joints_in, self._extras_in):  # what a skipped step left
                for old in [s for s in buf if s < k]:
                    del buf[old]
            self._take_state(k, Measurement(pos, vel, extra))

    def _take_state(self, k: int, m: Measurement) -> None:
        """The measured state of step ``k`` (``k >= next_k``, not buffered yet): share it, then step."""
        if self.estimating and self.same_step:  # from the neighbours' estimates of the previous step
            self.agent.advance_estimate(k, m, self.agent.estimator_inputs({}))
        own = self.agent.share(m, k)
        if self.same_step:
            self.pub_shared.publish(self._pack_shared(own, k))  # neighbours need it for this very step
            self.n_shared += 1
        elif not self.estimating:
            self._shared_pending = self._pack_shared(own, k)  # sent right after this step's command (or when it waits)
        # with previous_step and a leader estimate, the estimate of step k needs the neighbours' inputs of
        # step k: it is shared when step k computes (_compute)
        if self.mode == 'realtime' and k > self.next_k:
            # every step from next_k to k - 1 is skipped, also those whose joint_states never arrived
            self.counts['steps_skipped'] += k - self.next_k
            if self._waiting is not None:
                self._stop_budget()
            self.js_buf.clear()
            self.next_k = k
        self.js_buf[k] = (m, own)
        if self.external:  # the hardware's states come in its own phase: waiting for exact steps would only skip
            self._compute_with_freshest(k)
        else:
            self._try_step()
        self._flush_shared()

    def _compute_with_freshest(self, k: int) -> None:
        """Compute step ``k`` (its state in ``js_buf``) with the freshest reference and neighbour states there are;
        with no reference yet at all the step is skipped, once, and the next one awaited."""
        ref = None
        if self.pinned:
            ref = self.references.get(k)
            if ref is None:
                ref = self.references.held(k)
                if ref is None:
                    self.counts['steps_skipped'] += 1
                    del self.js_buf[k]
                    self._move_past(k)
                    return
                self.counts['reference_substituted'] += 1
        nbs, substituted = self.inbox.freshest(k, self.nb_stale)
        self.counts['neighbour_substituted'] += substituted
        self._compute(k, self.js_buf[k], nbs, ref)

    def _flush_shared(self) -> None:
        if self._shared_pending is not None:
            self.pub_shared.publish(self._shared_pending)
            self._shared_pending = None
            self.n_shared += 1

    def _on_shared(self, j: int, data: bytes) -> None:
        w = self.nb_in[j]
        k = self._step_of(data)
        if k < 0 or not w.matches(data):
            self._bad(f'shared_state of follower {j + 1}')
            return
        self.nb_stale.discard(j)
        pos, vel = w.read(data, 'positions'), w.read(data, 'velocities')
        if self.estimating:
            nj = self.nj
            state = AgentState(pos[:nj], vel[:nj], _NOTHING, k, pos[nj:], vel[nj:], w.time_from_start(data) // self.dt_ns)
        else:
            state = AgentState(pos, vel, _NOTHING, k)
        self.inbox.put(j, k, state)
        if self.next_k in self.js_buf:
            self._try_step()

    def _on_reference(self, data: bytes) -> None:
        w = self.ref_in
        k = self._step_of(data)
        if k < 0 or not w.matches(data):
            self._bad('reference')
            return
        self.references.put(k, LeaderSample(w.read(data, 'positions'), w.read(data, 'velocities'),
                                            w.read(data, 'accelerations')))
        if self.next_k in self.js_buf:
            self._try_step()

    def _on_nb_deadline(self, j: int, ev: Any) -> None:
        if self.mode == 'realtime' and self.plant_state == 'running' and self.steps_done < self.n_steps:
            self.nb_stale.add(j)
            self.counts['deadline_missed'] += 1

    def _on_leader_liveliness(self, ev: Any) -> None:
        if ev.alive_count == 0 and ev.not_alive_count_change > 0 and self.leader_lost_at is None \
                and self.steps_done < self.n_steps:
            self.leader_lost_at = time.monotonic()
            self.get_logger().error(
                f'lost the leader (liveliness) at step {self.next_k}: holding its last reference for '
                f'{self.leader_timeout:g} s, then commanding the safe state (valve centred)')
            if self.next_k in self.js_buf:
                self._try_step()
        elif ev.alive_count > 0 and self.leader_lost_at is not None:
            safe = time.monotonic() - self.leader_lost_at > self.leader_timeout
            self.leader_lost_at = None
            if safe:  # integrators and adaptive gains ran on against a command never applied
                self.agent.reset()
            self.get_logger().info(f'the leader is back at step {self.next_k}'
                                   + ('; controller state reset' if safe else ''))

    def _on_plant_liveliness(self, ev: Any) -> None:
        change = self.plant_liveliness(ev, f'at step {self.next_k}: no states, so no commands')
        if change == 'lost':
            self.counts['plant_lost'] += 1
        elif change == 'back' and self.mode == 'realtime':
            # it ran on states of an arm whose commands did not arrive (lockstep: nothing ran meanwhile)
            self.agent.reset()
            self._stop_budget()
            self.js_buf.clear()
            self.get_logger().info('controller state reset')

    # ------------------------------------------------------------------ control step

    def _try_step(self) -> None:
        while True:
            k = self.next_k
            entry = self.js_buf.get(k)
            if entry is None:
                return
            ref = None
            held = False
            if self.pinned:
                ref = self.references.get(k)
                if ref is None and self.leader_lost_at is not None:
                    ref = self.references.held(k)  # a lost leader is not waited for
                    held = ref is not None
                if ref is None:
                    self._start_budget(k)
                    return
            nbs, substituted = self.inbox.ready(k, self.nb_stale)  # a neighbour past its deadline is not waited for
            self.counts['neighbour_substituted'] += substituted
            if nbs is None:
                self._start_budget(k)
                return
            if held:
                self.counts['reference_held'] += 1
            self._compute(k, entry, nbs, ref)

    def _start_budget(self, k: int) -> None:
        if self._budget_timer is not None and self._waiting != k:
            self._waiting = k
            self._budget_timer.reset()

    def _stop_budget(self) -> None:
        self._waiting = None
        if self._budget_timer is not None:
            self._budget_timer.cancel()

    def _on_budget(self) -> None:
        """Realtime: the wait budget of step ``_waiting`` ran out; compute with the freshest data."""
        k = self._waiting
        self._stop_budget()
        if k is None or k != self.next_k or k not in self.js_buf:
            return
        self.counts['budget_expired'] += 1
        self._compute_with_freshest(k)

    def _compute(self, k: int, entry: tuple[Measurement, AgentState], nbs: dict[int, AgentState | None],
                 ref: LeaderSample | None) -> None:
        m, own = entry
        if self.estimating and not self.same_step:
            self.agent.advance_estimate(k, m, self.agent.estimator_inputs(nbs))
            own = self.agent.share(m, k)
            self._shared_pending = self._pack_shared(own, k)  # sent right after the command
        held_before = self.agent.held_steps
        out = self.agent.control(k, own, m.extra, nbs, ref)
        if self.agent.held_steps > held_before:  # a hold that is a fault (not the start-up)
            self.counts['estimate_held_steps'] = self.agent.held_steps
            if not self._estimate_hold_reported:
                self._estimate_hold_reported = True
                self.get_logger().error(
                    f'leader estimate not refreshed for {self.scenario.leader_estimator.stale_after:g} s at step {k} '
                    '(cut off from the leader): holding the arm (valve centred)')
        elif self._estimate_hold_reported and not self.agent.in_hold:
            self._estimate_hold_reported = False
            self.get_logger().info(f'leader estimate refreshed again at step {k}; controller state reset')
        stamp = k * self.dt_ns
        if self.leader_lost_at is not None and time.monotonic() - self.leader_lost_at > self.leader_timeout:
            self._effort[:] = 0.0  # safe state: the valve centred holds the arm (no flow)
            self.counts['safe_state_steps'] += 1
        else:
            self._effort[:] = command_row(out.u, self._effort.shape[0])
        if self.external:
            self._send_command(k, self._effort.copy())
        else:
            self.cmd_out.set_stamp(stamp)
            self.pub_cmd.publish(self.cmd_out.pack())  # first: the plant waits for it
        self._flush_shared()
        d = out.diagnostics
        self._diag[:] = [d[name] for name in self.diag_names]
        self.diag_out.set_stamp(stamp)
        self.pub_diag.publish(self.diag_out.pack())
        if self._waiting is not None:
            self._stop_budget()
        del self.js_buf[k]  # forget what no later step needs
        self.references.used(k, ref)
        self.inbox.prune(k)
        self.steps_done += 1
        self._move_past(k)

    def _move_past(self, k: int) -> None:
        """Step ``k`` is commanded or skipped: await the next one (or report the run done)."""
        self.next_k = k + 1
        self.progress()
        if self.next_k >= self.n_steps:
            self._report_done()

    def _report_done(self) -> None:
        if self.state in ('done', 'failed'):
            return
        me = self.index
        commands = self.steps_done + self.counts.get('stale_state_steps', 0)  # with the watchdog's zeros
        published = {arm_topic(me, 'shared_state'): self.n_shared, arm_topic(me, 'command'): commands,
                     arm_topic(me, 'controller_state'): self.steps_done}
        reaching = reaching_entry(self.agent.controller)
        extra = {} if reaching is None else {'reaching': reaching}
        self.publish_status('done', steps=self.steps_done, counts=self.counts, published=published, **extra)
        if self.mode == 'realtime':
            self.get_logger().info(f'realtime counts: {self.counts}')

    # ------------------------------------------------------------------ run end

    def on_ready(self) -> None:
        self.progress()

    def on_plant_status(self, st: dict[str, Any]) -> None:
        if st.get('state') == 'running':
            if self.external and not self.start_time_ns:
                self.start_time_ns = int(st.get('start_time_ns') or 0)
                self.run_started_at = time.monotonic()
            self.progress()
        elif self.run_over:
            self._report_done()

    def sim_time_ns(self) -> int:
        return max(0, self.next_k - 1) * self.dt_ns

    def hardware_id(self) -> str:
        return f'arm_{self.index + 1}'

    def diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        level, message, values = super().diagnostics()
        safe = self.leader_lost_at is not None and time.monotonic() - self.leader_lost_at > self.leader_timeout
        if level == OK and (safe or self.leader_lost_at is not None or any(self.counts.values())):
            level = WARN
        if self._estimate_hold_reported:
            level = ERROR
            message += '; leader estimate stale: arm held (valve centred)'
        if self.external and self.stale:
            level = ERROR
            message += f'; no joint states for over {self.state_timeout:g} s: commanding zero (valve centred)'
        elif self.external and self.state_problem:
            level = ERROR
            message += f'; {self.state_problem}'
        if safe:
            message += '; leader lost: safe state (valve centred)'
        elif self.leader_lost_at is not None:
            message += '; leader lost: holding its last reference'
        if self.state == 'failed':
            level = ERROR
        values.update(step=self.next_k, n_steps=self.n_steps, controller=self.scenario.controller.name,
                      **self.counts)
        return level, message, values


def main(args: list[str] | None = None) -> int:
    return main_for(FollowerNode, args)


if __name__ == '__main__':
    sys.exit(main())
