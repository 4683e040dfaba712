"""What the four nodes share: parameters, scenario, QoS, the start-up handshake, status and shutdown.

Life of a node (``hydro_sync/node_status`` carries each node's state as JSON, latched, for the
start-up handshake and the end of a run; ``diagnostics`` carries the same state for standard
tools as ``diagnostic_msgs/DiagnosticArray``, about once a second and on every change):

1. ``starting``: parameters are read, the scenario is loaded, every publisher and subscription
   of :func:`~hydro_sync_nodes.nodes.graph_spec.endpoints` is created.
2. ``ready``: every endpoint has as many matched peers as
   :func:`~hydro_sync_nodes.nodes.graph_spec.expected_matches` asks (a wall-clock
   ``startup_timeout`` bounds the wait). Reliable endpoints that are matched do not lose a
   message, so step 0 is delivered like every other step. A subscription to an external
   plant's joint_states also waits for its first message (see :data:`_HEARD_BEFORE_READY`).
3. The plant starts the run once every node is ready; its states are ``running`` then
   ``completed``, ``failed`` or ``stopped``.
4. The recorder closes the bag after the run and reports ``closed``; every other node exits
   when it sees that (its publishers stay alive until the recorder has every message).

A wall-clock watchdog ends a node that waits too long (``stall_timeout``), so no node can hang.
Run :func:`main_for` from each node module's ``main`` (the Jazzy shutdown pattern).
"""
from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable
from importlib import import_module
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from std_msgs.msg import String

from ..contract import relative, run_topics
from ..core.errors import ConfigError
from ..engine.scenario import Scenario, load_scenario
from ..signals import STOP_SIGNALS, Interrupted, restore_default_sigint
from . import graph_spec, params
from .qos import MODES, profile, to_rclpy
from .record_link import RecordLink
from .security import refuse_secure_mode
from .teardown import TEARDOWN_LIMIT, exit_if_teardown_hangs

__all__ = ['EXIT_BAD_INPUT', 'EXIT_FAILURE', 'EXIT_INTERRUPTED', 'EXIT_OK', 'RUN_TERMINAL', 'START_SETTLE',
           'STATUS_PERIOD', 'PacingNode', 'RunNode', 'main_for', 'msg_class', 'run_nodes']

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

RUN_TERMINAL = ('completed', 'failed', 'stopped')
"""Plant states after which no step follows."""

_READY_POLL = 0.02  # start-up match check period [s]
_HEARD_BEFORE_READY = ('hardware_in', 'hardware_record')
"""QoS profiles of subscriptions to an external plant: matched only once a message has arrived. The hardware
is not part of the handshake, and a subscription sees the hardware's publisher before that publisher has
matched it; Fast DDS blocks the publisher's writes while it matches a new reader (0.33 s seen under load),
which must not fall inside the run."""
_EXTERNAL_CHECK_EVERY = 100  # an in-process topic asks for subscribers outside the process every this many messages
_WATCHDOG_PERIOD = 0.25  # watchdog period [s]
DIAGNOSTICS_PERIOD = 1.0
"""``diagnostics`` period [s]; a change of state is published at once as well."""

OK, WARN, ERROR, STALE = (int.from_bytes(level, 'little') for level in
                          (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR, DiagnosticStatus.STALE))
_PARAM_TYPES = {'string': Parameter.Type.STRING, 'integer': Parameter.Type.INTEGER,
                'double': Parameter.Type.DOUBLE, 'bool': Parameter.Type.BOOL}


class LocalBus:
    """In-process delivery between the nodes of one process (rclpy has no intra-process transport).

    A topic whose publisher shares the process with subscribers (:func:`graph_spec.local_topics`)
    reaches them as a call instead of a DDS round trip: the publisher posts the bytes, and they
    are delivered in order once the callback that published them returns (never re-entrantly),
    as the executor would deliver them. The publisher still publishes on DDS when a subscriber
    outside the process exists (a node elsewhere, or a tool such as ``ros2 topic echo``).
    """

    def __init__(self) -> None:
        self.nodes: frozenset[str] = frozenset()
        self.flushers: list[Callable[[], Any]] = []  # run after each callback (the record links' sends)
        self._subscribers: dict[str, list[tuple[Any, Callable[[bytes], None]]]] = {}
        self._queue: deque[tuple[Any, Callable[[bytes], None], bytes]] = deque()
        self._draining = False

    def subscribe(self, topic: str, node: Any, callback: Callable[[bytes], None]) -> None:
        self._subscribers.setdefault(topic, []).append((node, callback))

    def post(self, topic: str, data: bytes) -> None:
        for node, callback in self._subscribers.get(topic, ()):
            self._queue.append((node, callback, data))

    def drain(self) -> None:
        if self._draining:
            return
        self._draining = True
        try:
            queue = self._queue
            while queue:
                node, callback, data = queue.popleft()
                if not node.finished.done():  # a node that finished handles no message (as off the executor)
                    callback(data)
        finally:
            self._draining = False
        for flush in self.flushers:
            flush()

    def wrap(self, callback: Callable[..., Any]) -> Callable[..., Any]:
        """``callback``, followed by the delivery of what it posted and the record links' sends (unchanged
        when there is neither)."""
        if len(self.nodes) < 2 and not self.flushers:
            return callback

        def run(*args: Any) -> Any:
            result = callback(*args)
            self.drain()
            return result

        return run


