"""The node set of a run: which nodes, grouped into which processes, each with its command line.

One description for both ways of starting a run, so they cannot drift:
:func:`~hydro_sync_nodes.nodes.system.run_system` (``hydrosync run``) starts
``python -m <module> ...`` of each :class:`ProcessSpec`, and ``launch/hydro_sync.launch.py``
(``ros2 launch hydro_sync_nodes hydro_sync.launch.py``) starts a ``launch_ros`` ``Node`` of its
console script with the same arguments and ROS arguments. :func:`prepare_run` writes the files
every node reads (the resolved scenario, the Fast DDS profile) beside the bag.

The nodes are those of :func:`~hydro_sync_nodes.nodes.graph_spec.node_names` (recorder, plant,
leader, one follower each); the layouts (:data:`LAYOUTS`) put some of them in one process, the
recorder always apart. A namespace (``-r __ns:=/cell_a``) moves every node and topic of the run.
No ROS import here: the launch file loads this module before ``launch_ros`` starts anything.
"""
from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..contract import normalize_namespace, parse_remap
from .graph_spec import check_shape

if TYPE_CHECKING:
    from ..engine.scenario import Scenario

__all__ = ['FASTDDS_PROFILES', 'LAYOUTS', 'RECORDINGS', 'ProcessSpec', 'RunFiles', 'node_environment', 'node_set',
           'prepare_run', 'process_groups', 'process_name', 'record_socket']

PACKAGE = 'hydro_sync_nodes'

LAYOUTS = ('per_node', 'followers', 'control')
"""Process layouts of a run: a process per node; every follower in one process; plant, leader and
followers in one process. The recorder always has a process of its own, so that the bag
survives a crash of any other process."""


RECORDINGS = ('direct', 'topics')
"""How the recorder gets the recorded topics (:data:`~hydro_sync_nodes.nodes.graph_spec.RECORDING_MODES`):
over a local socket from each node (the nodes share a machine), or by subscribing to them."""


def process_groups(n_followers: int, layout: str = 'per_node', followers_per_process: int = 1,
                   plant: str = 'sim') -> list[list[str]]:
    """The node names of each process of a run (``followers_per_process`` groups the followers of
    ``per_node``, K consecutive ones to a process; ``plant='external'``: the conductor in the plant's place)."""
    if layout not in LAYOUTS:
        raise ValueError(f'unknown layout {layout!r}; expected one of {", ".join(LAYOUTS)}')
    per = int(followers_per_process)
    if per < 1:
        raise ValueError(f'followers_per_process must be >= 1, got {followers_per_process}')
    followers = [f'follower_{i + 1}' for i in range(n_followers)]
    head = 'plant' if plant == 'sim' else 'conductor'
    if layout == 'control':
        if per != 1:
            raise ValueError('followers_per_process applies to the per_node layout only')
        return [['recorder'], [head, 'leader', *followers]]
    if layout == 'followers':
        per = max(n_followers, 1)
    return [['recorder'], [head], ['leader']] + [followers[a:a + per] for a in range(0, n_followers, per)]


def process_name(names: Sequence[str]) -> str:
    """Name of the process of ``names`` (log file, exit codes, launch prefix): the node's own name;
    ``followers_<a>-<b>`` for consecutive followers; ``control`` for the plant with others."""
    if len(names) == 1:
        return names[0]
    if 'plant' in names or 'conductor' in names:
        return 'control'
    numbers = [int(n.split('_')[1]) for n in names if n.startswith('follower_')]
    if len(numbers) == len(names) and numbers == list(range(numbers[0], numbers[0] + len(numbers))):
        return f'followers_{numbers[0]}-{numbers[-1]}'
    return 'group_' + '_'.join(n.replace('follower_', 'f') for n in names)


def _text(value: Any) -> str:
    return ('true' if value else 'false') if isinstance(value, bool) else str(value)


