"""The topic contract shared by the offline engine, the nodes, the recorder and the scorer.

Plain data only (no ROS or rosbags import), so every layer can use it. Follower numbers in
topic and joint names are 1-based (``/arm_1`` is follower index 0). Documented for users in
``interfaces_doc/topics.md``; a test keeps the two in step.

Names here are the topics of a run without a namespace, as a bag of ``hydrosync sim`` holds
them (``/arm_1/command``). The nodes use them relative (:func:`relative`: ``arm_1/command``), so
a namespace (``-r __ns:=/cell_a``, ``hydrosync run --namespace``) moves every topic
(``/cell_a/arm_1/command``); a bag records the resolved names and the readers strip one common
namespace again (:func:`split_topic`).
"""
from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = [
    'ACTUATOR_LEAF',
    'CONTRACT_VERSION',
    'LEADER_ESTIMATE',
    'METADATA_NAME',
    'MSG_DIAGNOSTIC_ARRAY',
    'MSG_JOINT_STATE',
    'MSG_JOINT_TRAJECTORY',
    'MSG_MARKER_ARRAY',
    'MEASURED_LEAVES',
    'SIMULATED_LEAVES',
    'TOPIC_DIAGNOSTICS',
    'TOPIC_REFERENCE',
    'TOPIC_VIZ',
    'arm_topic',
    'bag_namespace',
    'follower_topics',
    'leader_estimate_name',
    'namespaced',
    'normalize_namespace',
    'parse_arm_topic',
    'parse_remap',
    'relative',
    'run_topics',
    'split_topic',
    'step_topics',
]

CONTRACT_VERSION = '4'
"""Version of the bag contract: 2 added ``/viz/arms`` and topics under a run's namespace; 3 added the
follower's leader estimate to ``shared_state`` (:func:`leader_estimate_name`) in runs with leader estimators;
4 moved the measured actuator states (chamber pressures) out of ``joint_states``, which now holds the joints
only, to ``actuator_states`` (:data:`ACTUATOR_LEAF`). Bags of earlier versions still read."""
METADATA_NAME = 'hydro_sync'
"""Name of the MCAP metadata record holding the resolved config (YAML) and package versions."""

MSG_JOINT_STATE = 'sensor_msgs/msg/JointState'
MSG_JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
MSG_CLOCK = 'rosgraph_msgs/msg/Clock'
MSG_MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'
MSG_DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'

TOPIC_REFERENCE = '/leader/reference'
TOPIC_CLOCK = '/clock'
TOPIC_VIZ = '/viz/arms'
"""Markers drawing every arm (about 30 Hz, :mod:`hydro_sync_nodes.engine.viz`); in offline and distributed bags."""
TOPIC_DIAGNOSTICS = '/diagnostics'
"""Node health (``diagnostic_msgs``), wall-clock status data: published and recorded by the distributed system
only, so it is not part of :func:`run_topics`."""

# leaf name -> (message type, one-line meaning). Field use is documented in interfaces_doc/topics.md.
FOLLOWER_LEAVES: dict[str, tuple[str, str]] = {
    'joint_states': (MSG_JOINT_STATE, 'measured joint positions/velocities the follower controller sees (joints only)'),
    'actuator_states': (MSG_JOINT_STATE, 'measured actuator states beside the joints (chamber pressures), '
                                         'name[k] -> position[k]; only where the plant has them'),
    'shared_state': (MSG_JOINT_TRAJECTORY, 'state a follower shares with its graph neighbours'),
    'command': (MSG_JOINT_STATE, 'controller output u in effort, stamped with the state it was computed from'),
    'controller_state': (MSG_JOINT_STATE, 'named controller diagnostics (name[k] -> position[k])'),
    'plant_state': (MSG_JOINT_STATE, 'true plant positions/velocities and the applied input in effort'),
    'plant_internals': (MSG_JOINT_STATE, 'named plant internals: disturbance and actuator states'),
}


