"""The topology study (``make study``): every position-stage law on chains, rings and stars of 3, 5, 10 and
20 followers and a random connected graph of 10, pinned first, all or at the hub, with step and
continuous disturbances, with and without S3's non-idealities; the partially pinned runs once more
without leader estimators (the report's "before"); writes ``runs/study/topology.json`` and
``docs/topology_study.md``.

Usage::

    .venv/bin/python scripts/topology_study.py [--out runs/study] [--doc docs/topology_study.md] [--jobs N]
        [--sizes 3 5 10 20] [--controllers ftsmc smc ...] [--no-before]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from hydro_sync_nodes.evaluation import topology_study as study


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('runs/study'))
    parser.add_argument('--doc', type=Path, default=Path('docs/topology_study.md'))
    parser.add_argument('--jobs', type=int, default=None, help='processes (default: every core)')
    parser.add_argument('--sizes', type=int, nargs='+', default=list(study.SIZES))
    parser.add_argument('--controllers', nargs='+', default=list(study.study_controllers()))
    parser.add_argument('--no-before', action='store_true', help='skip the runs without leader estimators')
    args = parser.parse_args()
    cases = study.study_cases(sizes=args.sizes, controllers=args.controllers, before=not args.no_before)
    print(f'topology study: {len(cases)} runs of {study.DURATION:g} s', flush=True)
    t0 = time.perf_counter()
    rows = study.run_study(cases, jobs=args.jobs)
    wall = time.perf_counter() - t0
    study.write(rows, args.out / 'topology.json', args.doc, wall_s=wall, command='make study')
    after = [r for r in rows if r['estimator'] != 'off']
    print(f'{sum(r["passed"] for r in after)} of {len(after)} runs pass every rule ({wall:.0f} s); '
          f'{args.doc}, {args.out / "topology.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
