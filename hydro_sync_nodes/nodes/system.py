"""Start, watch and stop the processes of one distributed run (what ``hydrosync run`` calls).

One run is: a recorder, a plant, a leader and one follower process per follower, each
``python -m hydro_sync_nodes.nodes.<kind> --ros-args -p scenario:=... -p mode:=...``, on one
``ROS_DOMAIN_ID`` with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; the processes and their
arguments are :func:`~hydro_sync_nodes.nodes.node_set.node_set`'s, which the launch file uses too. The scenario reaches
every node as the resolved YAML written to ``<out>.run/config.yaml``; each node's output goes
to ``<out>.run/<node>.log``, the plant's progress to ``<out>.run/status.json``, and the Fast
DDS profile of the run (:data:`FASTDDS_PROFILES`) to ``<out>.run/fastdds.xml``.

The nodes run the protocol themselves (start-up handshake, steps, end; see
:mod:`hydro_sync_nodes.nodes.base`); this module only supervises: it waits for the recorder to
close the bag, lets the others exit on their own, and stops stragglers with SIGINT, then
SIGTERM, then SIGKILL of their process groups. Every wait has a wall-clock bound, and every
child gets SIGTERM if this process dies (``PR_SET_PDEATHSIG``).
"""
from __future__ import annotations

import ctypes
import json
import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..engine.scenario import Scenario
from ..signals import exit_code
from .node_set import FASTDDS_PROFILES, LAYOUTS, node_set, prepare_run, process_groups, process_name

__all__ = [
    'FASTDDS_PROFILES',
    'LAYOUTS',
    'NodeProcess',
    'ProcessGroup',
    'RunResult',
    'clean_stale_shm',
    'free_domain_id',
    'node_command',
    'process_groups',
    'process_name',
    'ros_env',
    'run_system',
]

_PACKAGE_ROOT = Path(__file__).resolve().parents[2]
_PR_SET_PDEATHSIG = 1
DOMAIN_RANGE = (1, 101)
STOP_GRACE = 5.0  # after the recorder closed the bag, time the others get to exit by themselves [s]
SIGINT_WAIT = 5.0
SIGTERM_WAIT = 3.0
SIGKILL_WAIT = 2.0


def _die_with_parent() -> None:  # runs in the child between fork and exec
    try:
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(('0.0.0.0', port))
        except OSError:
            return False
    return True


def _stale_shm_ports(domain: int, shm: Path = Path('/dev/shm')) -> bool:
    """True if ``shm`` holds Fast DDS shared-memory port segments of ``domain`` (left by killed processes)."""
    low = 7400 + 250 * domain
    try:
        names = [p.name for p in shm.iterdir() if p.name.startswith('fastrtps_port')]
    except OSError:
        return False
    for name in names:
        digits = name[len('fastrtps_port'):].split('_')[0]
        if digits.isdigit() and low <= int(digits) < low + 250:
            return True
    return False


def clean_stale_shm(shm: Path = Path('/dev/shm')) -> int:
    """Remove Fast DDS shared-memory files whose owner is gone (what ``fastdds shm clean`` does).

    A live segment ``fastrtps_<name>`` is flock-ed through ``fastrtps_<name>_el`` by its owner;
    a segment whose lock can be taken, or a port segment without lock file, was left by a
    process killed with SIGKILL. Call it when no Fast DDS process is starting (a segment is
    created a moment before its lock is taken). Returns the number of files removed.
    """
    import fcntl

    try:
        names = {p.name for p in shm.iterdir()}
    except OSError:
        return 0
    removed = 0
    for name in sorted(names):
        if not name.startswith('fastrtps_') or name.endswith('_el'):
            continue
        lock = shm / f'{name}_el'
        related = [shm / name, lock, shm / f'sem.{name}_mutex']
        fd = None
        try:
            if lock.name in names:
                fd = os.open(lock, os.O_RDWR)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError:
                    continue  # held: a live process owns it
            elif not name.startswith('fastrtps_port'):
                continue
            for path in related:
                try:
                    path.unlink()
                    removed += 1
                except FileNotFoundError:
                    pass
        except OSError:
            continue
        finally:
            if fd is not None:
                os.close(fd)
    return removed


