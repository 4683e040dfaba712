"""``make demo`` timed: the README's demo run (S0, one process per node, lockstep, bag, score) with the venv built.

Usage::

    .venv/bin/python bench/demo.py [--json FILE]

Runs ``make demo DEMO=<temporary directory>`` in the repository (the venv exists, so make only runs
the demo's two commands) and prints its wall time. Target: 60 s on 2 cores.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, write_json  # noqa: E402

TARGET_S = 60.0


def run() -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix='hydro_demo_') as tmp:
        t0 = time.monotonic()
        proc = subprocess.run(['make', '-s', 'demo', f'DEMO={tmp}/demo'], cwd=REPO, capture_output=True, text=True,
                              timeout=600)
        wall = time.monotonic() - t0
        scored = (Path(tmp) / 'demo' / 's0_score.json').exists()
    out = {'wall_s': round(wall, 2), 'exit_code': proc.returncode, 'scored': scored, 'target_s': TARGET_S,
           'stderr_tail': proc.stderr.strip()[-300:] if proc.returncode else ''}
    print(f'make demo: {wall:.1f} s, exit {proc.returncode}, score written: {scored}')
    if proc.returncode:
        raise RuntimeError(f'make demo exited with {proc.returncode}: {out["stderr_tail"]}')
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    write_json(args.json, run())
    return 0


if __name__ == '__main__':
    sys.exit(main())