def arm_topic(index: int, leaf: str) -> str:
    """Topic of follower ``index`` (0-based), e.g. ``arm_topic(0, 'command') == '/arm_1/command'``."""
    if leaf not in FOLLOWER_LEAVES:
        raise KeyError(f'unknown follower topic leaf {leaf!r}')
    return f'/arm_{index + 1}/{leaf}'


def parse_arm_topic(topic: str) -> tuple[int, str] | None:
    """``(index, leaf)`` of a topic ``/arm_<index + 1>/<leaf>`` (0-based index), else ``None``.

    The inverse of :func:`arm_topic`: ``parse_arm_topic('/arm_1/command') == (0, 'command')``.
    Any leaf without ``/`` is returned, so callers check it against ``FOLLOWER_LEAVES``.
    """
    if not topic.startswith('/arm_'):
        return None
    number, slash, leaf = topic[len('/arm_'):].partition('/')
    if not slash or not number.isdecimal() or not leaf or '/' in leaf:
        return None
    return int(number) - 1, leaf


ACTUATOR_LEAF = 'actuator_states'
"""The follower leaf of the measured actuator states: in runs whose plant has some (``Plant.extra_names``), else absent."""


def follower_topics(index: int, actuators: bool = False) -> dict[str, str]:
    """``{topic: message type}`` of one follower (``actuators``: its plant has actuator states to measure)."""
    return {arm_topic(index, leaf): msgtype for leaf, (msgtype, _) in FOLLOWER_LEAVES.items()
            if actuators or leaf != ACTUATOR_LEAF}


def step_topics(n_followers: int, actuators: bool = False) -> dict[str, str]:
    """``{topic: message type}`` of the topics with one message per control step, in a stable order."""
    topics = {TOPIC_REFERENCE: MSG_JOINT_TRAJECTORY}
    for i in range(n_followers):
        topics.update(follower_topics(i, actuators))
    return topics


MEASURED_LEAVES = ('joint_states', ACTUATOR_LEAF)
"""Follower-topic leaves of the plant's sensors: from the plant node one message per step; from an external plant
the hardware's own messages, at its rate and stamped by its clock."""

SIMULATED_LEAVES = ('plant_state', 'plant_internals')
"""Follower-topic leaves only a simulated plant publishes (with ``/viz/arms``): a run against an external plant
(real arms) records none of them."""


def run_topics(n_followers: int, plant: str = 'sim', actuators: bool = False) -> dict[str, str]:
    """``{topic: message type}`` of every topic a run records (offline and distributed), in a stable order:
    the step topics, then the markers; ``plant='external'``: without :data:`SIMULATED_LEAVES` and the markers
    (``actuators``: the plant has actuator states, so ``actuator_states`` is recorded too)."""
    if plant == 'external':
        return {t: m for t, m in step_topics(n_followers, actuators).items()
                if t.rsplit('/', 1)[-1] not in SIMULATED_LEAVES}
    return {**step_topics(n_followers, actuators), TOPIC_VIZ: MSG_MARKER_ARRAY}


_NAME_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def normalize_namespace(namespace: str | None) -> str:
    """``''`` (none) or an absolute ROS namespace without trailing slash (``'cell_a'`` -> ``'/cell_a'``).

    Raises:
        ValueError: not a valid ROS namespace (tokens of letters, digits and ``_``, not starting with a digit).
    """
    text = (namespace or '').strip()
    if text in ('', '/'):
        return ''
    tokens = text.strip('/').split('/')
    if text.endswith('/') or '//' in text or not all(_NAME_TOKEN.fullmatch(t) for t in tokens):
        raise ValueError(f'namespace {namespace!r} is not a valid ROS namespace (tokens of letters, digits and '
                         "'_' separated by '/', none starting with a digit), e.g. /cell_a")
    return '/' + '/'.join(tokens)


_TOPIC_NAME = re.compile(r'(/|~/)?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')