LOCAL_BUS = LocalBus()
"""The process's bus; :func:`run_nodes` sets its ``nodes`` before creating them."""


def msg_class(msgtype: str) -> type:
    """Message class of ``'pkg/msg/Name'``."""
    pkg, _, name = msgtype.split('/')
    return getattr(import_module(f'{pkg}.msg'), name)


class RunNode(Node):
    """Base of the leader, follower, plant and recorder nodes (one run, one scenario).

    Subclasses set :attr:`kind`, create their endpoints with :meth:`publisher` and
    :meth:`subscription`, call :meth:`endpoints_done` at the end of ``__init__`` and override
    the ``on_*`` hooks.
    """

    kind = ''

    def __init__(self, index: int | None = None) -> None:
        name = graph_spec.node_name(self.kind, index) if (self.kind != 'follower' or index is not None) else 'follower'
        # a follower made for a given index (several may share a process) gets that number as its parameter
        own = None
        if self.kind == 'follower' and index is not None:
            own = [Parameter('follower', Parameter.Type.INTEGER, index + 1)]
        try:  # read-only parameter services: ros2 param list/get work, set is refused
            super().__init__(name, parameter_overrides=own)
        except InvalidParameterTypeException:  # use_sim_time, declared by rclpy itself
            raise ConfigError(f'{name}: parameter use_sim_time must be true or false (bool); '
                              'e.g. -p use_sim_time:=false') from None
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.finished: Future = Future()
        self.exit_code = EXIT_FAILURE
        self.state = 'starting'
        self.peers: dict[str, dict[str, Any]] = {}
        self.plant_state = 'starting'
        self.recorder_closed = False
        self._terminal_since: float | None = None
        self.last_progress = time.monotonic()
        self.plant_lost_at: float | None = None  # steady time the plant's liveliness was lost (until it is back)

        self.param: dict[str, Any] = {}
        given = getattr(self, '_parameter_overrides', {})
        for p in params.for_kind(self.kind):
            if p.name == 'use_sim_time':
                continue
            if p.name in given:  # an integer for a double is taken as that number; another type is refused
                try:
                    value = params.coerce(p, given[p.name].value)
                except ConfigError as exc:
                    raise ConfigError(f'{self.get_name()}: {exc}') from None
                given[p.name] = Parameter(p.name, _PARAM_TYPES[p.type], value)
            desc = ParameterDescriptor(description=p.description, read_only=True)
            self.param[p.name] = self.declare_parameter(p.name, p.default, desc).value
            if p.required and self.param[p.name] in ('', 0):
                raise ConfigError(f'{self.get_name()}: parameter {p.name} is required ({p.description}); '
                                  f'e.g. --ros-args -p {p.name}:={params.example(p)} (see --help)')
        self.mode: str = self.param['mode']
        if self.mode not in MODES:
            raise ConfigError(f'{self.get_name()}: parameter mode must be one of {", ".join(MODES)}, got {self.mode!r}')
        for key in ('startup_timeout', 'stall_timeout'):
            if not self.param[key] > 0.0:
                raise ConfigError(f'{self.get_name()}: parameter {key} must be > 0 s, got {self.param[key]!r}')
        self.global_topics: str = self.param['global_topics']
        if self.global_topics not in graph_spec.GLOBAL_TOPICS:
            raise ConfigError(f'{self.get_name()}: parameter global_topics must be one of '
                              f'{", ".join(graph_spec.GLOBAL_TOPICS)}, got {self.global_topics!r}')
        self.plant: str = self.param['plant']
        self.command_interface: str = self.param['command_interface']
        try:
            graph_spec.check_shape(self.plant, self.command_interface, self.mode)
        except ValueError as exc:
            raise ConfigError(f'{self.get_name()}: {exc}') from None
        self.conductor = graph_spec.conductor_name(self.plant)
        self.scenario: Scenario = load_scenario(self.param['scenario'])
        gains = set(self.gain_names()) & set(given)
        if gains:
            g = sorted(gains)[0]
            raise ConfigError(f'{self.get_name()}: parameter {g} is a gain of controller '
                              f'{self.scenario.controller.name!r}, read-only on the node: set it in the scenario '
                              f'(controller.params.{g}) so that the run records it')
        unknown = params.unknown_parameters(given)
        if unknown:
            raise ConfigError(f'{self.get_name()}: unknown parameter(s) {", ".join(unknown)}; see --help for the '
                              'parameters of this node')
        self.dt_ns = self.scenario.dt_ns
        self.n_steps = self.scenario.n_steps
        self.index = index
        if self.kind == 'follower':
            number = int(self.param['follower'])
            if not 1 <= number <= self.scenario.n_followers:
                raise ConfigError(f'{self.get_name()}: parameter follower must be 1..{self.scenario.n_followers}, '
                                  f'got {number}')
            self.index = number - 1
        self.record_socket: str = self.param['record_socket']
        self.recording = 'direct' if self.record_socket else 'topics'
        self.actuators = bool(self.scenario.nominal_plant(0).extra_names)  # actuator_states in the run
        shape = {'plant': self.plant, 'interface': self.command_interface, 'actuators': self.actuators}
        self.spec = graph_spec.endpoints(self.kind, self.scenario.topology, self.index, self.recording, **shape)
        me = graph_spec.node_name(self.kind, self.index)
        self._bus = LOCAL_BUS
        process = LOCAL_BUS.nodes if me in LOCAL_BUS.nodes else frozenset()
        self._local_topics = graph_spec.local_topics(self.scenario.topology, process, self.recording, **shape)
        self._remote_subscribers = {e.topic for node, eps in graph_spec.system_endpoints(
            self.scenario.topology, self.recording, **shape).items()
            if node not in process for e in eps if e.direction == 'sub'}
        self.expected = graph_spec.expected_matches(self.scenario.topology, me, self.recording, process, **shape)
        self.record_link: RecordLink | None = None
        if self.recording == 'direct' and self.kind != 'recorder':
            self.record_link = RecordLink(self.record_socket, self.get_fully_qualified_name().lstrip('/'))
            LOCAL_BUS.flushers.append(self.record_link.flush)  # one send per callback, not per message
        self._recorded_pos = {relative(t): pos for pos, t in enumerate(run_topics(self.scenario.n_followers,
                                                                                  self.plant, self.actuators))}
        self._live_streams = bool(self.param.get('live_streams', False))
        self._pubs: dict[str, Any] = {}
        self._subs: dict[str, Any] = {}
        self._unheard: set[str] = set()  # the hardware's topics this node has had no message on yet

        self._status_pub = self.create_publisher(String, graph_spec.TOPIC_NODE_STATUS, self.qos('status'))
        self.create_subscription(String, graph_spec.TOPIC_NODE_STATUS, self._bus.wrap(self._on_status),
                                 self.qos('status_in'))
        self._diag_pub = self.publisher(graph_spec.DIAGNOSTICS)
        self._diag_state = ''
        self._startup_t0 = time.monotonic()
        self._ready_timer = self.create_timer(_READY_POLL, self._check_ready, clock=self.steady)
        self._watchdog = self.create_timer(_WATCHDOG_PERIOD, self._on_watchdog, clock=self.steady)
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics, clock=self.steady)

    # ------------------------------------------------------------------ endpoints

    def gain_names(self) -> tuple[str, ...]:
        """Names of the ROS parameters that show the law's gains (the follower's; none on other nodes)."""
        return ()

    def create_timer(self, timer_period_sec: float, callback: Any, *args: Any, **kwargs: Any) -> Any:
        """rclpy's ``create_timer``; what the callback publishes in-process is delivered when it returns."""
        return super().create_timer(timer_period_sec, self._bus.wrap(callback), *args, **kwargs)

    def qos(self, name: str) -> Any:
        return to_rclpy(profile(name, self.mode, self.scenario.dt))

    def _declared(self, direction: str, topic: str) -> graph_spec.Endpoint:
        for e in self.spec:
            if e.direction == direction and e.topic == topic and not e.implicit:
                return e
        raise RuntimeError(f'{self.get_name()}: {direction} {topic} is not declared in graph_spec')

    @property
    def namespace(self) -> str:
        """The node's namespace, ``''`` for none (``/cell_a`` under ``-r __ns:=/cell_a``)."""
        ns = self.get_namespace()
        return '' if ns == '/' else ns

    def wire_name(self, topic: str) -> str:
        """The ROS name an endpoint of ``topic`` (relative) uses: ``/diagnostics`` for ``diagnostics`` with
        ``global_topics`` absolute, else the relative name (resolved in the namespace)."""
        return '/' + topic if topic == graph_spec.DIAGNOSTICS and self.global_topics == 'absolute' else topic

    def publisher(self, topic: str) -> Any:
        """Create the declared publisher of ``topic`` (a contract name such as ``/arm_1/command``, used
        relative to the node's namespace)."""
        topic = relative(topic)
        e = self._declared('pub', topic)
        pub = self.create_publisher(msg_class(e.msgtype), self.wire_name(topic), self.qos(e.qos))
        self._pubs[topic] = pub
        if topic in self._local_topics:
            pub = LocalPublisher(pub, self._bus, topic, topic in self._remote_subscribers)
        if self.record_link is not None and topic in self._recorded_pos:
            live = self._live_streams or not graph_spec.recorder_only(topic)
            return RecordedPublisher(pub, self.record_link, self._recorded_pos[topic], live)
        return pub

    def subscription(self, topic: str, callback: Any, *, deadline: Any = None, liveliness: Any = None,
                     raw: bool = True) -> Any:
        """Create the declared subscription of ``topic`` (relative, as :meth:`publisher`); ``callback`` gets the
        serialized message (bytes), or the message with ``raw=False``."""
        topic = relative(topic)
        e = self._declared('sub', topic)
        if topic in self._local_topics:  # its publisher is in this process: taken in-process, no DDS endpoint
            self._bus.subscribe(topic, self, callback)
            self._subs[topic] = None
            return None
        wrap = self._bus.wrap
        if e.qos in _HEARD_BEFORE_READY and self.expected.get(('sub', topic), 0) > 0:
            callback = self._heard_first(topic, callback)
        events = SubscriptionEventCallbacks(deadline=deadline and wrap(deadline),
                                            liveliness=liveliness and wrap(liveliness))
        sub = self.create_subscription(msg_class(e.msgtype), self.wire_name(topic), wrap(callback), self.qos(e.qos),
                                       event_callbacks=events, raw=raw)
        self._subs[topic] = sub
        return sub

    def _heard_first(self, topic: str, callback: Any) -> Any:
        self._unheard.add(topic)

        def heard(data: Any) -> None:
            self._unheard.discard(topic)
            callback(data)
        return heard

    def endpoints_done(self) -> None:
        """Check that the node created exactly its declared endpoints."""
        made = {('pub', t) for t in self._pubs} | {('sub', t) for t in self._subs}
        declared = {(e.direction, e.topic) for e in self.spec
                    if not e.implicit and e.topic != graph_spec.TOPIC_NODE_STATUS}
        if made != declared:
            raise RuntimeError(f'{self.get_name()}: endpoints differ from graph_spec: '
                               f'missing {sorted(declared - made)}, extra {sorted(made - declared)}')

    def unmatched(self) -> list[str]:
        """Endpoints with fewer matched peers than expected, as ``'sub /topic: 1/2'``."""
        out = []
        for (direction, topic), need in self.expected.items():
            if direction == 'pub':
                have = self._pubs[topic].get_subscription_count()
            else:
                have = self._subs[topic].get_publisher_count()  # local subscriptions are not expected
            if have < need:
                out.append(f'{direction} {topic}: {have}/{need}')
        out.extend(f'sub {topic}: no message from the hardware yet' for topic in sorted(self._unheard))
        if self.record_link is not None and not self.record_link.connect():
            out.append(f'{self.record_link.error or "record socket: not connected"}')
        return out

    def _check_ready(self) -> None:
        missing = self.unmatched()
        if not missing:
            self._ready_timer.cancel()
            self.publish_status('ready')
            self.get_logger().info(f'ready after {time.monotonic() - self._startup_t0:.2f} s')
            self.on_ready()
        elif time.monotonic() - self._startup_t0 > self.param['startup_timeout']:
            self._ready_timer.cancel()
            self.fail(f'discovery timed out after {self.param["startup_timeout"]:g} s; unmatched: '
                      + ', '.join(missing))

    # ------------------------------------------------------------------ status

    def publish_status(self, state: str | None = None, **fields: Any) -> None:
        """Publish this node's state (latched) with extra JSON fields."""
        if state is not None:
            self.state = state
        if self.record_link is not None:  # the messages a state counts reach the recorder before it
            self.record_link.flush()
        if self.state != self._diag_state:  # first, so a node that acts on the state has the diagnostics sent too
            self.publish_diagnostics()
        msg = String()
        msg.data = json.dumps({'node': self.get_name(), 'state': self.state, **fields}, sort_keys=True)
        self._status_pub.publish(msg)

    # ------------------------------------------------------------------ diagnostics

    def sim_time_ns(self) -> int:
        """Sim time this node has reached [ns]: the stamp of its diagnostics (so they sit in the run's timeline)."""
        return 0

    def diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        """``(level, message, values)`` of this node for ``diagnostics``; subclasses add their counters."""
        if self.state == 'failed':
            level = ERROR
        elif self.state == 'starting' or self.plant_lost_at is not None:
            level = STALE  # not yet producing, or its input (the plant) is gone
        else:
            level = OK
        message = 'running' if self.state == 'ready' and self.plant_state == 'running' else self.state
        if self.plant_lost_at is not None:
            message += '; lost the plant'
        return level, message, {'state': self.state, 'mode': self.mode, 'plant': self.plant_state}

    def hardware_id(self) -> str:
        return f'scenario {self.scenario.name}'

    def publish_diagnostics(self) -> None:
        """Publish one ``DiagnosticArray`` with this node's status (level, message, counters as key/values)."""
        level, message, values = self.diagnostics()
        self._diag_state = self.state
        status = DiagnosticStatus()
        status.level = bytes([level])
        status.name = self.get_fully_qualified_name().lstrip('/')
        status.message = message[:300]
        status.hardware_id = self.hardware_id()
        status.values = [KeyValue(key=str(k), value=v if isinstance(v, str) else json.dumps(v, sort_keys=True))
                         for k, v in values.items()]
        msg = DiagnosticArray()
        sec, nanosec = divmod(max(0, int(self.sim_time_ns())), 1_000_000_000)
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        msg.status = [status]
        self._diag_pub.publish(msg)

    def _on_status(self, msg: String) -> None:
        try:
            st = json.loads(msg.data)
        except json.JSONDecodeError:
            return
        if not isinstance(st, dict):
            return
        name = str(st.get('node', ''))
        self.peers[name] = st
        if name == self.conductor:
            self.plant_state = str(st.get('state', ''))
            if self.plant_state in RUN_TERMINAL and self._terminal_since is None:
                self._terminal_since = time.monotonic()
            self.on_plant_status(st)
        elif name == 'recorder' and st.get('state') == 'closed':
            self.on_recorder_closed(st)
        self.on_peer_status(name, st)

    def all_ready(self) -> list[str]:
        """Names of the nodes of this run that have not reported ready yet."""
        names = graph_spec.node_names(self.scenario.n_followers, self.plant)
        return [n for n in names if n != self.get_name() and self.peers.get(n, {}).get('state', 'starting') == 'starting']

    @property
    def run_over(self) -> bool:
        return self.plant_state in RUN_TERMINAL

    # ------------------------------------------------------------------ watchdog and ending

    def progress(self) -> None:
        """Mark that the node did something useful now (resets the stall watchdog)."""
        self.last_progress = time.monotonic()

    def _on_watchdog(self) -> None:
        if self.finished.done():
            return
        now = time.monotonic()
        give_up = 2.0 * self.param['stall_timeout']
        if self._terminal_since is not None and now - self._terminal_since > give_up and self.kind != 'recorder':
            self.finish(self.code_after_run(), f'the run ended {give_up:g} s ago and the recorder did not report; '
                        'exiting')
            return
        self.on_watchdog(now)

    def finish(self, code: int, message: str | None = None, *, error: bool = False) -> None:
        """End the node with exit ``code`` (the executor returns)."""
        if self.finished.done():
            return
        if message:
            (self.get_logger().error if error else self.get_logger().info)(message)
        self.exit_code = code
        self.finished.set_result(code)

    def fail(self, message: str) -> None:
        """Report a failure of this node, then end it with exit code 1."""
        self.publish_status('failed', reason=message)
        self.finish(EXIT_FAILURE, message, error=True)

    def code_after_run(self) -> int:
        """Exit code once the run is over: 1 if the node failed or the run ended while it had lost the plant."""
        if self.plant_lost_at is not None and self.state != 'failed':
            self.get_logger().error('the run ended while the plant was lost')
            return EXIT_FAILURE
        return EXIT_FAILURE if self.state == 'failed' else EXIT_OK

    def plant_liveliness(self, ev: Any, where: str) -> str | None:
        """Track the liveliness of a plant stream: ``'lost'``, ``'back'``, or ``None`` when nothing changed.

        A lost plant is waited for rather than failed at once: one lapsed lease can be a cut link
        or a process starved for a moment, and the plant may come back. A plant that really died
        is handled by the recorder, which closes the bag 3 s after its last message (every node
        then exits with code 1), and otherwise by the stall watchdog.
        """
        if ev.alive_count == 0 and ev.not_alive_count_change > 0 and self.plant_state == 'running':
            if self.plant_lost_at is None:
                self.plant_lost_at = time.monotonic()
                self.get_logger().error(f'lost the plant (liveliness) {where}; waiting up to '
                                        f'{2.0 * self.param["stall_timeout"]:g} s for it to return')
                return 'lost'
        elif ev.alive_count > 0 and self.plant_lost_at is not None:
            away = time.monotonic() - self.plant_lost_at
            self.plant_lost_at = None
            self.get_logger().info(f'the plant is back after {away:.2f} s')
            return 'back'
        return None

    # ------------------------------------------------------------------ hooks

    def on_ready(self) -> None:
        """This node's endpoints are all matched."""

    def on_plant_status(self, st: dict[str, Any]) -> None:
        """The plant published its state."""

    def on_peer_status(self, name: str, st: dict[str, Any]) -> None:
        """Any node published its state."""

    def on_recorder_closed(self, st: dict[str, Any]) -> None:
        """The recorder closed the bag: the run is over for everybody."""
        self.recorder_closed = True
        if self.kind != 'recorder':
            self._status_pub.wait_for_all_acked(Duration(seconds=1.0))  # our last state reaches everyone
            self.finish(self.code_after_run(), 'the recorder closed the bag; exiting')

    def on_watchdog(self, now: float) -> None:
        """Called every 0.25 s of wall time (``now``: ``time.monotonic()``)."""
        if self.state in ('ready', 'running') and self.plant_state == 'running':
            limit = 2.0 * self.param['stall_timeout']
            if now - self.last_progress > limit:
                self.fail(f'no progress for {limit:g} s while the plant is running; giving up')

    def on_interrupt(self) -> int:
        """SIGINT or SIGTERM arrived (the context is shut down already); returns the exit code.

        0 if the run was over for this node (the plant reported its end or the recorder closed
        the bag) and the node itself did not fail, else 130.
        """
        over = self.run_over or self.recorder_closed
        return EXIT_OK if over and self.state != 'failed' else EXIT_INTERRUPTED

    def on_exit(self) -> None:
        """The process is ending, by any path (the run's end, a signal, an error); the context is still up, so the
        node may publish a last message (a follower's zero command). Called once, before :meth:`close`."""

    def close(self) -> None:
        """Release what the node holds outside ROS (the recorder's bag); called once at exit."""