def free_domain_id(rng: random.Random | None = None, low: int = DOMAIN_RANGE[0], high: int = DOMAIN_RANGE[1]) -> int:
    """A random ``ROS_DOMAIN_ID`` in ``[low, high]`` that looks unused.

    Fast DDS gives the first participant of domain d the unicast ports ``7410 + 250 d`` and
    ``7411 + 250 d``; if either is bound, some process is on that domain already. A domain whose
    shared-memory port segments (``/dev/shm/fastrtps_port<port>``) are still there, as processes
    killed with SIGKILL leave them, is skipped too: a new participant reusing such a segment is
    the one case seen here where discovery stayed incomplete (if every free domain has such
    leftovers, one of them is taken). Heuristic: it cannot see participants in another
    network namespace.
    """
    rng = rng or random.Random()
    candidates = list(range(low, high + 1))
    rng.shuffle(candidates)
    free = [d for d in candidates if _port_free(7410 + 250 * d) and _port_free(7411 + 250 * d)]
    for d in free:
        if not _stale_shm_ports(d):
            return d
    if free:  # every free domain has leftovers: take one anyway (runs usually start fine beside them)
        return free[0]
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {low}..{high}')

_PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


DISCOVERY_RANGES = ('LOCALHOST', 'SUBNET')


def ros_env(domain_id: int, base: dict[str, str] | None = None, profiles: Path | None = None, *,
            discovery_range: str = 'LOCALHOST', udp_only: bool = False) -> dict[str, str]:
    """Environment of the node processes of one run.

    ``profiles`` (a file holding :data:`FASTDDS_PROFILES`) becomes the Fast DDS default profile
    file unless the environment names one already. ``discovery_range`` is
    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (``SUBNET`` for nodes on several hosts); ``udp_only``
    keeps Fast DDS off shared memory (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``), so that processes
    on one machine but in different network namespaces really talk over their network links.
    """
    if discovery_range not in DISCOVERY_RANGES:
        raise ValueError(f'unknown discovery range {discovery_range!r}; expected one of {", ".join(DISCOVERY_RANGES)}')
    env = dict(os.environ if base is None else base)
    if profiles is not None and not any(env.get(v) for v in _PROFILE_VARS):
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profiles)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery_range
    if udp_only:
        env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.pop('ROS_STATIC_PEERS', None)
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(_PACKAGE_ROOT), env.get('PYTHONPATH', '')) if p)
    return env


def node_command(kind: str, scenario_yaml: Path, mode: str, *, follower: int | None = None,
                 params: dict[str, Any] | None = None, python: str | None = None,
                 names: Sequence[str] = ()) -> list[str]:
    """Command line of one node process started by hand (tests, tools); ``follower`` is 1-based; kind
    ``composed`` runs the nodes ``names`` in one process (:mod:`hydro_sync_nodes.nodes.composed`). A run's
    processes come from :func:`~hydro_sync_nodes.nodes.node_set.node_set`."""
    argv = [python or sys.executable, '-m', f'hydro_sync_nodes.nodes.{kind}', *names,
            '--ros-args', '-p', f'scenario:={scenario_yaml}', '-p', f'mode:={mode}']
    if follower is not None:
        argv += ['-p', f'follower:={follower}']
    for key, value in (params or {}).items():
        text = ('true' if value else 'false') if isinstance(value, bool) else str(value)
        argv += ['-p', f'{key}:={text}']
    return argv


@dataclass
class NodeProcess:
    """One started node process."""

    name: str
    argv: list[str]
    log_path: Path
    popen: subprocess.Popen[bytes]
    signalled: bool = False
    env: dict[str, str] | None = None
    """The environment it was started with (ROS domain, discovery range), to start a replacement."""

    @property
    def returncode(self) -> int | None:
        return self.popen.poll()

    @property
    def running(self) -> bool:
        return self.popen.poll() is None


