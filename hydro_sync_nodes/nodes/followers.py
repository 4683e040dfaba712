"""Several follower nodes in one process: one executor, one DDS participant (ROS composition style).

Usage::

    python -m hydro_sync_nodes.nodes.followers 1 2 3 --ros-args -p scenario:=CONFIG -p mode:=lockstep

Each number (1-based) gets a :class:`~hydro_sync_nodes.nodes.follower.FollowerNode` of its own,
with the same name, topics, parameters and behaviour as when it runs alone
(``hydro_sync_nodes.nodes.follower``); only the process is shared. The messages between them
still go through DDS, inside one participant. A node that finishes stops at once; the process
ends when every one of them has, with the highest of their exit codes. One process fewer per
follower saves the per-process cost of a small machine (executor wake-ups, DDS participant,
scheduling); a crash of the process takes all of its followers down together.
"""
from __future__ import annotations

import sys

from .base import EXIT_BAD_INPUT, run_nodes
from .params import peek_parameter


def parse_numbers(words: list[str]) -> list[int] | str:
    """The follower numbers of the command line, or why they are not valid."""
    if not words:
        return 'give the follower numbers, e.g. 1 2 3, before --ros-args'
    numbers: list[int] = []
    for word in words:
        if not word.isdigit() or int(word) < 1:
            return f'follower numbers are integers >= 1, got {word!r}'
        if int(word) in numbers:
            return f'follower {word} is given twice'
        numbers.append(int(word))
    return numbers


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    ros = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    numbers = parse_numbers(argv[1:ros])
    if isinstance(numbers, str):
        print(f'hydro_sync_nodes: error: followers: {numbers}', file=sys.stderr)
        return EXIT_BAD_INPUT
    if peek_parameter(argv, 'follower') is not None:
        print('hydro_sync_nodes: error: followers: the follower numbers are positional; do not pass -p follower:=',
              file=sys.stderr)
        return EXIT_BAD_INPUT
    from .follower import FollowerNode

    return run_nodes([argv[0], *argv[ros:]], lambda: (FollowerNode(n - 1) for n in numbers))


if __name__ == '__main__':
    sys.exit(main())