@dataclass(frozen=True)
class ProcessSpec:
    """One process of a run.

    Attributes:
        name: process name (:func:`process_name`): log file and exit code key.
        nodes: the node names it runs.
        kind: ``leader``, ``plant``, ``recorder``, ``follower`` or ``composed`` (several nodes).
        parameters: the ``-p`` parameters, in command-line order (every node of the process gets them).
        namespace: ``''`` or the ROS namespace of every node (``-r __ns:=...``).
        remaps: topic remappings ``(from, to)`` of every node (``-r from:=to``).
    """

    name: str
    nodes: tuple[str, ...]
    kind: str
    parameters: Mapping[str, Any] = field(default_factory=dict)
    namespace: str = ''
    remaps: tuple[tuple[str, str], ...] = ()

    @property
    def module(self) -> str:
        """The Python module of the process (``python -m``)."""
        return f'{PACKAGE}.nodes.{self.kind}'

    @property
    def executable(self) -> str:
        """The console script of the process (``lib/hydro_sync_nodes/`` in a colcon install)."""
        return f'hydrosync_{self.kind}'

    @property
    def arguments(self) -> list[str]:
        """Arguments before ``--ros-args``: the node names of a shared process."""
        return list(self.nodes) if self.kind == 'composed' else []

    @property
    def ros_arguments(self) -> list[str]:
        """Arguments after ``--ros-args``: the namespace remapping, the topic remappings, then ``-p name:=value`` of
        each parameter."""
        out = ['-r', f'__ns:={self.namespace}'] if self.namespace else []
        for source, target in self.remaps:
            out += ['-r', f'{source}:={target}']
        for key, value in self.parameters.items():
            out += ['-p', f'{key}:={_text(value)}']
        return out

    def argv(self, python: str) -> list[str]:
        """Command line that runs the process with ``python``."""
        return [python, '-m', self.module, *self.arguments, '--ros-args', *self.ros_arguments]


@dataclass(frozen=True)
class RunFiles:
    """Files of a run beside its bag ``out``: ``<out>.run/{config.yaml, status.json, fastdds.xml}``."""

    out: Path
    run_dir: Path
    config: Path
    status_file: Path
    profiles: Path


FASTDDS_PROFILES = """<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS settings of a hydro_sync_nodes run (written by hydro_sync_nodes.nodes.node_set.prepare_run). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="hydro_sync_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <!-- announce every 0.1 s for 3 s: participants started a moment apart find each
                 other at once instead of at the next 3 s lease announcement -->
            <initialAnnouncements>
              <count>30</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="hydro_sync_writer" is_default_profile="true">
      <times>
        <!-- a reliable sample lost on the way is repaired after at most one heartbeat:
             0.1 s instead of the default 3 s (the last messages of a run included) -->
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""
"""Fast DDS XML profile of a run: faster initial discovery and a 0.1 s heartbeat (see the comments)."""


def prepare_run(scenario: Scenario, out: Path | str) -> RunFiles:
    """Create ``<out>.run/`` with the resolved scenario and the Fast DDS profile of the run.

    Raises:
        FileExistsError: ``out`` exists already (the recorder never overwrites a bag).
    """
    out = Path(out).absolute()
    if out.exists():
        raise FileExistsError(f'{out} exists already')
    run_dir = out.parent / f'{out.name}.run'
    run_dir.mkdir(parents=True, exist_ok=True)
    files = RunFiles(out, run_dir, run_dir / 'config.yaml', run_dir / 'status.json', run_dir / 'fastdds.xml')
    files.config.write_text(scenario.resolved_yaml())
    files.status_file.unlink(missing_ok=True)
    files.profiles.write_text(FASTDDS_PROFILES)
    return files


def record_socket(files: RunFiles) -> str:
    """The abstract socket name of a run's direct recording: unique per bag path (a bag is never reused)."""
    return 'unix-abstract:hydrosync-' + hashlib.sha256(str(files.out).encode()).hexdigest()[:24]


