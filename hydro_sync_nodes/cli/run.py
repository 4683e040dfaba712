"""``hydrosync run CONFIG --out DIR``: run a scenario on the distributed ROS 2 system and record its bag."""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ..contract import parse_remap
from ..core.errors import ConfigError
from ..engine.overrides import apply_overrides
from ..engine.scenario import load_scenario
from ..nodes.graph_spec import check_shape
from ..signals import stop_on_signals
from .common import error, progress_bar, run_exit_code, warning
from .sim import add_compression_argument, add_namespace_argument, add_override_arguments, namespace_of, overrides, \
    prepare_out

__all__ = ['add_arguments', 'add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'run',
        help='run a scenario on the distributed ROS 2 system and record a bag',
        description='Start the leader, the plant, the recorder and one process per follower on a fresh '
        'ROS domain, run the scenario and write its rosbag2/MCAP bag. In lockstep mode the bag equals '
        'the one of "hydrosync sim"; realtime mode runs the plant on a wall-clock timer.',
    )
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument('config', type=Path, metavar='CONFIG', help='scenario YAML file')
    p.add_argument('--out', type=Path, required=True, metavar='DIR',
                   help='bag directory to create; config, node logs and status go to DIR.run/')
    p.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                   help='lockstep: deterministic, as fast as the machine allows (default); '
                   'realtime: the plant steps on a wall-clock timer at 1/dt')
    p.add_argument('--domain-id', type=int, metavar='N',
                   help='ROS_DOMAIN_ID to use (default: a free random one in 1..101)')
    p.add_argument('--timeout', type=float, metavar='S',
                   help='wall-clock limit of the whole run [s] (default: from the duration and mode)')
    p.add_argument('--startup-timeout', type=float, default=60.0, metavar='S',
                   help='wall time the nodes wait for each other at start-up [s] (default 60)')
    p.add_argument('--stall-timeout', type=float, default=10.0, metavar='S',
                   help='wall time without progress after which the run fails [s] (default 10)')
    p.add_argument('--layout', choices=('per_node', 'followers', 'control'), default='per_node',
                   help='which nodes share a process: per_node (default: a process per node), followers (every '
                        'follower in one), control (plant, leader and followers in one); the recorder always runs apart')
    p.add_argument('--followers-per-process', type=int, default=1, metavar='K',
                   help='with --layout per_node: run the followers K to a process (default 1)')
    p.add_argument('--recording', choices=('direct', 'topics'), default='direct',
                   help='how the recorder gets the messages: direct (default: every node hands them over a local '
                        'socket) or topics (the recorder subscribes, as for nodes on several hosts)')
    p.add_argument('--live-streams', action='store_true',
                   help='also publish the topics only the recorder reads (plant_state, plant_internals, '
                        'controller_state) on DDS, for live plots (direct recording)')
    p.add_argument('--overwrite', action='store_true', help='replace DIR if it exists')
    add_namespace_argument(p, 'ROS namespace of every node and topic (e.g. /cell_a: /cell_a/arm_1/joint_states); '
                              'runs under different namespaces can share one ROS domain (--domain-id)')
    p.add_argument('--global-topics', choices=('absolute', 'namespaced'), default='absolute',
                   help='absolute (default): clock and diagnostics on /clock and /diagnostics, where use_sim_time '
                        'nodes and diagnostic aggregators listen, also under --namespace; namespaced: under it')
    p.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                   help='remap a topic on every node (repeatable), e.g. arm_1/command:=/arm1/valve; relative names '
                        'resolve in the namespace; the bag keeps the contract names')
    p.add_argument('--plant', choices=('sim', 'external'), default='sim',
                   help='sim (default): the plant node simulates the arms; external: real arms, or any process that '
                        'publishes arm_<i>/joint_states and takes the commands (no plant simulator is started; '
                        'realtime only; see docs/hardware.md)')
    p.add_argument('--command-interface', choices=('joint_state', 'float64_multi_array'), default='joint_state',
                   help='joint_state (default): sensor_msgs/JointState effort on arm_<i>/command; float64_multi_array: '
                        'std_msgs/Float64MultiArray on arm_<i>/effort_controller/commands (a ros2_control forward '
                        'command controller; --plant external only)')
    add_compression_argument(p)
    add_override_arguments(p)
    p.add_argument('--quiet', action='store_true', help='print only the bag path (no progress bar)')


