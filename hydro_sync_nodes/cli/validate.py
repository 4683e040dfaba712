"""``hydrosync validate FILE...``: check scenario or topology configs."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..core.errors import ConfigError
from ..engine.scenario import load_scenario, load_topology
from ..engine.yamlio import load_yaml_file
from .common import EXIT_BAD_INPUT, EXIT_OK, error

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'validate',
        help='check scenario or topology YAML files',
        description='Check scenario (or topology) YAML files: types, ranges, unknown keys, graph validity. '
        'Prints one line per file; exit 2 if any file is invalid. With --print the resolved scenario is the '
        'only output on stdout (the status lines go to stderr), so `validate --print X > x.yaml` gives a '
        'file that validates.',
    )
    p.add_argument('files', nargs='+', type=Path, metavar='FILE', help='scenario or topology YAML file')
    p.add_argument('--topology', action='store_true', help='treat the files as topology files')
    p.add_argument('--print', dest='print_resolved', action='store_true',
                   help='print the resolved scenario (all defaults filled in) as YAML')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    status = EXIT_OK
    note = sys.stderr if args.print_resolved else sys.stdout  # stdout holds only the YAML then
    for path in args.files:
        try:
            if args.topology:
                topo = load_topology(load_yaml_file(path), str(path), path.parent)
                print(f'{path}: ok (topology, {topo.n} followers)', file=note)
            else:
                sc = load_scenario(path)
                print(f'{path}: ok (scenario {sc.name}, {sc.n_followers} followers, plant {sc.plant.kind}, '
                      f'controller {sc.controller.name}, {sc.n_steps} steps)', file=note)
                if args.print_resolved:
                    print(sc.resolved_yaml(), end='')
        except ConfigError as exc:
            error(str(exc))
            status = EXIT_BAD_INPUT
    return status
