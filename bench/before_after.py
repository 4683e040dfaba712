"""Lockstep S0 with an earlier commit and with this tree, alternated in one run (prints figures).

Usage::

    .venv/bin/python bench/before_after.py [--before f7e101c] [--duration 5] [--repeats 2] [--json FILE]

Checks the earlier commit out into a temporary git worktree and runs the same lockstep S0 run
(3 followers, 1 kHz, ``duration`` s of sim time) with its package and with this one, one after the
other, ``repeats`` times, for a process per node and for plant, leader and followers in one
process: before, after, before, after, ... so that both see the same machine state. Reports the
median real-time factor and CPU per step of each, and their ratio. Each run is started by that
tree's own ``bench/_common.run_distributed`` (its nodes import that tree's package).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, write_json  # noqa: E402

BEFORE = 'f7e101c'
"""The last commit before direct recording and in-process topics."""
LAYOUTS = ('per_node', 'control')

_ONE_RUN = '''
import json, sys
sys.path.insert(0, "bench")
from pathlib import Path
import _common
from lockstep_system import cpu_summary
sc = _common.scenario(_common.S0, duration=float(sys.argv[2]))
r = _common.run_distributed(sc, Path(sys.argv[3]), layout=sys.argv[1])
steps = int((r["plant"] or {}).get("steps") or 0)
cpu = cpu_summary(r).get("run_phase_s") or {}
print("RESULT " + json.dumps({"status": r["status"], "rtf": _common.rtf_of(r), "steps": steps,
                              "cpu_ms_per_step": 1e3 * cpu["all"] / steps if steps and cpu.get("all") else None}))
'''


def _one(root: Path, layout: str, duration: float, out: Path) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(root))
    proc = subprocess.run([sys.executable, '-c', _ONE_RUN, layout, str(duration), str(out)], cwd=root, env=env,
                          capture_output=True, text=True, timeout=600)
    line = next((x for x in proc.stdout.splitlines() if x.startswith('RESULT ')), None)
    if line is None:
        raise RuntimeError(f'the run in {root} gave no result: {proc.stderr.strip()[-300:]}')
    return json.loads(line[len('RESULT '):])


def run(before: str = BEFORE, duration: float = 5.0, repeats: int = 2,
        layouts: tuple[str, ...] = LAYOUTS) -> dict[str, Any]:
    work = Path(tempfile.mkdtemp(prefix='hydro_before_'))
    tree = work / 'tree'
    subprocess.run(['git', 'worktree', 'add', '--detach', str(tree), before], cwd=REPO, check=True,
                   capture_output=True, text=True)
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {layout: {'before': [], 'after': []} for layout in layouts}
    try:
        for rep in range(repeats):
            for layout in layouts:
                for which, root in (('before', tree), ('after', REPO)):
                    r = _one(root, layout, duration, work / f'{which}_{layout}_{rep}')
                    runs[layout][which].append(r)
                    print(f'{which:>6} {layout:>8} #{rep + 1}: {r["status"]}; RTF {r["rtf"]}, '
                          f'{r["cpu_ms_per_step"] and round(r["cpu_ms_per_step"], 2)} CPU ms/step', flush=True)
    finally:
        subprocess.run(['git', 'worktree', 'remove', '--force', str(tree)], cwd=REPO, capture_output=True)
    out: dict[str, Any] = {'before': before, 'duration_s': duration, 'repeats': repeats, 'by_layout': {}}
    for layout, pair in runs.items():
        entry: dict[str, Any] = {}
        for which, rs in pair.items():
            rtfs = [r['rtf'] for r in rs if r['rtf']]
            cpus = [r['cpu_ms_per_step'] for r in rs if r['cpu_ms_per_step']]
            entry[which] = {'rtf': round(statistics.median(rtfs), 4) if rtfs else None,
                            'cpu_ms_per_step': round(statistics.median(cpus), 3) if cpus else None,
                            'runs': rs}
        b, a = entry['before'], entry['after']
        entry['rtf_ratio'] = round(a['rtf'] / b['rtf'], 2) if a['rtf'] and b['rtf'] else None
        entry['cpu_ratio'] = (round(a['cpu_ms_per_step'] / b['cpu_ms_per_step'], 2)
                              if a['cpu_ms_per_step'] and b['cpu_ms_per_step'] else None)
        out['by_layout'][layout] = entry
        print(f'{layout}: RTF {b["rtf"]} -> {a["rtf"]} ({entry["rtf_ratio"]}x), CPU ms/step '
              f'{b["cpu_ms_per_step"]} -> {a["cpu_ms_per_step"]} ({entry["cpu_ratio"]}x)', flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--before', default=BEFORE, help=f'the earlier commit (default {BEFORE})')
    parser.add_argument('--duration', type=float, default=5.0, help='simulated seconds per run (default 5)')
    parser.add_argument('--repeats', type=int, default=2, help='runs of each version and layout (default 2)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    write_json(args.json, run(args.before, args.duration, args.repeats))
    return 0


if __name__ == '__main__':
    sys.exit(main())
