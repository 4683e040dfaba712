"""Lockstep speed of the whole distributed system on S0, against the echo ceiling (prints figures).

Usage::

    .venv/bin/python bench/lockstep_system.py [--duration 5] [--ceiling STEPS_PER_S] [--json FILE]

Runs ``config/scenarios/s0_step_disturbances.yaml`` (3 followers, 1 kHz) with
:func:`hydro_sync_nodes.nodes.system.run_system` in lockstep mode for ``--duration`` simulated
seconds and reports the plant's real-time factor (sim time over the wall time of the run phase,
start-up excluded), the CPU seconds of every node process, and, given the echo ceiling for
N = 3 (steps per second of ``bench/echo_ceiling.py``), the share of the ceiling reached.
Targets: RTF >= 1.0 and >= 60 % of the ceiling.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import S0, rtf_of, run_distributed, scenario, write_json  # noqa: E402

TARGET_RTF = 1.0
TARGET_CEILING_SHARE = 0.60


def cpu_summary(run: dict[str, Any]) -> dict[str, Any]:
    """CPU seconds per node kind during the run phase (and in total), and cores used while running."""
    cpu = run.get('cpu') or {}
    phase, total = cpu.get('run_phase_s') or {}, cpu.get('total_s') or {}
    wall = float((run.get('plant') or {}).get('wall_time') or 0.0)

    def group(table: dict[str, float]) -> dict[str, float]:
        out = {k: table[k] for k in ('plant', 'leader', 'recorder', 'control') if k in table}
        f = [v for k, v in table.items() if k.startswith('follower')]  # follower_<i> or followers_<a>-<b>
        if f:
            out['followers_sum'] = round(sum(f), 3)
            out['follower_mean'] = round(sum(f) / len(f), 3)
        out['all'] = round(sum(table.values()), 3)
        return out

    out: dict[str, Any] = {'run_phase_s': group(phase) if phase else {}, 'total_s': group(total) if total else {}}
    if phase and wall > 0:
        out['cores_used'] = round(sum(phase.values()) / wall, 2)
        out['per_process_share_of_core'] = {k: round(v / wall, 3) for k, v in sorted(phase.items())}
        out['per_process_s'] = {k: round(v, 3) for k, v in sorted(phase.items())}
    return out


def run(duration: float = 5.0, ceiling_steps_per_s: float | None = None, out_dir: Path | None = None,
        followers_per_process: int = 1, layout: str = 'per_node') -> dict[str, Any]:
    sc = scenario(S0, duration=duration)
    base = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix='hydro_lockstep_'))
    r = run_distributed(sc, base / f'lockstep_s0_{layout}_{followers_per_process}',
                        followers_per_process=followers_per_process, layout=layout)
    rtf = rtf_of(r)
    out: dict[str, Any] = {'scenario': 'S0', 'n_followers': sc.n_followers, 'dt_s': sc.dt, 'duration_s': duration,
                           'followers_per_process': followers_per_process, 'layout': layout,
                           'ok': r['ok'], 'status': r['status'], 'problems': r['problems'], 'rtf': rtf,
                           'steps_per_s': round(rtf / sc.dt, 1) if rtf else None,
                           'wall_run_s': (r['plant'] or {}).get('wall_time'), 'wall_total_s': r['wall_total_s'],
                           'latency_ms': (r['plant'] or {}).get('latency_ms'), 'cpu': cpu_summary(r),
                           'target_rtf': TARGET_RTF, 'target_ceiling_share': TARGET_CEILING_SHARE, 'raw': r}
    if ceiling_steps_per_s and rtf:
        out['ceiling_steps_per_s'] = ceiling_steps_per_s
        out['ceiling_share'] = round(out['steps_per_s'] / ceiling_steps_per_s, 4)
    share = f', {100 * out["ceiling_share"]:.0f} % of the echo ceiling' if 'ceiling_share' in out else ''
    per = '' if followers_per_process == 1 else f', {followers_per_process} per process'
    per += '' if layout == 'per_node' else f', layout {layout}'
    print(f'lockstep S0 ({sc.n_followers} followers{per}, {sc.dt * 1e3:g} ms, {duration:g} s): {r["status"]}; '
          f'RTF {rtf} ({out["steps_per_s"]} steps/s){share}; CPU {out["cpu"].get("run_phase_s")}', flush=True)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=5.0, help='simulated seconds (default 5)')
    parser.add_argument('--ceiling', type=float, help='echo ceiling for N = 3 [steps/s] (bench/echo_ceiling.py)')
    parser.add_argument('--out', type=Path, help='directory for the bag and run files (default: a temporary one)')
    parser.add_argument('--followers-per-process', type=int, default=1, metavar='K',
                        help='followers per process (default 1)')
    parser.add_argument('--layout', choices=('per_node', 'followers', 'control'), default='per_node',
                        help='which nodes share a process (default per_node)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    write_json(args.json, run(args.duration, args.ceiling, args.out, args.followers_per_process, args.layout))
    return 0


if __name__ == '__main__':
    sys.exit(main())
