"""``hydrosync bag info|verify|recover BAG``: inspect, check and rebuild recorded bags.

Exit codes: 0 ok; 1 a damaged bag (``verify`` found problems, ``recover`` found nothing to
save); 2 not a bag at all (missing path, not MCAP, empty file, directory without ``.mcap``),
or a ``recover`` output that exists already.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, error

__all__ = ['add_parser', 'run_info', 'run_play', 'run_record', 'run_recover', 'run_verify']


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'bag',
        help='inspect, check, repair, play and record bags (info, verify, recover, play, record)',
        description='Inspect, check and repair rosbag2/MCAP bags written by `hydrosync sim`, '
        '`hydrosync run` or the recorder. Exit 0 ok, 1 a damaged bag, 2 not a bag.',
    )
    bag_sub = p.add_subparsers(dest='bag_command', metavar='SUBCOMMAND', required=True)

    info = bag_sub.add_parser(
        'info',
        help='print files, size, time range, counts, topics and the run metadata of a bag',
        description='Print what a bag holds, like `ros2 bag info`: files, size, storage, duration, start and '
        'end (sim time, s), message and chunk counts, whether it is complete, each topic\'s type, count, rate '
        'and serialization, and the run\'s hydro_sync metadata. A complete bag is read from its MCAP summary; '
        'an incomplete one is scanned chunk by chunk.',
    )
    info.add_argument('bag', type=Path, metavar='BAG', help='bag directory or .mcap file')
    info.add_argument('--json', action='store_true', help='print the report as JSON')
    info.set_defaults(func=run_info)

    verify = bag_sub.add_parser(
        'verify',
        help='check structure, CRCs, schemas, decoding, stamps and counts of a bag',
        description='Check a bag: MCAP structure (magic, header, footer, summary), every record length, chunk '
        'and data/summary CRCs, message and chunk indexes, schemas (ros2msg with every nested definition), '
        'that every contract message decodes with its header stamp equal to its log time, log times per '
        'topic, counts against the statistics record and metadata.yaml, and the hydro_sync metadata. '
        'Prints "ok" and a summary (exit 0), or one line per problem (exit 1).',
    )
    verify.add_argument('bag', type=Path, metavar='BAG', help='bag directory or .mcap file')
    verify.add_argument('--max-problems', type=int, default=20, metavar='N',
                        help='print at most N problem lines (default 20); the rest are counted')
    verify.set_defaults(func=run_verify)

    recover = bag_sub.add_parser(
        'recover',
        help='rebuild a readable bag from a truncated or damaged one',
        description='Rebuild a readable bag (MCAP summary, indexes, metadata.yaml) from a truncated or damaged '
        'one, e.g. left by a recorder that was killed: keeps every intact chunk and message, drops damaged '
        'chunks and a truncated tail, and reports what was saved and where the damage starts. The input is '
        'never modified. The hydro_sync metadata is carried over with a recovered_from entry.',
    )
    recover.add_argument('bag', type=Path, metavar='BAG', help='bag directory or .mcap file')
    recover.add_argument('--out', type=Path, metavar='DIR',
                         help='bag directory to create (default: BAG.recovered next to BAG)')
    recover.set_defaults(func=run_recover)

    play = bag_sub.add_parser(
        'play',
        help='republish a bag into the live ROS graph with its recorded timing',
        description='Republish the messages of a bag (the same serialized bytes) into the ROS graph of this '
        'shell\'s ROS_DOMAIN_ID, with the recorded time between messages scaled by 1/RATE, like `ros2 bag '
        'play`. Publishers are reliable, volatile, keep-last QUEUE. With --clock, /clock is published with '
        'each recorded instant, so nodes on sim time (use_sim_time) follow the replay.',
    )
    play.add_argument('bag', type=Path, metavar='BAG', help='bag directory or .mcap file')
    play.add_argument('--rate', type=float, default=1.0, metavar='R', help='playback speed factor (default 1)')
    play.add_argument('--topics', nargs='+', metavar='TOPIC', help='play only these topics (default: all)')
    play.add_argument('--start', type=float, default=0.0, metavar='S', help='skip the first S seconds of the bag')
    play.add_argument('--loop', action='store_true', help='start over at the end until Ctrl-C')
    play.add_argument('--clock', action='store_true', help='publish /clock with each recorded instant')
    play.add_argument('--delay', type=float, default=0.5, metavar='S',
                      help='wait S seconds after creating the publishers, for discovery (default 0.5)')
    play.add_argument('--wait-for-subscribers', type=float, metavar='S',
                      help='first wait up to S seconds until every topic has a subscriber (error if not)')
    play.add_argument('--queue', type=int, default=1000, metavar='N', help='publisher history depth (default 1000)')
    play.set_defaults(func=run_play)

    rec = bag_sub.add_parser(
        'record',
        help='record topics of the live ROS graph into a new bag',
        description='Subscribe (serialized, no decoding) to topics of the ROS graph of this shell\'s '
        'ROS_DOMAIN_ID and write them to a new rosbag2/MCAP bag with crash-safe chunks. Stops on Ctrl-C, '
        'after --duration, or once nothing arrived for --idle seconds. Without --topics every topic that '
        'appears is recorded except /rosout, /parameter_events and the hydro_sync/ status topics (of any namespace).',
    )
    rec.add_argument('out', type=Path, metavar='OUT', help='bag directory to create')
    rec.add_argument('--topics', nargs='+', metavar='TOPIC', help='record only these topics (waited for)')
    rec.add_argument('--duration', type=float, metavar='S', help='stop after S seconds')
    rec.add_argument('--idle', type=float, metavar='S', help='stop once no message arrived for S seconds')
    rec.add_argument('--stamp', choices=('receive', 'header'), default='receive',
                     help='log time: arrival (wall clock, default) or the header stamp of stamped types')
    rec.add_argument('--discovery', type=float, default=10.0, metavar='S',
                     help='how long to wait for the topics of --topics to appear (default 10)')
    rec.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd',
                     help='MCAP chunk compression of the bag (default zstd)')
    rec.set_defaults(func=run_record)


def run_info(args: argparse.Namespace) -> int:
    from ..bag.info import bag_report, format_report

    report = bag_report(args.bag)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2, allow_nan=False))
    else:
        print(format_report(report))
    return EXIT_OK


def run_verify(args: argparse.Namespace) -> int:
    from ..bag.verify import format_problems, format_verify, verify_bag

    if args.max_problems < 0:
        error(f'--max-problems must be >= 0, got {args.max_problems}')
        return EXIT_BAD_INPUT
    result = verify_bag(args.bag)
    if result.ok:
        print(format_verify(result))
        return EXIT_OK
    for line in format_problems(result, args.max_problems):
        print(line)
    plural = 's' if result.problem_count != 1 else ''
    error(f'{args.bag} failed verification: {result.problem_count} problem{plural}')
    return EXIT_FAILURE


def run_recover(args: argparse.Namespace) -> int:
    from ..bag.recover import RecoverError, format_recover, recover_bag

    try:
        result = recover_bag(args.bag, args.out)
    except RecoverError as exc:
        error(str(exc))
        return EXIT_FAILURE
    for line in format_recover(result):
        print(line)
    return EXIT_OK


def run_play(args: argparse.Namespace) -> int:
    from ..nodes.player import load_playlist, play

    if args.queue < 1:
        from ..core.errors import ConfigError

        raise ConfigError(f'--queue must be >= 1, got {args.queue}')
    playlist = load_playlist(args.bag, topics=args.topics, start=args.start)
    print(f'playing {len(playlist)} messages on {len(playlist.topics)} topics ({playlist.duration_s:.3f} s of '
          f'recording at rate {args.rate:g})', flush=True)
    result = play(playlist, rate=args.rate, loop=args.loop, clock=args.clock, delay=args.delay,
                  wait_for_subscribers=args.wait_for_subscribers, queue_depth=args.queue,
                  log=lambda m: print(m, flush=True), bounded_teardown=True)
    return EXIT_OK if result.published else EXIT_FAILURE


def run_record(args: argparse.Namespace) -> int:
    from ..nodes.player import record

    result = record(args.out, topics=args.topics, duration=args.duration, idle=args.idle, stamp=args.stamp,
                    discovery=args.discovery, log=lambda m: print(m, flush=True), bounded_teardown=True,
                    compression=args.compression)
    return EXIT_OK if result.message_count else EXIT_FAILURE
