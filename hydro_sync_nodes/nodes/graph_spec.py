"""Which node publishes and subscribes which topic, with which QoS profile: the ROS graph as data.

The nodes create their publishers and subscriptions from :func:`endpoints`, wait at start-up
until every endpoint is matched as :func:`expected_matches` says, and
``interfaces_doc/nodes.md`` holds the same tables (``test/nodes/test_nodes_doc.py`` compares
them with :data:`DECLARATIONS`, :data:`~hydro_sync_nodes.nodes.qos.PROFILES` and
:data:`~hydro_sync_nodes.nodes.params.PARAMETERS`).

Topic templates are relative ROS names (``arm_<i>/command``), resolved in the node's namespace:
``/arm_1/command`` without one, ``/cell_a/arm_1/command`` under ``-r __ns:=/cell_a``. They use
``<i>`` for the follower a declaration belongs to and ``<j>`` for a graph neighbour of it
(1-based in names). Scopes:

- ``one``: a single topic without placeholder;
- ``own``: ``<i>`` is the follower node's own number;
- ``neighbours``: one endpoint per graph neighbour ``j`` of follower ``i`` (``a_ij > 0``, the
  followers ``i`` receives from);
- ``every``: one endpoint per follower ``i`` of the run (plant and recorder).

Conditions (``;`` between clauses, all of which must hold):

- ``pinned``: the endpoint exists only if the follower is pinned to the leader (``b_i > 0``);
- ``recording: topics``: only when the recorder subscribes to the recorded topics; with direct
  recording (:mod:`~hydro_sync_nodes.nodes.record_link`, what ``hydrosync run`` uses) the nodes
  hand it their messages over a local socket instead, and the topics only the recorder reads
  have no subscription at all;
- ``plant: sim`` / ``plant: external``: in runs with the plant simulator, or against an external
  plant (real arms, :data:`PLANTS`): there the ``conductor`` starts, paces and ends the run, and
  the ``hardware`` (:data:`HARDWARE`, not a node of ours) publishes the joint states and takes the
  commands;
- ``interface: joint_state`` / ``interface: float64_multi_array``: the followers' command interface
  (:data:`COMMAND_INTERFACES`);
- ``actuators``: the plant has measured actuator states (chamber pressures), so ``actuator_states``
  flows beside ``joint_states`` (from an external plant only if the hardware sends it: the
  :data:`HARDWARE` declares no publisher of it, so no node waits for one).
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..contract import (
    ACTUATOR_LEAF,
    FOLLOWER_LEAVES,
    MEASURED_LEAVES,
    MSG_CLOCK,
    MSG_DIAGNOSTIC_ARRAY,
    MSG_JOINT_STATE,
    MSG_JOINT_TRAJECTORY,
    MSG_MARKER_ARRAY,
    SIMULATED_LEAVES,
    TOPIC_CLOCK,
    TOPIC_DIAGNOSTICS,
    TOPIC_REFERENCE,
    TOPIC_VIZ,
    relative,
)

if TYPE_CHECKING:
    from ..core.graph import Topology

__all__ = [
    'CLOCK',
    'COMMAND_INTERFACES',
    'DECLARATIONS',
    'DIAGNOSTICS',
    'GLOBAL_TOPICS',
    'HARDWARE',
    'HARDWARE_COMMANDS',
    'KINDS',
    'MSG_FLOAT64_MULTI_ARRAY',
    'MSG_STRING',
    'PLANTS',
    'RECORDER_ONLY',
    'RECORDING_MODES',
    'REFERENCE',
    'TOPIC_NODE_STATUS',
    'VIZ',
    'Declaration',
    'Endpoint',
    'check_shape',
    'conductor_name',
    'endpoints',
    'expected_matches',
    'local_topics',
    'recorder_only',
    'node_name',
    'node_names',
    'system_endpoints',
]

KINDS = ('leader', 'follower', 'plant', 'recorder', 'conductor')
PLANTS = ('sim', 'external')
"""The plant of a run (node parameter ``plant``): the project's simulator node, or external (real arms, or any
process that speaks ``joint_states`` and the command interface)."""
COMMAND_INTERFACES = ('joint_state', 'float64_multi_array')
"""How followers command (node parameter ``command_interface``): ``sensor_msgs/JointState`` effort on
``arm_<i>/command``, or ``std_msgs/Float64MultiArray`` on :data:`HARDWARE_COMMANDS` (ros2_control's forward
command controller; external plant only)."""
HARDWARE = 'hardware'
"""The external plant in :func:`system_endpoints` (its endpoints count as peers; it is no node of ours)."""
HARDWARE_COMMANDS = 'arm_<i>/effort_controller/commands'
MSG_FLOAT64_MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'
TOPIC_NODE_STATUS = 'hydro_sync/node_status'
"""JSON start-up and shutdown states (relative name, like every topic here)."""
MSG_STRING = 'std_msgs/msg/String'
REFERENCE, CLOCK, VIZ, DIAGNOSTICS = (relative(t) for t in (TOPIC_REFERENCE, TOPIC_CLOCK, TOPIC_VIZ, TOPIC_DIAGNOSTICS))
GLOBAL_TOPICS = ('absolute', 'namespaced')
"""Where ``clock`` and ``diagnostics`` go in a namespaced run (node parameter ``global_topics``): on the absolute
``/clock`` and ``/diagnostics`` (the default, where ROS tools listen), or under the namespace."""
RECORDING_MODES = ('direct', 'topics')
"""How the recorder gets the recorded topics: over a local socket from each node, or by subscribing."""
RECORDER_ONLY = ('plant_state', 'plant_internals', 'controller_state')
"""Follower-topic leaves no node but the recorder reads (published on DDS with direct recording only
when ``live_streams`` is set)."""


def recorder_only(topic: str) -> bool:
    """Whether ``topic`` (``arm_1/plant_state``, absolute or relative) is one of :data:`RECORDER_ONLY`."""
    return topic.rsplit('/', 1)[-1] in RECORDER_ONLY


@dataclass(frozen=True)
class Declaration:
    """One publisher or subscription of a node kind.

    Attributes:
        kind: node kind (:data:`KINDS`).
        direction: ``'pub'`` or ``'sub'``.
        topic: topic template (``<i>``, ``<j>`` placeholders).
        msgtype: ROS message type.
        qos: profile name in :data:`~hydro_sync_nodes.nodes.qos.PROFILES`.
        scope: ``one``, ``own``, ``neighbours`` or ``every`` (module docstring).
        condition: ``''`` (always), ``'pinned'`` or ``'recording: topics'``.
        rate: how often messages flow (for the docs).
        implicit: created by rclpy itself (the ``use_sim_time`` clock subscription), not by the node.
    """

    kind: str
    direction: str
    topic: str
    msgtype: str
    qos: str
    scope: str
    condition: str
    rate: str
    implicit: bool = False


def _leaf(leaf: str) -> str:
    return FOLLOWER_LEAVES[leaf][0]


def _simulated_only(topic: str) -> bool:
    """A recorded topic the recorder subscribes only with the plant simulator: what only it publishes, and the
    joint states (an external plant's go to a subscription of their own)."""
    return topic == VIZ or topic.rsplit('/', 1)[-1] in (*SIMULATED_LEAVES, *MEASURED_LEAVES)


def _record_condition(topic: str) -> str:
    condition = 'recording: topics' + ('; plant: sim' if _simulated_only(topic) else '')
    return condition + ('; actuators' if topic.endswith(ACTUATOR_LEAF) else '')


_VIZ_RATE = 'every round(1/(30 dt)) steps'
_RECORDED = [(REFERENCE, MSG_JOINT_TRAJECTORY, 'one', '1/dt')] + [
    (f'arm_<i>/{leaf}', _leaf(leaf), 'every', '1/dt') for leaf in FOLLOWER_LEAVES
] + [(VIZ, MSG_MARKER_ARRAY, 'one', _VIZ_RATE)]

DECLARATIONS: tuple[Declaration, ...] = (
    Declaration('leader', 'pub', REFERENCE, MSG_JOINT_TRAJECTORY, 'stream', 'one', '', '1/dt'),
    Declaration('leader', 'sub', CLOCK, MSG_CLOCK, 'clock', 'one', '', '1/dt'),
    Declaration('follower', 'sub', 'arm_<i>/joint_states', MSG_JOINT_STATE, 'stream_in', 'own', 'plant: sim', '1/dt'),
    Declaration('follower', 'sub', 'arm_<i>/joint_states', MSG_JOINT_STATE, 'hardware_in', 'own', 'plant: external',
                'as the hardware sends'),
    Declaration('follower', 'sub', f'arm_<i>/{ACTUATOR_LEAF}', MSG_JOINT_STATE, 'stream_in', 'own',
                'plant: sim; actuators', '1/dt'),
    Declaration('follower', 'sub', f'arm_<i>/{ACTUATOR_LEAF}', MSG_JOINT_STATE, 'hardware_in', 'own',
                'plant: external; actuators', 'as the hardware sends'),
    Declaration('follower', 'sub', 'arm_<j>/shared_state', MSG_JOINT_TRAJECTORY, 'stream_in', 'neighbours', '', '1/dt'),
    Declaration('follower', 'sub', REFERENCE, MSG_JOINT_TRAJECTORY, 'stream_in', 'one', 'pinned', '1/dt'),
    Declaration('follower', 'pub', 'arm_<i>/shared_state', MSG_JOINT_TRAJECTORY, 'stream', 'own', '', '1/dt'),
    Declaration('follower', 'pub', 'arm_<i>/command', MSG_JOINT_STATE, 'stream', 'own', 'interface: joint_state',
                '1/dt'),
    Declaration('follower', 'pub', HARDWARE_COMMANDS, MSG_FLOAT64_MULTI_ARRAY, 'hardware_out', 'own',
                'interface: float64_multi_array', '1/dt'),
    Declaration('follower', 'pub', 'arm_<i>/command', MSG_JOINT_STATE, 'stream', 'own',
                'interface: float64_multi_array; recording: topics', '1/dt'),  # the command as recorded
    Declaration('follower', 'pub', 'arm_<i>/controller_state', MSG_JOINT_STATE, 'stream', 'own', '', '1/dt'),
    Declaration('plant', 'sub', 'arm_<i>/command', MSG_JOINT_STATE, 'stream_in', 'every', '', '1/dt'),
    Declaration('plant', 'pub', 'arm_<i>/joint_states', MSG_JOINT_STATE, 'stream', 'every', '', '1/dt'),
    Declaration('plant', 'pub', f'arm_<i>/{ACTUATOR_LEAF}', MSG_JOINT_STATE, 'stream', 'every', 'actuators', '1/dt'),
    Declaration('plant', 'pub', 'arm_<i>/plant_state', MSG_JOINT_STATE, 'stream', 'every', '', '1/dt'),
    Declaration('plant', 'pub', 'arm_<i>/plant_internals', MSG_JOINT_STATE, 'stream', 'every', '', '1/dt'),
    Declaration('plant', 'pub', CLOCK, MSG_CLOCK, 'clock', 'one', '', '1/dt'),
    Declaration('plant', 'pub', VIZ, MSG_MARKER_ARRAY, 'viz', 'one', '', _VIZ_RATE),
    *(Declaration('recorder', 'sub', topic, msgtype, 'record', scope, _record_condition(topic), rate)
      for topic, msgtype, scope, rate in _RECORDED),
    Declaration('recorder', 'sub', 'arm_<i>/joint_states', MSG_JOINT_STATE, 'hardware_record', 'every',
                'plant: external', 'as the hardware sends'),
    Declaration('recorder', 'sub', f'arm_<i>/{ACTUATOR_LEAF}', MSG_JOINT_STATE, 'hardware_record', 'every',
                'plant: external; actuators', 'as the hardware sends'),
    Declaration('conductor', 'pub', CLOCK, MSG_CLOCK, 'clock', 'one', '', '1/dt'),
    Declaration('recorder', 'sub', DIAGNOSTICS, MSG_DIAGNOSTIC_ARRAY, 'diagnostics_in', 'one', '', '1 Hz per node'),
    *(Declaration(kind, 'pub', DIAGNOSTICS, MSG_DIAGNOSTIC_ARRAY, 'diagnostics', 'one', '', '1 Hz and on change')
      for kind in KINDS),
    *(Declaration(kind, 'pub', TOPIC_NODE_STATUS, MSG_STRING, 'status', 'one', '', 'on change, plant 4 Hz')
      for kind in KINDS),
    *(Declaration(kind, 'sub', TOPIC_NODE_STATUS, MSG_STRING, 'status_in', 'one', '', 'on change, plant 4 Hz')
      for kind in KINDS),
)
"""Every endpoint of every node kind."""


@dataclass(frozen=True)
class Endpoint:
    """A concrete endpoint of one node: topic name without placeholders."""

    direction: str
    topic: str
    msgtype: str
    qos: str
    implicit: bool = False


def node_name(kind: str, index: int | None = None) -> str:
    """ROS node name: ``leader``, ``plant``, ``recorder``, ``conductor`` or ``follower_<i>`` (``index`` 0-based)."""
    if kind not in KINDS:
        raise ValueError(f'unknown node kind {kind!r}; expected one of {", ".join(KINDS)}')
    if kind == 'follower':
        if index is None:
            raise ValueError('a follower node needs its follower index')
        return f'follower_{index + 1}'
    return kind


def node_names(n_followers: int, plant: str = 'sim') -> list[str]:
    """Every node of a run with ``n_followers`` followers (``plant: external``: the conductor instead of the plant)."""
    return ['recorder', conductor_name(plant), 'leader'] + [node_name('follower', i) for i in range(n_followers)]


def conductor_name(plant: str = 'sim') -> str:
    """The node that starts, paces and ends a run: the plant simulator, or the conductor with an external plant."""
    if plant not in PLANTS:
        raise ValueError(f'unknown plant {plant!r}; expected one of {", ".join(PLANTS)}')
    return 'plant' if plant == 'sim' else 'conductor'


def check_shape(plant: str, interface: str, mode: str | None = None) -> None:
    """Refuse (``ValueError``, one line) an unknown plant or command interface, Float64MultiArray commands to the
    plant simulator, and (``mode`` given) an external plant in lockstep mode."""
    conductor_name(plant)
    if interface not in COMMAND_INTERFACES:
        raise ValueError(f'unknown command interface {interface!r}; expected one of {", ".join(COMMAND_INTERFACES)}')
    if plant == 'sim' and interface != 'joint_state':
        raise ValueError('the plant simulator takes joint_state commands; float64_multi_array needs an external plant')
    if plant == 'external' and mode is not None and mode != 'realtime':
        raise ValueError(f'an external plant runs in realtime mode only, got mode {mode}: real arms cannot wait for '
                         'a slow step')


def _holds(condition: str, topology: Topology, index: int | None, recording: str, plant: str, interface: str,
           actuators: bool) -> bool:
    for clause in filter(None, (c.strip() for c in condition.split(';'))):
        key, _, value = (part.strip() for part in clause.partition(':'))
        if key == 'pinned':
            if not (index is not None and topology.local(index).pinned):
                return False
        elif key == 'actuators':
            if not actuators:
                return False
        elif {'recording': recording, 'plant': plant, 'interface': interface}[key] != value:
            return False
    return True


def _recording(recording: str) -> str:
    if recording not in RECORDING_MODES:
        raise ValueError(f'unknown recording {recording!r}; expected one of {", ".join(RECORDING_MODES)}')
    return recording


def endpoints(kind: str, topology: Topology, index: int | None = None, recording: str = 'topics', *,
              plant: str = 'sim', interface: str = 'joint_state', actuators: bool = False) -> list[Endpoint]:
    """Concrete endpoints of one node (``index``: 0-based follower, for followers only; ``recording``:
    :data:`RECORDING_MODES`; ``plant``: :data:`PLANTS`; ``interface``: :data:`COMMAND_INTERFACES`;
    ``actuators``: the plant has measured actuator states)."""
    node_name(kind, index)  # validates
    _recording(recording)
    check_shape(plant, interface)
    out = []
    for d in DECLARATIONS:
        if d.kind != kind or not _holds(d.condition, topology, index, recording, plant, interface, actuators):
            continue
        if d.scope == 'one':
            topics = [d.topic]
        elif d.scope == 'own':
            topics = [d.topic.replace('<i>', str(index + 1))]  # type: ignore[operator]
        elif d.scope == 'neighbours':
            topics = [d.topic.replace('<j>', str(j + 1)) for j in topology.neighbours(index)]  # type: ignore[arg-type]
        else:
            topics = [d.topic.replace('<i>', str(i + 1)) for i in range(topology.n)]
        out.extend(Endpoint(d.direction, t, d.msgtype, d.qos, d.implicit) for t in topics)
    return out


def system_endpoints(topology: Topology, recording: str = 'topics', *, plant: str = 'sim',
                     interface: str = 'joint_state', actuators: bool = False) -> dict[str, list[Endpoint]]:
    """``{node name: endpoints}`` for every node of a run; with an external plant also :data:`HARDWARE`'s (it
    publishes every ``arm_<i>/joint_states`` and takes every command)."""
    shape = {'plant': plant, 'interface': interface, 'actuators': actuators}
    out = {name: endpoints(name, topology, recording=recording, **shape)
           for name in ('recorder', conductor_name(plant), 'leader')}
    for i in range(topology.n):
        out[node_name('follower', i)] = endpoints('follower', topology, i, recording, **shape)
    if plant == 'external':
        command = HARDWARE_COMMANDS if interface == 'float64_multi_array' else 'arm_<i>/command'
        msgtype = MSG_FLOAT64_MULTI_ARRAY if interface == 'float64_multi_array' else MSG_JOINT_STATE
        out[HARDWARE] = [e for i in range(topology.n) for e in (
            Endpoint('pub', f'arm_{i + 1}/joint_states', MSG_JOINT_STATE, 'hardware_in'),
            Endpoint('sub', command.replace('<i>', str(i + 1)), msgtype, 'hardware_out'))]
    return out


IN_PROCESS_EXCLUDED = (TOPIC_NODE_STATUS, DIAGNOSTICS)
"""Topics never delivered in-process (status data for every node and tool, always over DDS)."""


def local_topics(topology: Topology, process: Iterable[str], recording: str = 'topics', *, plant: str = 'sim',
                 interface: str = 'joint_state', actuators: bool = False) -> frozenset[str]:
    """Topics whose every publisher is a node of ``process`` (the node names sharing one process):
    their subscribers in that process take them in-process, without a DDS subscription."""
    nodes = set(process)
    if len(nodes) < 2:
        return frozenset()
    publishers: dict[str, set[str]] = {}
    subscribers: dict[str, set[str]] = {}
    for node, eps in system_endpoints(topology, recording, plant=plant, interface=interface,
                                      actuators=actuators).items():
        for e in eps:
            (publishers if e.direction == 'pub' else subscribers).setdefault(e.topic, set()).add(node)
    return frozenset(t for t, pubs in publishers.items()
                     if t not in IN_PROCESS_EXCLUDED and pubs <= nodes and subscribers.get(t, set()) & nodes)


def expected_matches(topology: Topology, name: str, recording: str = 'topics',
                     process: Iterable[str] = (), *, plant: str = 'sim',
                     interface: str = 'joint_state', actuators: bool = False) -> dict[tuple[str, str], int]:
    """Matched peers each explicit endpoint of node ``name`` needs before the run may start.

    Returns:
        ``{(direction, topic): count}``: for a publisher, the subscriptions on its topic in
        the whole system (implicit ones included); for a subscription, the publishers. The
        status topic is left out (it is latched, so late joiners still get every state).
        Counts are lower bounds: tools may add endpoints of their own. With ``process`` (the
        names of the nodes sharing ``name``'s process), the :func:`local_topics` of that process
        are delivered in-process: their subscriptions there are not DDS endpoints, so they are
        neither expected nor counted.
    """
    system = system_endpoints(topology, recording, plant=plant, interface=interface, actuators=actuators)
    if name not in system or name == HARDWARE:
        raise ValueError(f'no node {name!r} in this run')
    nodes = set(process) | {name}
    local = local_topics(topology, nodes, recording, plant=plant, interface=interface, actuators=actuators)
    subs: dict[str, int] = {}
    pubs: dict[str, int] = {}
    for node, eps in system.items():
        for e in eps:
            if e.direction == 'sub' and e.topic in local and node in nodes:
                continue  # taken in-process
            table = subs if e.direction == 'sub' else pubs
            table[e.topic] = table.get(e.topic, 0) + 1
    out = {}
    for e in system[name]:
        if e.implicit or e.topic == TOPIC_NODE_STATUS or (e.direction == 'sub' and e.topic in local):
            continue
        peers = subs if e.direction == 'pub' else pubs
        out[(e.direction, e.topic)] = peers.get(e.topic, 0)
    return out