class ProcessGroup:
    """Processes started in their own sessions, all stopped on :meth:`stop_all` or on exit."""

    def __init__(self) -> None:
        self.procs: list[NodeProcess] = []

    def start(self, name: str, argv: Sequence[str], env: dict[str, str], log_path: Path) -> NodeProcess:
        log = open(log_path, 'wb')  # noqa: SIM115 - the child owns it from here
        try:
            popen = subprocess.Popen(list(argv), stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                     env=env, start_new_session=True, preexec_fn=_die_with_parent)
        finally:
            log.close()
        proc = NodeProcess(name, list(argv), log_path, popen, env=dict(env))
        self.procs.append(proc)
        return proc

    def _signal(self, proc: NodeProcess, sig: int) -> None:
        if proc.running:
            proc.signalled = True
            try:
                os.killpg(proc.popen.pid, sig)
            except ProcessLookupError:
                pass

    def _wait(self, procs: list[NodeProcess], timeout: float) -> list[NodeProcess]:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            alive = [p for p in procs if p.running]
            if not alive:
                return []
            time.sleep(0.02)
        return [p for p in procs if p.running]

    def stop(self, procs: list[NodeProcess] | None = None) -> None:
        """SIGINT, then SIGTERM, then SIGKILL to each process group that is still running."""
        alive = [p for p in (self.procs if procs is None else procs) if p.running]
        for sig, wait in ((signal.SIGINT, SIGINT_WAIT), (signal.SIGTERM, SIGTERM_WAIT), (signal.SIGKILL, SIGKILL_WAIT)):
            if not alive:
                break
            for p in alive:
                self._signal(p, sig)
            alive = self._wait(alive, wait)
        for p in self.procs:  # reap, and make sure nothing of a group survives its leader
            if p.popen.poll() is not None:
                try:
                    os.killpg(p.popen.pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass

    def stop_all(self) -> None:
        self.stop(None)

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


@dataclass
class RunResult:
    """Outcome of :func:`run_system`.

    Attributes:
        bag: the bag directory.
        run_dir: config, logs and status of the run.
        status: the run status recorded in the bag (``completed`` or why not).
        ok: status is ``completed`` and every node ended cleanly.
        exit_codes: per node, its exit code (negative: killed by that signal).
        stats: the plant's final counts (``status.json``).
        metadata: the bag's ``hydro_sync`` metadata, empty if the bag was not closed.
        wall_time: wall time of the whole run, start-up and shutdown included [s].
        domain_id: the ROS domain used.
        problems: one line per thing that went wrong.
        interrupted: the run was stopped by Ctrl-C (a KeyboardInterrupt in this process: SIGINT, or
            SIGTERM within :func:`~hydro_sync_nodes.signals.stop_on_signals`).
        interrupt_code: the exit code that says so (130 for SIGINT, 143 for SIGTERM), 0 if not interrupted.
        warnings: one line per thing that did not affect the run (a node whose middleware
            teardown hung after its work was done and was ended by its watchdog).
    """

    bag: Path
    run_dir: Path
    status: str
    ok: bool
    exit_codes: dict[str, int | None]
    stats: dict[str, Any]
    metadata: dict[str, str]
    wall_time: float
    domain_id: int
    problems: list[str] = field(default_factory=list)
    interrupted: bool = False
    warnings: list[str] = field(default_factory=list)
    interrupt_code: int = 0


def _teardown_hung(log: Path) -> bool:
    """The node's log holds the stacks the teardown watchdog writes when the teardown hangs."""
    try:
        with log.open('rb') as f:
            f.seek(max(0, log.stat().st_size - 65536))
            return b'Timeout (0:00:' in f.read()
    except OSError:
        return False


def _last_line(path: Path) -> str:
    try:
        lines = [line for line in path.read_text(errors='replace').splitlines() if line.strip()]
    except OSError:
        return ''
    return lines[-1][:300] if lines else '(no output)'


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _bag_metadata(bag: Path) -> dict[str, str]:
    """The ``hydro_sync`` metadata from ``metadata.yaml`` (present once the recorder closed the bag)."""
    import yaml

    try:
        doc = yaml.safe_load((bag / 'metadata.yaml').read_text())
        text = doc['rosbag2_bagfile_information']['custom_data']['hydro_sync']
        data = json.loads(text)
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError):
        return {}
    return data if isinstance(data, dict) else {}


def default_timeout(scenario: Scenario, mode: str, startup_timeout: float) -> float:
    """Wall-clock bound of a whole run [s]: start-up, the run at a real-time factor of 0.05 (lockstep)
    or about 1 (realtime), and shutdown."""
    run = scenario.duration * (20.0 if mode == 'lockstep' else 2.0)
    return startup_timeout + run + 60.0


