"""``hydrosync``: the one console command. Exit 0 ok, 1 failure, 2 bad input."""
from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

from .. import __version__
from ..signals import exit_code, restore_default_sigint
from ..core.errors import ConfigError, CoreError
from ..core.plugins import FAILURE_HOOKS
from .common import EXIT_BAD_INPUT, EXIT_FAILURE, error, warning

__all__ = ['build_parser', 'main']


def build_parser() -> argparse.ArgumentParser:
    from . import bag, compare, layout, report, run, score, sim, study, validate

    parser = argparse.ArgumentParser(
        prog='hydrosync',
        description='Simulate, run, record and score synchronized hydraulic multi-arm robots.',
    )
    parser.add_argument('--version', action='version', version=f'hydrosync {__version__}')
    parser.add_argument('--debug', action='store_true', help='show tracebacks of unexpected errors')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    validate.add_parser(sub)
    sim.add_parser(sub)
    score.add_parser(sub)
    run.add_parser(sub)
    compare.add_parser(sub)
    study.add_parser(sub)
    report.add_parser(sub)
    bag.add_parser(sub)
    layout.add_parser(sub)
    return parser


def _output_closed() -> int:
    """The reader of stdout went away (``hydrosync bag info BAG | head -1``): stop quietly, as it asked."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # the interpreter's final flush must not fail again
    except (OSError, ValueError):
        pass
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    restore_default_sigint()  # Ctrl-C and kill -INT work even where the parent shell ignored SIGINT
    if warning not in FAILURE_HOOKS:  # a plugin
        FAILURE_HOOKS.append(warning)  # a plugin that fails to load is named, and the rest works
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return code
    except BrokenPipeError:
        return _output_closed()
    except ConfigError as exc:
        error(str(exc))
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        error('interrupted')
        return exit_code(exc)
    except CoreError as exc:
        error(str(exc))
        return EXIT_FAILURE
    except Exception as exc:  # noqa: BLE001 - the last line of defence of a CLI
        from ..bag.errors import BagFormatError

        if isinstance(exc, BagFormatError):
            error(str(exc))
            return EXIT_BAD_INPUT
        if args.debug:
            raise
        error(f'unexpected {type(exc).__name__}: {exc} (rerun with --debug for a traceback)')
        return EXIT_FAILURE


if __name__ == '__main__':
    sys.exit(main())
