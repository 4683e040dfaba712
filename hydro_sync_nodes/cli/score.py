"""``hydrosync score BAG...``: the paper's metrics for recorded runs, tables, cross-bag groups and figures."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..core import metrics
from ..core.errors import ConfigError
from .common import EXIT_BAD_INPUT, EXIT_OK, error

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'score',
        help='score recorded bags (RMSE, ST1, ST2, energy, peak and sync errors, saturation, chattering)',
        description='Score one or more bags from `hydrosync sim` or `hydrosync run`. The band, dwell window '
        'and disturbance instant default to the values recorded in the bag (the scenario\'s metrics section). '
        'With several bags a cross-bag table follows: one row per run, mean and std over the seeds of each '
        '(scenario, controller) group, and the rank of each group within its scenario (1 = best).',
    )
    p.add_argument('bags', nargs='*', type=Path, metavar='BAG', help='bag directory or .mcap file')
    p.add_argument('--json', type=Path, metavar='FILE', help='write the scores (and definitions) as JSON')
    p.add_argument('--csv', type=Path, metavar='FILE',
                   help='write one row per (bag, follower); the cross-bag table goes to FILE_groups.csv')
    p.add_argument('--md', type=Path, metavar='FILE', help='write the tables as Markdown')
    p.add_argument('--plot', type=Path, metavar='DIR', help='write PNG figures of every bag into DIR')
    p.add_argument('--group', action='store_true',
                   help='print only the cross-bag table (also for a single bag), not the per-bag tables')
    p.add_argument('--follower', type=int, action='append', metavar='I',
                   help='score only follower I (1-based; repeatable)')
    p.add_argument('--td', type=float, metavar='T', help='disturbance instant for ST1/ST2 [s]')
    p.add_argument('--eps', type=float, metavar='E', help='tolerance band [same unit as the positions]')
    p.add_argument('--tw', type=float, metavar='W', help='dwell window [s]')
    p.add_argument('--st2-variant', choices=metrics.ST2_VARIANTS, default='first_entry',
                   help='ST2 measured from the injection instant (first_entry) or the first exit from the band')
    p.add_argument('--explain', action='store_true', help='print the metric definitions and exit')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..evaluation.scoring.score_tables import definitions, groups_csv_path, score_bags, write_text

    if args.explain:
        for name, text in definitions().items():
            print(f'{name}:\n  {text}\n')
        return EXIT_OK
    if not args.bags:
        error('score needs at least one BAG (or --explain)')
        return EXIT_BAD_INPUT
    for flag, value, strict in (('eps', args.eps, True), ('tw', args.tw, False), ('td', args.td, False)):
        if value is not None and (not math.isfinite(value) or value < 0 or (strict and value == 0)):
            error(f'--{flag} must be a finite number {"> 0" if strict else ">= 0"}, got {value}')
            return EXIT_BAD_INPUT
    if args.plot is not None and args.plot.exists() and not args.plot.is_dir():
        raise ConfigError(f'--plot {args.plot}: exists and is not a directory')
    tables = score_bags(args.bags, followers=args.follower, eps=args.eps, t_w=args.tw, t_d=args.td,
                        st2_variant=args.st2_variant, group=args.group)
    print(tables.text(per_bag=not args.group), end='')
    if args.json:
        write_text(args.json, tables.json())
        print(f'scores written to {args.json}', file=sys.stderr)
    if args.csv:
        write_text(args.csv, tables.csv())
        written = [args.csv]
        groups = tables.groups_csv()
        if groups is not None:
            written.append(groups_csv_path(args.csv))
            write_text(written[-1], groups)
        print(f'CSV written to {", ".join(map(str, written))}', file=sys.stderr)
    if args.md:
        write_text(args.md, tables.markdown())
        print(f'Markdown written to {args.md}', file=sys.stderr)
    if args.plot is not None:
        paths = tables.plots(args.plot)
        print(f'{len(paths)} figures written to {args.plot}', file=sys.stderr)
    return EXIT_OK