STATUS_PERIOD = 0.25
"""A pacing node's status (and status file) while running, at most this often [s]."""
START_SETTLE = 0.2
"""A run starts this long after every node has reported ready [s]: two reliable heartbeat periods of the
run's DDS profile, so a sample written at once after an endpoint matched, which DDS may drop for a
volatile reader that has not seen the writer's first heartbeat, is not the run's first."""


class PacingNode(RunNode):
    """The node that paces a run: the plant node, or the conductor with an external plant. Its run status goes
    out as its node status and to its ``status_file`` (for whoever started the run)."""

    def init_pacing(self) -> None:
        self._settle_timer: Any = None
        self._settled = False
        self.status_file = Path(self.param['status_file']) if self.param['status_file'] else None
        self.run_status = ''
        self.faults: list[str] = []
        self.t_start = 0.0
        self.t_end = 0.0
        self._next_status = 0.0
        self._tick: Any = None

    def stats(self) -> dict[str, Any]:
        raise NotImplementedError

    def _maybe_start(self) -> None:
        raise NotImplementedError

    def settled(self) -> bool:
        """Every node has been ready for :data:`START_SETTLE`; until then False, and :meth:`_maybe_start` is
        called again once it has."""
        if self.all_ready():
            return False
        if self._settle_timer is None:
            def settled() -> None:
                self._settle_timer.cancel()
                self._settled = True
                self._maybe_start()
            self._settle_timer = self.create_timer(START_SETTLE, settled, clock=self.steady)
        return self._settled

    def status_now(self, force: bool = False) -> None:
        """Publish the run status (and write the status file), at most every :data:`STATUS_PERIOD` unless ``force``."""
        now = time.monotonic()
        if not force and now < self._next_status:
            return
        self._next_status = now + STATUS_PERIOD
        st = self.stats()
        if self.run_status:
            st['status'] = self.run_status
        if self.faults:
            st['faults'] = self.faults
        self.publish_status(None, **st)
        if self.status_file is not None:
            tmp = self.status_file.with_suffix('.tmp')
            tmp.write_text(json.dumps({'node': self.get_name(), 'state': self.state, **st}, sort_keys=True))
            os.replace(tmp, self.status_file)

    def end_run(self, state: str, status: str) -> bool:
        """End the run as ``state`` with ``status`` and say so; False if it had ended already."""
        if self.state in RUN_TERMINAL:
            return False
        self.t_end = time.monotonic()
        self.state = state
        self.run_status = status
        if self._tick is not None:
            self._tick.cancel()
        self.status_now(force=True)
        return True

    def _end_run(self, state: str, status: str) -> None:
        raise NotImplementedError

    def check_startup(self, now: float) -> None:
        """Fail the run once start-up has taken longer than ``startup_timeout`` with a node not ready."""
        waiting = self.all_ready()
        if waiting and now - self._startup_t0 > self.param['startup_timeout']:
            self._end_run('failed', f'failed: start-up timed out after {self.param["startup_timeout"]:g} s; '
                          f'not ready: {", ".join(waiting)}')

    def code_after_run(self) -> int:
        return EXIT_OK if self.state == 'completed' else EXIT_FAILURE

    def sim_time_ns(self) -> int:
        return min(self.k, self.n_steps - 1) * self.dt_ns  # the last step's stamp once the run is over

    def on_interrupt(self) -> int:
        return EXIT_OK if self.state == 'completed' else EXIT_INTERRUPTED