def run_system(
    scenario: Scenario,
    out: Path | str,
    *,
    mode: str = 'lockstep',
    domain_id: int | None = None,
    timeout: float | None = None,
    startup_timeout: float = 60.0,
    stall_timeout: float = 10.0,
    node_params: dict[str, dict[str, Any]] | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
    on_started: Callable[[ProcessGroup], None] | None = None,
    launch_prefix: dict[str, Sequence[str]] | None = None,
    discovery_range: str = 'LOCALHOST',
    udp_only: bool = False,
    layout: str = 'per_node',
    followers_per_process: int = 1,
    namespace: str = '',
    compression: str = 'zstd',
    recording: str | None = None,
    live_streams: bool = False,
    remaps: Sequence[str] = (),
    global_topics: str = 'absolute',
    plant: str = 'sim',
    command_interface: str = 'joint_state',
) -> RunResult:
    """Run ``scenario`` on the distributed system and record its bag at ``out``.

    Args:
        scenario: the scenario (overrides applied already).
        out: bag directory to create; it must not exist. ``<out>.run/`` receives the config,
            the node logs and the status file.
        mode: ``'lockstep'`` or ``'realtime'``.
        domain_id: ROS domain; a free random one in 1..101 when ``None``.
        timeout: wall-clock bound of the whole run [s] (:func:`default_timeout` when ``None``).
        startup_timeout, stall_timeout: passed to every node [s].
        node_params: extra ROS parameters per node kind (``{'plant': {'max_catchup': 3}}``).
        progress: called about 5 times a second with the plant's status (steps, sim_time, rtf, ...).
        on_started: called once with the started processes (tests use it to inject faults).
        launch_prefix: per process name (``'plant'``, ``'follower_2'``, ...), words put before its
            command line, e.g. ``['ip', 'netns', 'exec', 'host_b']`` to start it in another
            network namespace (the prefix must exec the command, keeping its process id).
        discovery_range, udp_only: see :func:`ros_env`; nodes on several hosts need
            ``'SUBNET'``, and ``udp_only`` when those hosts share one machine's shared memory.
        layout, followers_per_process: which nodes share a process (:func:`process_groups`,
            :mod:`hydro_sync_nodes.nodes.composed`); the processes are named by
            :func:`process_name` (``follower_<i>``, ``followers_<a>-<b>``, ``control``).
        namespace: ROS namespace of every node and topic (``'/cell_a'``: ``/cell_a/arm_1/command``,
            recorded under those names); runs under different namespaces can share a domain.
        compression: the bag's chunk compression (``zstd``, ``lz4`` or ``none``).
        recording: ``'direct'`` (every node hands the recorder its messages over a local socket)
            or ``'topics'`` (the recorder subscribes); ``None``: ``'topics'`` when a launch prefix
            or ``udp_only`` puts nodes on other (emulated) hosts, else ``'direct'``.
        live_streams: with direct recording, publish the topics only the recorder reads on DDS too.
        remaps: topic remappings ``FROM:=TO`` passed to every node (``-r``); the bag keeps the contract names.
        global_topics: ``'absolute'`` (``/clock`` and ``/diagnostics`` outside the namespace) or ``'namespaced'``.
        plant: ``'sim'`` (the plant node) or ``'external'``: real arms, or any process that publishes
            ``arm_<i>/joint_states`` and takes the commands; the conductor paces the run in wall time
            (realtime only; the run starts once that process's topics are matched).
        command_interface: ``'joint_state'`` or ``'float64_multi_array'`` (external plant only).

    Returns:
        The :class:`RunResult`. A ``KeyboardInterrupt`` (Ctrl-C) stops every process (the
        recorder still closes the bag) and is reported as ``interrupted``.
    """
    from .qos import MODES
    from .security import refuse_secure_mode

    if mode not in MODES:
        raise ValueError(f'unknown mode {mode!r}; expected one of {", ".join(MODES)}')
    if compression not in ('zstd', 'lz4', 'none'):
        raise ValueError(f'unknown compression {compression!r}; expected zstd, lz4 or none')
    refuse_secure_mode()
    out = Path(out).absolute()
    if out.exists():
        raise FileExistsError(f'{out} exists already')
    from .graph_spec import check_shape

    check_shape(plant, command_interface, mode)
    groups = process_groups(scenario.n_followers, layout, followers_per_process, plant)
    prefixes = {name: list(words) for name, words in (launch_prefix or {}).items()}
    unknown = sorted(set(prefixes) - {process_name(g) for g in groups})
    if unknown:
        raise ValueError(f'launch_prefix names no process of this run: {", ".join(unknown)}')
    from ..contract import normalize_namespace, parse_remap

    normalize_namespace(namespace)  # a bad namespace or remap is refused before anything is written
    for text in remaps:
        parse_remap(text)
    files = prepare_run(scenario, out)
    run_dir, status_file = files.run_dir, files.status_file
    if recording is None:
        recording = 'topics' if (prefixes or udp_only) else 'direct'
    specs = node_set(scenario.n_followers, files, mode=mode, namespace=namespace, layout=layout,
                     followers_per_process=followers_per_process, startup_timeout=startup_timeout,
                     stall_timeout=stall_timeout, compression=compression, recording=recording,
                     live_streams=live_streams, node_params=node_params, remaps=remaps,
                     global_topics=global_topics, plant=plant, command_interface=command_interface)
    domain = free_domain_id() if domain_id is None else int(domain_id)
    env = ros_env(domain, profiles=files.profiles, discovery_range=discovery_range, udp_only=udp_only)
    limit = default_timeout(scenario, mode, startup_timeout) if timeout is None else float(timeout)
    commands = [(spec.name, spec.argv(sys.executable)) for spec in specs]

    problems: list[str] = []
    interrupted = False
    interrupt_code = 0
    started = time.monotonic()
    group = ProcessGroup()
    closed_at: float | None = None
    try:
        for name, argv in commands:
            group.start(name, prefixes.get(name, []) + argv, env, run_dir / f'{name}.log')
        if on_started is not None:
            on_started(group)
        procs = {p.name: p for p in group.procs}
        recorder = procs['recorder']
        next_progress = 0.0
        startup_failed = False
        while True:
            now = time.monotonic()
            if progress is not None and now >= next_progress:
                next_progress = now + 0.2
                st = _read_json(status_file)
                if st:
                    progress(st)
            if not status_file.exists():  # start-up: a node that exits now ends the run at once
                gone = [p for p in group.procs if p.returncode is not None]
                if gone and not startup_failed:
                    startup_failed = True
                    problems.append('node(s) exited during start-up: ' + '; '.join(
                        f'{p.name} (code {p.returncode}): {_last_line(p.log_path)}' for p in gone))
                    group.stop_all()  # the recorder closes its (empty) bag on SIGINT
            if not recorder.running:
                closed_at = closed_at or now
                if not any(p.running for p in group.procs):
                    break
                if now - closed_at > STOP_GRACE:
                    problems.append(f'nodes still running {STOP_GRACE:g} s after the recorder ended: '
                                    + ', '.join(p.name for p in group.procs if p.running))
                    group.stop([p for p in group.procs if p.running])
                    break
            if now - started > limit:
                problems.append(f'the run exceeded its wall-clock limit of {limit:g} s; stopping every node')
                group.stop_all()
                break
            time.sleep(0.05)
    except KeyboardInterrupt as exc:
        interrupted = True
        interrupt_code = exit_code(exc)
        problems.append('interrupted; stopping every node')
    finally:
        group.stop_all()
    wall = time.monotonic() - started
    codes = {p.name: p.returncode for p in group.procs}
    metadata = _bag_metadata(out)
    status = metadata.get('status', '')
    if not status:
        status = 'unknown: the recorder did not close the bag' if out.exists() else 'failed: no bag was written'
        problems.append(status)
    warnings: list[str] = []
    for name, code in codes.items():
        log = run_dir / (name + '.log')
        if code != 0:
            problems.append(f'{name} exited with code {code} (log: {log})')
        if _teardown_hung(log):
            warnings.append(f'{name}: the middleware teardown hung after its work was done; the watchdog '
                            f'ended the process with its exit code (every thread\'s stack: {log})')
    stats = _read_json(status_file)
    if progress is not None and stats:
        progress(stats)
    ok = status == 'completed' and all(c == 0 for c in codes.values()) and not interrupted
    return RunResult(bag=out, run_dir=run_dir, status=status, ok=ok, exit_codes=codes, stats=stats,
                     metadata=metadata, wall_time=wall, domain_id=domain, problems=problems,
                     interrupted=interrupted, warnings=warnings, interrupt_code=interrupt_code)
