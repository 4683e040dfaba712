"""``hydrosync report RESULTS... --out FILE``: the paper comparison report from saved comparison results."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import EXIT_OK

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'report',
        help='write the paper comparison report (Markdown and figures) from comparison results',
        description='Generate the paper comparison report from the results of `hydrosync compare` (a results '
        'directory or its results.json; several are merged): our numbers beside the paper\'s, the calibration, '
        'the orderings, the ARC run with its figure (read from the B0 bag).',
    )
    p.add_argument('results', nargs='+', type=Path, metavar='RESULTS', help='results directory or results.json')
    p.add_argument('--out', type=Path, required=True, metavar='FILE', help='Markdown file to write')
    p.add_argument('--figures', type=Path, metavar='DIR', help='figure directory (default: FILE\'s directory/figures)')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..evaluation.paper.report import generate_report

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    paths = generate_report(args.results, args.out, figures_dir=args.figures, progress=None if args.quiet else log)
    print(f'report: {paths["report"]}' + ''.join(f', {p}' for p in paths['figures']))
    return EXIT_OK