def node_environment(files: RunFiles, base: Mapping[str, str]) -> dict[str, str]:
    """Variables a launch adds to the shell's environment ``base``: the run's Fast DDS profile (unless
    ``base`` names a profile file already) and unbuffered output. ``hydrosync run`` sets these and the
    domain and discovery range itself (:func:`~hydro_sync_nodes.nodes.system.ros_env`)."""
    env = {'PYTHONUNBUFFERED': '1'}
    if not any(base.get(v) for v in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(files.profiles)
    return env


def node_set(
    n_followers: int,
    files: RunFiles,
    *,
    mode: str = 'lockstep',
    namespace: str = '',
    layout: str = 'per_node',
    followers_per_process: int = 1,
    startup_timeout: float = 60.0,
    stall_timeout: float = 10.0,
    compression: str = 'zstd',
    recording: str = 'direct',
    live_streams: bool = False,
    node_params: Mapping[str, Mapping[str, Any]] | None = None,
    remaps: Sequence[str] = (),
    global_topics: str = 'absolute',
    plant: str = 'sim',
    command_interface: str = 'joint_state',
) -> list[ProcessSpec]:
    """The processes of a run, in start order (recorder first).

    Every node gets ``scenario`` (``files.config``), ``mode`` and the two timeouts, and with
    ``recording='direct'`` the run's :func:`record_socket` (``'topics'``: the recorder subscribes,
    for nodes on several hosts; ``live_streams``: the plant and followers publish the topics only the
    recorder reads on DDS too); the recorder
    ``out`` and ``compression``, the plant ``status_file``, a follower alone in its process its
    number; ``node_params`` adds parameters per node kind (``{'plant': {'max_catchup': 3}}``);
    ``remaps`` (``FROM:=TO`` each, :func:`~hydro_sync_nodes.contract.parse_remap`) reach every node;
    ``global_topics='namespaced'`` keeps ``clock`` and ``diagnostics`` under the namespace (default: on
    ``/clock`` and ``/diagnostics``, :data:`~hydro_sync_nodes.nodes.graph_spec.GLOBAL_TOPICS`);
    ``plant='external'`` runs against real arms (the conductor instead of the plant, realtime only) and
    ``command_interface`` chooses how the followers command them
    (:data:`~hydro_sync_nodes.nodes.graph_spec.COMMAND_INTERFACES`).

    Raises:
        ValueError: an unknown layout, plant or command interface, an external plant in lockstep mode, a
            bad namespace or remap, or parameters of one process's node kinds that disagree (``-p``
            reaches every node of a process).
    """
    check_shape(plant, command_interface, mode)
    ns = normalize_namespace(namespace)
    pairs = tuple(parse_remap(text) for text in remaps)
    if recording not in RECORDINGS:
        raise ValueError(f'unknown recording {recording!r}; expected one of {", ".join(RECORDINGS)}')
    common: dict[str, Any] = {'scenario': str(files.config), 'mode': mode,
                              'startup_timeout': float(startup_timeout), 'stall_timeout': float(stall_timeout)}
    if global_topics not in ('absolute', 'namespaced'):
        raise ValueError(f'unknown global_topics {global_topics!r}; expected absolute or namespaced')
    if global_topics != 'absolute':
        common['global_topics'] = global_topics
    if plant != 'sim':
        common['plant'] = plant
    if command_interface != 'joint_state':
        common['command_interface'] = command_interface
    if recording == 'direct':
        common['record_socket'] = record_socket(files)
    own: dict[str, dict[str, Any]] = {'recorder': {'out': str(files.out), 'compression': compression},
                                      'plant': {'status_file': str(files.status_file)},
                                      'conductor': {'status_file': str(files.status_file)}}
    if live_streams:
        for kind in ('plant', 'follower'):
            own.setdefault(kind, {})['live_streams'] = True
    extra = node_params or {}
    out = []
    for names in process_groups(n_followers, layout, followers_per_process, plant):
        kinds = list(dict.fromkeys(name.split('_')[0] for name in names))
        merged = dict(common)
        if len(names) == 1 and kinds == ['follower']:
            merged['follower'] = int(names[0].split('_')[1])
        for kind in kinds:
            for key, value in {**own.get(kind, {}), **extra.get(kind, {})}.items():
                if key in merged and merged[key] != value and key not in common:
                    raise ValueError(f'parameter {key} differs between the nodes of process {process_name(names)}')
                merged[key] = value
        kind = kinds[0] if len(names) == 1 else 'composed'
        out.append(ProcessSpec(process_name(names), tuple(names), kind, merged, ns, pairs))
    return out