def parse_remap(text: str) -> tuple[str, str]:
    """``(from, to)`` of a topic remapping ``FROM:=TO`` (ROS names, relative or absolute), as every node of a run
    gets it (``-r FROM:=TO``). A relative name resolves in the run's namespace; the bag records the contract names
    whatever the wire names are.

    Raises:
        ValueError: not ``FROM:=TO`` of two valid topic names, or a special one (``__ns``, ``__node``: the
            namespace is ``--namespace``, the node names are the run's).
    """
    source, sep, target = text.partition(':=')
    if not sep:
        raise ValueError(f'remap {text!r} is not FROM:=TO, e.g. leader/reference:=/cell/reference')
    for name in (source, target):
        if name.startswith('__'):
            raise ValueError(f'remap {text!r}: {name.split(":")[0]} is not a topic (the namespace is set by '
                             '--namespace, the node names are those of the run)')
        if not _TOPIC_NAME.fullmatch(name):
            raise ValueError(f'remap {text!r}: {name!r} is not a valid ROS topic name (tokens of letters, digits and '
                             "'_' separated by '/', none starting with a digit)")
    return source, target


def relative(topic: str) -> str:
    """The relative ROS name of a contract topic, resolved in the node's namespace: ``'/arm_1/command'`` ->
    ``'arm_1/command'``."""
    return topic.lstrip('/')


def namespaced(topic: str, namespace: str) -> str:
    """``topic`` (absolute, e.g. ``/arm_1/command``) under ``namespace`` (``''`` or ``/cell_a``)."""
    return normalize_namespace(namespace) + topic


def split_topic(topic: str) -> tuple[str, str] | None:
    """``(namespace, contract topic)`` of a recorded topic name, ``None`` outside the contract.

    ``split_topic('/cell_a/arm_1/command') == ('/cell_a', '/arm_1/command')``; the namespace of a
    run without one is ``''``. Contract topics: the step topics of any follower and the markers.
    """
    for fixed in (TOPIC_REFERENCE, TOPIC_VIZ):
        if topic.endswith(fixed):
            head = topic[:-len(fixed)]
            return (head, fixed) if head == '' or head.startswith('/') else None
    at = topic.rfind('/arm_')
    while at >= 0:
        parsed = parse_arm_topic(topic[at:])
        if parsed is not None and parsed[1] in FOLLOWER_LEAVES:
            return topic[:at], topic[at:]
        at = topic.rfind('/arm_', 0, at)
    return None


def bag_namespace(topics: Iterable[str]) -> str:
    """The one namespace of the contract topics among ``topics`` (``''`` if none has one, or no contract topic).

    Raises:
        ValueError: the contract topics sit under several namespaces (several runs in one bag).
    """
    spaces = sorted({parts[0] for t in topics if (parts := split_topic(t)) is not None})
    if len(spaces) > 1:
        shown = ', '.join(s or '/' for s in spaces)
        raise ValueError(f'holds the contract topics of several namespaces ({shown}); one run is read at a time')
    return spaces[0] if spaces else ''


def joint_name(index: int, joint: str) -> str:
    """Name of a follower joint in messages, e.g. ``arm_1/cylinder``."""
    return f'arm_{index + 1}/{joint}'


LEADER_ESTIMATE = 'leader_estimate'


def leader_estimate_name(index: int, joint: str) -> str:
    """Name of follower ``index``'s leader estimate of one joint in ``shared_state``, e.g.
    ``arm_1/leader_estimate/cylinder`` (after the follower's own joints)."""
    return f'arm_{index + 1}/{LEADER_ESTIMATE}/{joint}'


def leader_joint_name(joint: str) -> str:
    return f'leader/{joint}'


def seconds_to_ns(t: float) -> int:
    """The one conversion from core float seconds to boundary int nanoseconds (rounded)."""
    return int(round(t * 1e9))


def ns_to_seconds(ns: int) -> float:
    """The one conversion from boundary int nanoseconds to core float seconds."""
    return ns / 1e9
