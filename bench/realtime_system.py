"""Realtime mode of the distributed system: periods on time, state-to-command latency, jitter (prints figures).

Usage::

    .venv/bin/python bench/realtime_system.py [--duration 5] [--json FILE]

Two runs of S0 (3 followers) in ``realtime`` mode, the plant on a steady wall-clock timer:

- 1 kHz control, the plant integrating at 1 kHz (``dt`` 1 ms, 1 sub-step): the target case;
- the same with the three followers in one process (layout ``followers``), and with plant,
  leader and followers in one process (layout ``control``; the recorder apart);
- 200 Hz control with 5 integrator sub-steps (the plant still integrates at 1 kHz): a reference.

Figures come from the run's ``run_stats`` (bag metadata): share of periods on time
(``1 - late_period_share``; target >= 99.5 %), state-to-command latency p50/p99/max (wall time
from publishing ``joint_states`` k to receiving ``command`` k; target p99 <= 1 ms), timer tick
lateness, slipped steps. The plant reports percentiles only, so the jitter histogram is made of
what it publishes while running: about five times a second, the p50/p99/max of the latency and
of the tick lateness over the last 2000 steps. ``bench/echo_ceiling.py --rate 1000`` gives
the full per-step histogram of the bare transport at the same rate.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import S0, run_distributed, scenario, write_json  # noqa: E402
from echo_ceiling import LAT_BINS_MS, histogram, text_histogram  # noqa: E402

TARGET_ON_TIME = 0.995
TARGET_P99_MS = 1.0

CASES = {
    '1kHz': {'dt': 0.001, 'integrator__substeps': 1},
    '1kHz_followers': {'dt': 0.001, 'integrator__substeps': 1},
    '1kHz_control': {'dt': 0.001, 'integrator__substeps': 1},
    '200Hz_x5': {'dt': 0.005, 'integrator__substeps': 5},
}
LAYOUT = {'1kHz_followers': 'followers', '1kHz_control': 'control'}  # which nodes share a process


def one(name: str, duration: float, base: Path) -> dict[str, Any]:
    sc = scenario(S0, duration=duration, **CASES[name])
    samples: list[dict[str, Any]] = []

    def progress(st: dict[str, Any]) -> None:
        if st.get('state') == 'running' and st.get('latency_ms', {}).get('n'):
            samples.append({'steps': st.get('steps'), 'latency_ms': st.get('latency_ms'),
                            'tick_lateness_ms': st.get('tick_lateness_ms')})

    layout = LAYOUT.get(name, 'per_node')
    r = run_distributed(sc, base / f'realtime_{name}', mode='realtime', progress=progress, layout=layout)
    p = r['plant'] or {}
    share = p.get('late_period_share')
    window_p99 = [s['latency_ms']['p99'] for s in samples if s['latency_ms'].get('p99') is not None]
    window_tick_max = [s['tick_lateness_ms']['max'] for s in samples
                       if (s.get('tick_lateness_ms') or {}).get('max') is not None]
    out: dict[str, Any] = {
        'case': name, 'control_hz': round(1.0 / sc.dt), 'substeps': sc.integrator.substeps,
        'layout': layout,
        'plant_hz': round(sc.integrator.substeps / sc.dt), 'n_followers': sc.n_followers, 'duration_s': duration,
        'ok': r['ok'], 'status': r['status'], 'problems': r['problems'],
        'steps': p.get('steps'), 'rtf': p.get('rtf'),
        'late_period_share': share, 'on_time_share': None if share is None else round(1.0 - share, 6),
        'late_per_follower': p.get('late'), 'late_arrivals': p.get('late_arrivals'),
        'slipped_steps': p.get('slipped_steps'), 'deadline_missed': p.get('deadline_missed'),
        'latency_ms': p.get('latency_ms'), 'tick_lateness_ms': p.get('tick_lateness_ms'),
        'followers': r['followers'], 'recorded': r['recorded'],
        'window_samples': samples,
        'hist_window_latency_p99': histogram(window_p99, LAT_BINS_MS),
        'hist_window_tick_lateness_max': histogram(window_tick_max, LAT_BINS_MS),
        'cpu': r['cpu'], 'target_on_time': TARGET_ON_TIME, 'target_p99_ms': TARGET_P99_MS,
    }
    lat = out['latency_ms'] or {}
    print(f'realtime {name} ({out["control_hz"]} Hz control, plant {out["plant_hz"]} Hz): {r["status"]}; on time '
          f'{100 * (out["on_time_share"] or 0):.2f} %; latency p50 {lat.get("p50")} ms p99 {lat.get("p99")} ms max '
          f'{lat.get("max")} ms; tick lateness {out["tick_lateness_ms"]}; slipped {out["slipped_steps"]}', flush=True)
    if window_p99:
        print(f'  latency p99 over 2000-step windows ({len(window_p99)} samples):')
        print(text_histogram(out['hist_window_latency_p99']))
    return out


def run(duration: float = 5.0, out_dir: Path | None = None, cases: tuple[str, ...] = tuple(CASES)) -> dict[str, Any]:
    base = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix='hydro_realtime_'))
    return {'by_case': {name: one(name, duration, base) for name in cases}, 'duration_s': duration}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=5.0, help='simulated (= wall) seconds per run (default 5)')
    parser.add_argument('--cases', nargs='+', choices=tuple(CASES), default=list(CASES))
    parser.add_argument('--out', type=Path, help='directory for the bags and run files (default: a temporary one)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    write_json(args.json, run(args.duration, args.out, tuple(args.cases)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
