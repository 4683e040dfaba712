"""``hydrosync layout CONFIG``: Foxglove and PlotJuggler layouts for the bags of a scenario."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..core.errors import ConfigError
from ..engine.scenario import load_scenario
from .common import EXIT_OK
from .sim import add_namespace_argument, namespace_of

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        'layout',
        help='write Foxglove and PlotJuggler layouts for the bags of a scenario',
        description='Write a Foxglove layout (JSON: per arm position against the reference, tracking error, '
        'command and applied input, chamber pressures where the plant has them; node diagnostics; a 3D view of '
        '/viz/arms) and a PlotJuggler layout (XML, the same plots) for the bags of CONFIG. '
        'config/layouts/ of the package holds those of S0 and B0.',
    )
    p.add_argument('config', type=Path, metavar='CONFIG', help='scenario YAML file (or a bag\'s config.yaml)')
    p.add_argument('--foxglove', type=Path, metavar='FILE', help='Foxglove layout to write (.json)')
    p.add_argument('--plotjuggler', type=Path, metavar='FILE', help='PlotJuggler layout to write (.xml)')
    add_namespace_argument(p, 'namespace the bags were recorded under (hydrosync run --namespace)')
    p.add_argument('--global-topics', choices=('absolute', 'namespaced'), default='absolute',
                   help='where the runs put /diagnostics (hydrosync run --global-topics)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..bag.layouts import foxglove_layout, plotjuggler_layout

    if args.foxglove is None and args.plotjuggler is None:
        raise ConfigError('give --foxglove FILE and/or --plotjuggler FILE')
    namespace = namespace_of(args)
    scenario = load_scenario(args.config)
    for path, text in ((args.foxglove, lambda: json.dumps(foxglove_layout(scenario, namespace, args.global_topics), indent=2) + '\n'),
                       (args.plotjuggler, lambda: plotjuggler_layout(scenario, namespace))):
        if path is not None:
            if path.parent and not path.parent.exists():
                raise ConfigError(f'{path}: directory {path.parent} does not exist')
            path.write_text(text())
            print(f'layout written to {path}')
    return EXIT_OK
