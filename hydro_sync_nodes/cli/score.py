"""``hydrosync score BAG...``: the paper's metrics for recorded runs."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..core import metrics
from .common import EXIT_BAD_INPUT, EXIT_OK, error


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'score',
        help='score recorded bags (RMSE, ST1, ST2, energy, peak and sync errors)',
        description='Score one or more bags from `hydrosync sim` or `hydrosync run`. The band, dwell window '
        'and disturbance instant default to the values recorded in the bag (the scenario\'s metrics section).',
    )
    p.add_argument('bags', nargs='*', type=Path, metavar='BAG', help='bag directory or .mcap file')
    p.add_argument('--json', type=Path, metavar='FILE', help='write the scores as JSON')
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
    from ..evaluation.bagtrace import trace_from_bag
    from ..evaluation.score import ScoreSettings, format_table, score_trace

    if args.explain:
        for name, text in metrics.METRIC_DEFINITIONS.items():
            print(f'{name}:\n  {text}\n')
        return EXIT_OK
    if not args.bags:
        error('score needs at least one BAG (or --explain)')
        return EXIT_BAD_INPUT
    for flag, value, strict in (('eps', args.eps, True), ('tw', args.tw, False), ('td', args.td, False)):
        if value is not None and (not math.isfinite(value) or value < 0 or (strict and value == 0)):
            error(f'--{flag} must be a finite number {"> 0" if strict else ">= 0"}, got {value}')
            return EXIT_BAD_INPUT
    results = []
    for bag in args.bags:
        trace = trace_from_bag(bag)
        cfg = trace.metrics_config
        settings = ScoreSettings(
            eps=args.eps if args.eps is not None else float(cfg.get('eps', metrics.DEFAULT_EPS)),
            t_w=args.tw if args.tw is not None else float(cfg.get('t_w', metrics.DEFAULT_T_W)),
            t_d=args.td if args.td is not None else float(cfg.get('t_d', metrics.DEFAULT_T_D)),
            st2_variant=args.st2_variant,
        )
        score = score_trace(trace, settings, args.follower)
        results.append(score)
        print(format_table(score))
        print()
    if args.json:
        payload = {
            'definitions': metrics.METRIC_DEFINITIONS,
            'runs': [s.to_dict() for s in results],
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(payload, indent=2, allow_nan=False) + '\n')
        print(f'scores written to {args.json}', file=sys.stderr)
    return EXIT_OK