class LocalPublisher:
    """A publisher whose topic has subscribers in this process: posts to the :class:`LocalBus`, and
    publishes on DDS as well when a subscriber elsewhere is declared (``remote``) or matched."""

    __slots__ = ('_bus', '_external', '_topic', '_until_check', 'pub', 'remote')

    def __init__(self, pub: Any, bus: LocalBus, topic: str, remote: bool) -> None:
        self.pub = pub
        self._bus = bus
        self._topic = topic
        self.remote = remote
        self._external = False
        self._until_check = 0

    def publish(self, data: bytes) -> None:
        self._bus.post(self._topic, data)
        self._until_check -= 1
        if self._until_check <= 0:  # a tool may subscribe from outside at any time; asking costs a call
            self._until_check = _EXTERNAL_CHECK_EVERY
            self._external = self.pub.get_subscription_count() > 0
        if self.remote or self._external:
            self.pub.publish(data)

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count()


class RecordedPublisher:
    """A publisher of a recorded topic under direct recording: each message goes to the recorder over
    the node's :class:`~hydro_sync_nodes.nodes.record_link.RecordLink`, and on DDS unless only the
    recorder reads the topic (``live``: published there too)."""

    __slots__ = ('_link', '_pos', 'live', 'pub')

    def __init__(self, pub: Any, link: RecordLink, pos: int, live: bool) -> None:
        self.pub = pub
        self._link = link
        self._pos = pos
        self.live = live

    def publish(self, data: bytes) -> None:
        if self.live:
            self.pub.publish(data)
        self._link.send(self._pos, data)

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count()


