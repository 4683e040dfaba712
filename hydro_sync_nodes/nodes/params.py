"""ROS parameters of the nodes (``--ros-args -p name:=value``): one table for nodes, docs, ``--help`` and tests.

Every parameter is read once at start-up and is read-only afterwards (``ros2 param get`` reads
it, ``ros2 param set`` is refused). The scenario itself reaches every node as the path of a
resolved scenario YAML (``scenario``), so all nodes of a run see the same validated
:class:`~hydro_sync_nodes.engine.scenario.Scenario`. An integer given for a double
(``-p startup_timeout:=2``) is taken as that number; any other type, a missing required
parameter or an unknown name is refused with one line (exit 2).
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from ..core.errors import ConfigError, did_you_mean

__all__ = ['KIND_SUMMARIES', 'PARAMETERS', 'ParamDecl', 'coerce', 'example', 'for_kind', 'help_text',
           'peek_parameter', 'unknown_parameters', 'wants_help']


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


_ALL = ('leader', 'follower', 'plant', 'recorder', 'conductor')

PARAMETERS: tuple[ParamDecl, ...] = (
    ParamDecl((*_ALL, 'hardware_sim'), 'scenario', 'string', '', True,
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
    ParamDecl(_ALL, 'record_socket', 'string', '', False,
              'direct recording: the local socket (unix-abstract:NAME, or a file path) over which every node '
              'hands the recorder the messages it records; empty: the recorder subscribes to the topics (nodes '
              'on other hosts)'),
    ParamDecl(_ALL, 'global_topics', 'string', 'absolute', False,
              'absolute: clock and diagnostics on /clock and /diagnostics, outside any namespace (where '
              'use_sim_time nodes and diagnostic aggregators listen; the plant publishes its clock under the '
              'namespace too, for its own leader); namespaced: both under the namespace only'),
    ParamDecl(_ALL, 'plant', 'string', 'sim', False,
              'sim: the plant node simulates the arms and conducts the run; external: real arms (or any process '
              'that speaks joint_states and the command interface), and the conductor starts, paces and ends the '
              'run (realtime only)'),
    ParamDecl((*_ALL, 'hardware_sim'), 'command_interface', 'string', 'joint_state', False,
              'joint_state: sensor_msgs/JointState effort on arm_<i>/command; float64_multi_array: '
              'std_msgs/Float64MultiArray on arm_<i>/effort_controller/commands (ros2_control forward command '
              'controller; external plant only)'),
    ParamDecl(('follower', 'plant'), 'live_streams', 'bool', False, False,
              'direct recording: publish the topics only the recorder reads (plant_state, plant_internals, '
              'controller_state) on DDS as well, for live tools'),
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
    ParamDecl(('plant', 'conductor'), 'status_file', 'string', '', False,
              'if set, a JSON file rewritten about 4 times a second with progress and counts'),
    ParamDecl(('plant',), 'recorder_window', 'integer', 0, False,
              'lockstep: the plant never gets more than this many steps ahead of the recorder; 0: 2048 with '
              'direct recording (the record socket buffers it), 256 through topics (inside the DDS history of '
              '1000) [steps]'),
    ParamDecl(('plant',), 'max_catchup', 'integer', 5, False,
              'realtime: most steps integrated in one timer tick to catch up with wall time; beyond that '
              'sim time slips [steps]'),
    ParamDecl(('hardware_sim',), 'silence', 'string', '', False,
              'stop the joint_states of some arms for a while, as a failed sensor would: ARM:FROM:TO (s after '
              'the first step; TO inf: for good), several separated by commas, e.g. 2:5.0:7.5'),
    ParamDecl(('hardware_sim',), 'run_for', 'double', 0.0, False,
              'exit after this long [s]; 0: until stopped (Ctrl-C, SIGTERM)'),
    ParamDecl(('hardware_sim',), 'report_file', 'string', '', False,
              'if set, a JSON file rewritten every 0.1 s and at exit: commands received per arm, the last one '
              'and its arrival (steady clock, ns), steps integrated'),
    ParamDecl(('recorder',), 'out', 'string', '', True,
              'bag directory to create (must not exist)'),
    ParamDecl(('recorder',), 'chunk_size', 'integer', 65536, False,
              'uncompressed MCAP chunk size; a crash loses at most the open chunk [B]'),
    ParamDecl(('recorder',), 'compression', 'string', 'zstd', False,
              'MCAP chunk compression: zstd, lz4 or none'),
    ParamDecl(('recorder',), 'flush_period', 'double', 1.0, False,
              'close the open chunk at least this often, so a slow run is on disk too [s]'),
)


KIND_SUMMARIES = {
    'leader': 'publishes the leader reference (leader/reference) of every step',
    'follower': "one follower's controller: reads its joint_states, its neighbours' shared_state and, if "
                'pinned, the reference; publishes its command',
    'plant': "every follower's simulated arm, clock and the viz/arms markers; starts and ends the run",
    'recorder': 'records every contract topic and diagnostics into the rosbag2/MCAP bag of the run',
    'conductor': 'with an external plant: starts the run, publishes its clock in wall time and ends it',
    'hardware_sim': 'three simulated arms on their own, as real arms behind ros2_control would be: joint_states '
                    'in wall time, commands on the chosen interface; no part of a run',
}
"""One line per node kind, for ``--help``."""

_TYPES: dict[str, tuple[type, str]] = {'string': (str, 'a string'), 'integer': (int, 'an integer'),
                                       'double': (float, 'a number (double)'), 'bool': (bool, 'true or false (bool)')}


def coerce(decl: ParamDecl, value: Any) -> Any:
    """``value`` (as rclpy parsed it) as a value of ``decl``'s type: an integer for a double becomes a float.

    Raises:
        ConfigError: another type, in one line naming the parameter and what it got.
    """
    cls, wanted = _TYPES[decl.type]
    if decl.type == 'double' and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, cls) and (cls is bool or not isinstance(value, bool)):
        return value
    got = {bool: 'boolean', int: 'integer', float: 'double', str: 'string'}.get(type(value), type(value).__name__)
    raise ConfigError(f'parameter {decl.name} must be {wanted}, got {got} {value!r}; '
                      f'e.g. -p {decl.name}:={example(decl)}')


def example(decl: ParamDecl) -> str:
    """A value to show in messages and ``--help`` (the default, or a placeholder for a required one)."""
    if decl.required:
        return {'scenario': 'CONFIG.yaml', 'follower': '1', 'out': 'runs/bag'}.get(decl.name, 'VALUE')
    return str(decl.default).lower() if isinstance(decl.default, bool) else str(decl.default or "''")


def wants_help(argv: list[str] | None) -> bool:
    """``-h``/``--help`` among the arguments before ``--ros-args``."""
    args = list(argv or [])[1:]
    if '--ros-args' in args:
        args = args[:args.index('--ros-args')]
    return '-h' in args or '--help' in args


def help_text(kinds: list[str], prog: str) -> str:
    """``--help`` of a node executable: usage and the parameters of ``kinds`` from :data:`PARAMETERS`."""
    composed = len(kinds) > 1
    names = 'NODE... ' if composed else ''
    required = [p for p in PARAMETERS if p.required and any(k in p.kinds for k in kinds)
                and not (composed and p.name == 'follower')]
    need = ' '.join(f'-p {p.name}:={example(p)}' for p in required)
    lines = [f'usage: {prog} {names}--ros-args {need} [-p NAME:=VALUE ...] [-r __ns:=/NAMESPACE]', '']
    if composed:
        lines += ['Runs several nodes of a run in one process; NODE is leader, plant, recorder, conductor or '
                  'follower_<i>.', '']
    elif kinds[0] == 'hardware_sim':
        lines += [f'hydro_sync_nodes hardware_sim: {KIND_SUMMARIES[kinds[0]]}.', '']
    else:
        lines += [f'The {kinds[0]} node of a hydro_sync_nodes run: {KIND_SUMMARIES[kinds[0]]}.', '']
    lines += ['Parameters (read-only; `ros2 param list` and `get` see them):']
    shown = [p for p in PARAMETERS if any(k in p.kinds for k in kinds) and not (composed and p.name == 'follower')]
    width = max(len(p.name) for p in shown)
    for p in shown:
        default = 'required' if p.required else (str(p.default).lower() if isinstance(p.default, bool)
                                                 else repr(p.default))
        lines.append(f'  {p.name:<{width}}  {p.type:<7}  {default:<10}  {p.description}')
    if kinds == ['hardware_sim']:
        lines += ['', 'Beside it, `hydrosync run CONFIG --plant external --mode realtime` runs the leader and the '
                  'followers against its arms (docs/hardware.md).']
    else:
        lines += ['', 'Every node of a run needs the same scenario file and mode; `hydrosync run` and '
                  '`ros2 launch hydro_sync_nodes hydro_sync.launch.py` start them all.']
    return '\n'.join(lines)


def for_kind(kind: str) -> list[ParamDecl]:
    """Parameters a node of ``kind`` declares."""
    return [p for p in PARAMETERS if kind in p.kinds]


def unknown_parameters(names: Iterable[str]) -> list[str]:
    """The ``names`` no node declares, sorted, each with the nearest declared name when one is close.

    Example:
        >>> unknown_parameters(['scenario', 'startup_timout'])
        ["startup_timout (did you mean 'startup_timeout'?)"]
    """
    known = {p.name for p in PARAMETERS}
    return [f'{n}{did_you_mean(n, known)}' for n in sorted(set(names) - known)]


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
