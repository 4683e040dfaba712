"""The topic contract shared by the offline engine, the nodes, the recorder and the scorer.

Plain data only (no ROS or rosbags import), so every layer can use it. Follower numbers in
topic and joint names are 1-based (``/arm_1`` is follower index 0). Documented for users in
``interfaces_doc/topics.md``; a test keeps the two in step.
"""
from __future__ import annotations

__all__ = [
    'CONTRACT_VERSION',
    'METADATA_NAME',
    'MSG_JOINT_STATE',
    'MSG_JOINT_TRAJECTORY',
    'TOPIC_REFERENCE',
    'arm_topic',
    'follower_topics',
    'parse_arm_topic',
    'run_topics',
]

CONTRACT_VERSION = '1'
METADATA_NAME = 'hydro_sync'
"""Name of the MCAP metadata record holding the resolved config (YAML) and package versions."""

MSG_JOINT_STATE = 'sensor_msgs/msg/JointState'
MSG_JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'
MSG_CLOCK = 'rosgraph_msgs/msg/Clock'

TOPIC_REFERENCE = '/leader/reference'
TOPIC_CLOCK = '/clock'

# leaf name -> (message type, one-line meaning). Field use is documented in interfaces_doc/topics.md.
FOLLOWER_LEAVES: dict[str, tuple[str, str]] = {
    'joint_states': (MSG_JOINT_STATE, 'measured joint positions/velocities the follower controller sees'),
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


def follower_topics(index: int) -> dict[str, str]:
    """``{topic: message type}`` of one follower."""
    return {arm_topic(index, leaf): msgtype for leaf, (msgtype, _) in FOLLOWER_LEAVES.items()}


def run_topics(n_followers: int) -> dict[str, str]:
    """``{topic: message type}`` of every topic a run records, in a stable order."""
    topics = {TOPIC_REFERENCE: MSG_JOINT_TRAJECTORY}
    for i in range(n_followers):
        topics.update(follower_topics(i))
    return topics


def joint_name(index: int, joint: str) -> str:
    """Name of a follower joint in messages, e.g. ``arm_1/cylinder``."""
    return f'arm_{index + 1}/{joint}'


def leader_joint_name(joint: str) -> str:
    return f'leader/{joint}'


def seconds_to_ns(t: float) -> int:
    """The one conversion from core float seconds to boundary int nanoseconds (rounded)."""
    return int(round(t * 1e9))


def ns_to_seconds(ns: int) -> float:
    """The one conversion from boundary int nanoseconds to core float seconds."""
    return ns / 1e9
