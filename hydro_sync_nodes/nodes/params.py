"""ROS parameters of the nodes (``--ros-args -p name:=value``): one table for nodes, docs and tests.

Every parameter is read once at start-up and is read-only afterwards. The scenario itself
reaches every node as the path of a resolved scenario YAML (``scenario``), so all nodes of a
run see the same validated :class:`~hydro_sync_nodes.engine.scenario.Scenario`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ['PARAMETERS', 'ParamDecl', 'for_kind', 'peek_parameter']


@dataclass(frozen=True)
class ParamDecl:
    """One parameter.

    Attributes:
        kinds: node kinds that declare it.
        name: parameter name.
        type: ``'string'``, ``'integer'``, ``'double'`` or ``'bool'``.
        default: default value (``''`` / ``0`` for required ones, see ``required``).
        required: the node refuses to start without it.
        description: one line, with the unit.
    """

    kinds: tuple[str, ...]
    name: str
    type: str
    default: Any
    required: bool
    description: str


_ALL = ('leader', 'follower', 'plant', 'recorder')

PARAMETERS: tuple[ParamDecl, ...] = (
    ParamDecl(_ALL, 'scenario', 'string', '', True,
              'path of the resolved scenario YAML of the run (every node loads the same file)'),
    ParamDecl(_ALL, 'mode', 'string', 'lockstep', False,
              'clock mode: lockstep (deterministic, as fast as possible) or realtime (plant on a wall-clock timer)'),
    ParamDecl(_ALL, 'startup_timeout', 'double', 60.0, False,
              'wall time to wait for every endpoint of the node to be matched [s]'),
    ParamDecl(_ALL, 'stall_timeout', 'double', 10.0, False,
              'wall time without progress after which the plant fails the run; the other nodes give up '
              'after twice this [s]'),
    ParamDecl(_ALL, 'use_sim_time', 'bool', False, False,
              'rclpy standard; off by default: no node reads the ROS clock (steps go by message stamps, the '
              'leader subscribes /clock itself), and on it adds a /clock subscription to the node'),
    ParamDecl(('follower',), 'follower', 'integer', 0, True,
              '1-based number of the follower this node controls (topics /arm_<follower>/...)'),
    ParamDecl(('follower',), 'wait_budget', 'double', 0.5, False,
              'realtime: how long to wait for a missing reference or neighbour state after joint_states '
              'before computing with the freshest data [control periods]'),
    ParamDecl(('follower',), 'leader_timeout', 'double', 1.0, False,
              'once the leader is lost (liveliness), hold its last reference this long, then command the '
              'safe state: valve centred, u = 0 [s]'),
    ParamDecl(('leader',), 'lookahead_steps', 'integer', 1, False,
              'publish the reference of step k + lookahead_steps as soon as /clock reaches t_k [steps]'),
    ParamDecl(('plant',), 'status_file', 'string', '', False,
              'if set, a JSON file rewritten about 4 times a second with progress and counts'),
    ParamDecl(('plant',), 'recorder_window', 'integer', 256, False,
              'lockstep: the plant never gets more than this many steps ahead of the recorder [steps]'),
    ParamDecl(('plant',), 'max_catchup', 'integer', 5, False,
              'realtime: most steps integrated in one timer tick to catch up with wall time; beyond that '
              'sim time slips [steps]'),
    ParamDecl(('recorder',), 'out', 'string', '', True,
              'bag directory to create (must not exist)'),
    ParamDecl(('recorder',), 'chunk_size', 'integer', 65536, False,
              'uncompressed MCAP chunk size; a crash loses at most the open chunk [B]'),
    ParamDecl(('recorder',), 'compression', 'string', 'zstd', False,
              'MCAP chunk compression: zstd, lz4 or none'),
    ParamDecl(('recorder',), 'flush_period', 'double', 1.0, False,
              'close the open chunk at least this often, so a slow run is on disk too [s]'),
)


def for_kind(kind: str) -> list[ParamDecl]:
    """Parameters a node of ``kind`` declares."""
    return [p for p in PARAMETERS if kind in p.kinds]


def peek_parameter(args: list[str] | None, name: str) -> str | None:
    """Value of ``-p name:=value`` (or ``--param``) in command-line ``args`` inside ``--ros-args``.

    Used only to choose a follower's node name before rclpy parses the arguments.
    """
    if not args:
        return None
    inside = False
    found = None
    it = iter(args)
    for arg in it:
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and arg in ('-p', '--param'):
            value = next(it, '')
            key, sep, rest = value.partition(':=')
            if sep and key == name:
                found = rest
    return found