_SPIN_SLICE = 0.05  # [s]


class _StopSignal:
    """SIGINT and SIGTERM while nodes run: the handler only notes the signal (it may run inside a callback);
    the spin loop raises :class:`~hydro_sync_nodes.signals.Interrupted` between two slices."""

    def __init__(self) -> None:
        self.signum = 0
        self._old = {}
        if threading.current_thread() is threading.main_thread():
            self._old = {sig: signal.signal(sig, self._note) for sig in STOP_SIGNALS}

    def _note(self, signum: int, _frame: object) -> None:
        self.signum = self.signum or signum

    def check(self) -> None:
        if self.signum:
            raise Interrupted(self.signum)

    def restore(self) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)
        self._old = {}


def main_for(cls: type[RunNode], args: list[str] | None = None) -> int:
    """Run one node until it finishes or is interrupted; returns the process exit code (``--help``: its
    parameters)."""
    argv = list(sys.argv if args is None else args)
    if params.wants_help(argv):
        print(params.help_text([cls.kind], f'hydrosync_{cls.kind}'))
        return EXIT_OK

    def make() -> list[RunNode]:
        if cls.kind != 'follower':
            return [cls()]
        peeked = params.peek_parameter(argv, 'follower')
        return [cls(int(peeked) - 1 if peeked and peeked.isdigit() and int(peeked) > 0 else None)]

    return run_nodes(argv, make)