class _RunBar:
    """The plant's progress (``status.json``) on a tqdm bar: steps, elapsed, ETA, RTF and late share as postfix."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.bar = progress_bar('run', total, quiet=quiet)

    def __call__(self, st: dict[str, Any]) -> None:
        steps = int(st.get('steps', 0) or 0)
        self.bar.update(max(0, steps - self.bar.n))
        rtf, parts = st.get('rtf'), [str(st.get('state', '?'))]
        if rtf is not None:
            parts.append(f'rtf {rtf:.2f}')
        if st.get('mode') == 'realtime' and steps:
            parts.append(f'late {st.get("late_periods", 0) / steps * 100:.1f}%')
        self.bar.set_postfix_str(', '.join(parts), refresh=False)

    def end(self) -> None:
        self.bar.close()


def run(args: argparse.Namespace) -> int:
    from ..nodes.security import refuse_secure_mode
    from ..nodes.system import run_system

    refuse_secure_mode()  # before anything is created or replaced
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ConfigError(f'--domain-id must be 0..232, got {args.domain_id}')
    if args.followers_per_process < 1:
        raise ConfigError(f'--followers-per-process must be >= 1, got {args.followers_per_process}')
    if args.followers_per_process != 1 and args.layout != 'per_node':
        raise ConfigError('--followers-per-process applies to --layout per_node only')
    for name in ('timeout', 'startup_timeout', 'stall_timeout'):
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise ConfigError(f'--{name.replace("_", "-")} must be > 0 s, got {value:g}')
    for text in args.remap:
        try:
            parse_remap(text)
        except ValueError as exc:
            raise ConfigError(f'--remap: {exc}') from None
    try:
        check_shape(args.plant, args.command_interface, args.mode)
    except ValueError as exc:
        raise ConfigError(f'--plant {args.plant}: {exc}') from None
    scenario = apply_overrides(load_scenario(args.config), **overrides(args))
    namespace = namespace_of(args)
    prepare_out(args.out, args.overwrite)
    show = _RunBar(scenario.n_steps, args.quiet)
    try:
        with stop_on_signals():  # SIGTERM stops the run as Ctrl-C does, whatever the parent ignored
            result = run_system(scenario, args.out, mode=args.mode, domain_id=args.domain_id, timeout=args.timeout,
                                startup_timeout=args.startup_timeout, stall_timeout=args.stall_timeout,
                                progress=show, layout=args.layout, followers_per_process=args.followers_per_process,
                                namespace=namespace, compression=args.compression, recording=args.recording,
                                live_streams=args.live_streams, remaps=args.remap,
                                global_topics=args.global_topics, plant=args.plant,
                                command_interface=args.command_interface)
    finally:
        show.end()
    st = result.stats
    if args.quiet:
        print(result.bag)
    else:
        print(f'bag: {result.bag}')
        print(f'  logs and config: {result.run_dir}')
        where = f' under namespace {namespace}' if namespace else ''
        print(f'  scenario {scenario.name}, controller {scenario.controller.name}, {scenario.n_followers} followers, '
              f'{args.mode} on ROS domain {result.domain_id}{where}; status: {result.status}')
        if st and st.get('plant') == 'external':
            print(f'  {st.get("steps")} of {st.get("n_steps")} periods ({st.get("sim_time")} s) against the external '
                  f'plant in {st.get("wall_time")} s; {args.command_interface} commands')
        elif st:
            line = (f'  {st.get("steps")} of {st.get("n_steps")} steps ({st.get("sim_time")} s simulated) in '
                    f'{st.get("wall_time")} s, real-time factor {st.get("rtf")}')
            lat = st.get('latency_ms') or {}
            if lat.get('n'):
                line += f'; state-to-command latency p50 {lat["p50"]} ms, p99 {lat["p99"]} ms'
            print(line)
            if st.get('mode') == 'realtime':
                print(f'  late periods {st.get("late_periods")} ({st.get("late_period_share")}), late commands per '
                      f'follower {st.get("late")}, centred {st.get("centred")}, sim time slipped by '
                      f'{st.get("slipped_steps")} steps')
        print(f'  wall time {result.wall_time:.1f} s in total')
    for line in result.problems:
        error(line)
    for line in result.warnings:
        warning(line)
    if result.interrupted:
        return result.interrupt_code
    return run_exit_code(result.status, all(code == 0 for code in result.exit_codes.values()))
