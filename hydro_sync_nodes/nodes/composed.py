"""Several nodes of a run in one process: one executor, one DDS participant (ROS composition style).

Usage::

    python -m hydro_sync_nodes.nodes.composed follower_1 follower_2 follower_3 --ros-args -p scenario:=CONFIG ...
    python -m hydro_sync_nodes.nodes.composed plant leader follower_1 follower_2 --ros-args ...

Each name (``plant``, ``leader``, ``recorder``, ``conductor``, ``follower_<i>``) gets its node, with the same
name, topics, parameters and behaviour as when it runs alone (``hydro_sync_nodes.nodes.<kind>``);
only the process is shared. A topic published by one of them and read by another goes
in-process (:class:`~hydro_sync_nodes.nodes.base.LocalBus`: no DDS subscription, delivered
once the publishing callback returns), and on DDS too when a subscriber outside the process
exists. Parameters given with ``-p`` reach every node that declares them. A node that
finishes stops at once; the process ends when every one has, with the highest of their exit
codes. Fewer processes save the per-process cost of a small machine (executor wake-ups,
transport, scheduling); a crash of the process takes all of its nodes down together, which is
why :func:`~hydro_sync_nodes.nodes.system.run_system` always keeps the recorder apart.
"""
from __future__ import annotations

import sys
from collections.abc import Iterator

from .base import EXIT_BAD_INPUT, EXIT_OK, RunNode, run_nodes
from .graph_spec import KINDS as NODE_KINDS
from .params import help_text, peek_parameter, wants_help

KINDS = ('leader', 'plant', 'recorder', 'conductor')


def parse_names(words: list[str]) -> list[str] | str:
    """The node names of the command line, or why they are not valid."""
    if not words:
        return 'give the node names, e.g. follower_1 follower_2, before --ros-args'
    seen: list[str] = []
    for word in words:
        number = word[len('follower_'):] if word.startswith('follower_') else ''
        if word not in KINDS and not (number.isdigit() and int(number) >= 1 and str(int(number)) == number):
            return f'unknown node name {word!r} (expected leader, plant, recorder, conductor or follower_<i>, i >= 1)'
        if word in seen:
            return f'node {word} is given twice'
        seen.append(word)
    return seen


def make_nodes(names: list[str]) -> Iterator[RunNode]:
    for name in names:
        if name == 'leader':
            from .leader import LeaderNode

            yield LeaderNode()
        elif name == 'plant':
            from .plant import PlantNode

            yield PlantNode()
        elif name == 'recorder':
            from .recorder import RecorderNode

            yield RecorderNode()
        elif name == 'conductor':
            from .conductor import ConductorNode

            yield ConductorNode()
        else:
            from .follower import FollowerNode

            yield FollowerNode(int(name.split('_')[1]) - 1)


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(help_text(list(NODE_KINDS), 'hydrosync_composed'))
        return EXIT_OK
    ros = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    names = parse_names(argv[1:ros])
    if isinstance(names, str):
        print(f'hydro_sync_nodes: error: composed: {names}', file=sys.stderr)
        return EXIT_BAD_INPUT
    if peek_parameter(argv, 'follower') is not None:
        print('hydro_sync_nodes: error: composed: followers are named (follower_<i>); do not pass -p follower:=',
              file=sys.stderr)
        return EXIT_BAD_INPUT
    return run_nodes([argv[0], *argv[ros:]], lambda: make_nodes(names), names)


if __name__ == '__main__':
    sys.exit(main())
