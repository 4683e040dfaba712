"""Runs against an external plant: tracking beside the built-in plant, and the state watchdog's reaction (prints figures).

Usage::

    .venv/bin/python bench/external_plant.py [--duration 20] [--trials 20] [--layout per_node] [--json FILE]

1. Tracking, side by side: S0 in realtime mode with the plant node, then S0 with ``--plant external
   --command-interface float64_multi_array`` against ``hydrosync_hardware_sim`` (the same plant as an
   independent process on its own timer), alternated ``--repeats`` times. Figures: each follower's
   recovery RMSE (RMS error over [t_d, T], from ``hydrosync score``) and the ratio external / built-in
   (target: every follower within 1.5x).
2. The watchdog: one external run in which hardware_sim stops arm 2's joint_states ``--trials`` times
   (0.4 s each, one a second). For each stop, from the recorded bag: the reaction time from the last
   state before the stop (its log time, the arrival) to the first zero command after it (its stamp, the
   period it was sent in), and whether any command in between ``state_timeout`` plus one period after the
   stop and the states' return was not zero. Figures: median and max reaction, and those minus
   ``state_timeout`` (target: within one control period).

No figure is asserted; a run whose status is not ``completed`` (part 1) or not ``degraded`` by
follower 2 alone (part 2) is reported as such.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import S0, machine, now_iso, scenario, write_json  # noqa: E402

STATE_TIMEOUT = 0.1
SILENCE = 0.4  # [s] each stop of arm 2's states


def _hardware_run(sc: Any, out: Path, *, interface: str, silence: str, layout: str) -> tuple[Any, dict[str, Any]]:
    """A realtime run of ``sc`` against hardware_sim started on its own beforehand (stopped afterwards)."""
    from hydro_sync_nodes.nodes.system import ProcessGroup, free_domain_id, ros_env, run_system

    config = out.parent / f'{out.name}.hardware.yaml'
    config.write_text(sc.resolved_yaml())
    report = out.parent / f'{out.name}.hardware.json'
    domain = free_domain_id()
    argv = [sys.executable, '-m', 'hydro_sync_nodes.nodes.hardware_sim', '--ros-args', '-p', f'scenario:={config}',
            '-p', f'command_interface:={interface}', '-p', f'report_file:={report}']
    if silence:
        argv += ['-p', f'silence:={silence}']
    with ProcessGroup() as group:
        group.start('hardware_sim', argv, ros_env(domain), out.parent / f'{out.name}.hardware.log')
        result = run_system(sc, out, mode='realtime', domain_id=domain, plant='external', command_interface=interface,
                            layout=layout, startup_timeout=60.0, stall_timeout=10.0, timeout=90.0 + 3.0 * sc.duration)
    return result, json.loads(report.read_text())


def _recovery(bag: Path) -> list[float]:
    from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag
    from hydro_sync_nodes.evaluation.scoring.score import score_trace

    score = score_trace(trace_from_bag(bag))
    return [float(s.rmse_recovery) for _, s in sorted(score.followers.items())]


def tracking(duration: float, repeats: int, layout: str, work: Path) -> dict[str, Any]:
    from hydro_sync_nodes.nodes.system import run_system

    sc = scenario(S0, duration=duration, hardware={'state_timeout': STATE_TIMEOUT})
    rows = []
    for r in range(repeats):
        for kind in ('built_in', 'external'):
            out = work / f'{kind}_{r}'
            if kind == 'built_in':
                result = run_system(sc, out, mode='realtime', layout=layout, startup_timeout=60.0, stall_timeout=10.0,
                                    timeout=90.0 + 3.0 * duration)
            else:
                result, _ = _hardware_run(sc, out, interface='float64_multi_array', silence='', layout=layout)
            rec = _recovery(result.bag)
            rows.append({'kind': kind, 'repeat': r, 'status': result.status, 'rmse_recovery': rec})
            print(f'  {kind:>8} #{r}: status {result.status}; recovery RMSE per follower '
                  f'{", ".join(f"{v:.5f}" for v in rec)}', flush=True)
    built = np.array([row['rmse_recovery'] for row in rows if row['kind'] == 'built_in'])
    ext = np.array([row['rmse_recovery'] for row in rows if row['kind'] == 'external'])
    ratio = ext.mean(axis=0) / built.mean(axis=0)
    print(f'  recovery RMSE external / built-in per follower: {", ".join(f"{v:.3f}" for v in ratio)} '
          f'(worst {ratio.max():.3f}; target <= 1.5)')
    return {'duration': duration, 'repeats': repeats, 'layout': layout, 'runs': rows,
            'ratio_per_follower': ratio.tolist(), 'ratio_worst': float(ratio.max())}


def watchdog(trials: int, layout: str, work: Path) -> dict[str, Any]:
    from hydro_sync_nodes.bag import read_run

    starts = [1.0 + k for k in range(trials)]
    duration = starts[-1] + 1.5
    sc = scenario(S0, duration=duration, hardware={'state_timeout': STATE_TIMEOUT})
    silence = ','.join(f'2:{t:g}:{t + SILENCE:g}' for t in starts)
    result, _ = _hardware_run(sc, work / 'watchdog', interface='float64_multi_array', silence=silence, layout=layout)
    run = read_run(result.bag)
    logs = np.sort(run.followers[1].joint_states.log_times_ns)
    gaps = np.flatnonzero(np.diff(logs) > 0.5 * SILENCE * 1e9)
    cmd = run.followers[1].command
    u = cmd.effort[:, 0]
    reactions, violations = [], 0
    for g in gaps:
        stopped, resumed = int(logs[g]), int(logs[g + 1])
        zero = np.flatnonzero((cmd.stamps_ns > stopped) & (u == 0.0))
        if zero.size:
            reactions.append((int(cmd.stamps_ns[zero[0]]) - stopped) / 1e9)
        window = (cmd.stamps_ns >= stopped + STATE_TIMEOUT * 1e9 + sc.dt_ns) & (cmd.stamps_ns < resumed - 20_000_000)
        violations += int(np.count_nonzero(u[window] != 0.0))
    r = np.array(reactions)
    figures = {'trials': trials, 'stops_found': int(gaps.size), 'status': result.status,
               'state_timeout': STATE_TIMEOUT, 'dt': sc.dt,
               'reaction_s': {'median': float(np.median(r)), 'max': float(r.max()), 'min': float(r.min())} if r.size
               else None,
               'nonzero_commands_while_stale': violations}
    if r.size:
        print(f'  {gaps.size} stops of {trials}: reaction (last state -> first zero command) median '
              f'{np.median(r) * 1e3:.2f} ms, max {r.max() * 1e3:.2f} ms; beyond state_timeout: median '
              f'{(np.median(r) - STATE_TIMEOUT) * 1e3:.2f} ms, max {(r.max() - STATE_TIMEOUT) * 1e3:.2f} ms '
              f'(one period: {sc.dt * 1e3:g} ms); non-zero commands while stale: {violations}')
    print(f'  status: {result.status[:160]}')
    return figures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=20.0, help='tracking runs [s] (default 20)')
    ap.add_argument('--repeats', type=int, default=1, help='built-in / external pairs (default 1)')
    ap.add_argument('--trials', type=int, default=20, help='stops of the state stream (default 20)')
    ap.add_argument('--layout', default='per_node', choices=('per_node', 'followers', 'control'))
    ap.add_argument('--json', type=Path, help='write the figures here')
    args = ap.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix='hydrosync_external_'))
    try:
        print(f'tracking, S0 {args.duration:g} s, layout {args.layout}:', flush=True)
        track = tracking(args.duration, args.repeats, args.layout, work)
        print(f'watchdog, {args.trials} stops:', flush=True)
        dog = watchdog(args.trials, args.layout, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    write_json(args.json, {'date': now_iso(), 'machine': machine(), 'tracking': track, 'watchdog': dog})
    return 0


if __name__ == '__main__':
    sys.exit(main())