def run_nodes(argv: list[str], make: Callable[[], Iterable[RunNode]], names: Iterable[str] = ()) -> int:
    """Run the nodes ``make`` creates on one executor until each finished or the process is interrupted.

    Several nodes share the process's DDS participant (ROS composition style); ``names`` (their
    node names) lets the topics between them go in-process (:class:`LocalBus`). A node that
    finishes is taken off the executor at once (it handles no message after that); every
    node's endpoints go when the process ends. The exit code is the highest of the nodes' codes.
    """
    restore_default_sigint()  # a parent may have left SIGINT ignored
    try:
        refuse_secure_mode()
    except ConfigError as exc:
        print(f'hydro_sync_nodes: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        # SIGINT and SIGTERM are ours, not rclpy's: rclpy's handler shuts the context down at once, and a
        # follower must still publish its final zero command (on_exit) before that
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - malformed --ros-args: one line, not a traceback
        text = ' '.join(str(exc).split()) or type(exc).__name__
        print(f'hydro_sync_nodes: error: bad ROS arguments: {text}', file=sys.stderr)
        return EXIT_BAD_INPUT
    nodes: list[RunNode] = []
    retired: set[int] = set()
    code = EXIT_FAILURE
    executor = None
    stop = _StopSignal()
    try:
        LOCAL_BUS.nodes = frozenset(names)
        for node in make():
            nodes.append(node)
        if not nodes:
            raise ConfigError('no node to run')
        from rclpy.experimental.events_executor import EventsExecutor

        executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        # rclpy 7.1.6: EventsExecutor.spin_until_future_complete without a timeout never returns
        # (it busy-waits and runs no callback); with a timeout it works, so spin in slices (a signal is
        # acted on between two slices)
        spin_slice = _SPIN_SLICE
        while rclpy.ok(context=nodes[0].context):
            stop.check()
            pending = [node for node in nodes if not node.finished.done()]
            for n, node in enumerate(nodes):
                if node.finished.done() and n not in retired and pending:
                    executor.remove_node(node)
                    retired.add(n)
            if not pending:
                break
            executor.spin_until_future_complete(pending[0].finished, timeout_sec=spin_slice)
        code = max(node.exit_code if node.finished.done() else node.on_interrupt() for node in nodes)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = max((node.exit_code if node.finished.done() else node.on_interrupt() for node in nodes),
                   default=EXIT_INTERRUPTED)
    except ConfigError as exc:
        print(f'hydro_sync_nodes: error: {exc}', file=sys.stderr)
        code = EXIT_BAD_INPUT
    except Exception:  # noqa: BLE001 - a node must log what killed it
        traceback.print_exc()
        code = EXIT_FAILURE
    finally:
        stop.restore()
        for node in nodes:  # while the context is alive: a follower's final zero command
            try:
                node.on_exit()
            except Exception:  # noqa: BLE001
                traceback.print_exc()
        for flush in LOCAL_BUS.flushers:  # what the last callbacks queued for the recorder
            flush()
        for node in nodes:
            try:
                node.close()
            except Exception:  # noqa: BLE001
                traceback.print_exc()
                code = code or EXIT_FAILURE
        if nodes:
            exit_if_teardown_hangs(code)
        if executor is not None:
            # Let go of every entity while the context is alive (left to the executor's
            # destructor, the event handlers would be destroyed after ``try_shutdown``).
            try:
                executor.shutdown(timeout_sec=TEARDOWN_LIMIT)
            except Exception:  # noqa: BLE001 - the run is over; the node's own teardown follows
                traceback.print_exc()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
