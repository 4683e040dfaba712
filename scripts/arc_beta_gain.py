"""B0 with ARC for several bulk-modulus adaptation gains: how often the estimate moves between its
projection bounds, how long it sits at each, where it ends and whether tracking changes.

Usage::

    .venv/bin/python scripts/arc_beta_gain.py [--gains 3 3e-2 3e-3 3e-4 3e-6] [--duration 8] [--jobs N]

Prints a Markdown table (the one in docs/conventions.md, "The ARC bulk-modulus gain").
"""
from __future__ import annotations

import argparse
import copy
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

B0 = Path(__file__).resolve().parents[1] / 'config' / 'scenarios' / 'b0_arc_arm.yaml'


def run(case: tuple[str, dict, float]) -> str:
    from hydro_sync_nodes.engine.scenario import _load_with_bases, scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate
    from hydro_sync_nodes.evaluation.scoring.arc_estimates import arc_estimates, arc_truth
    from hydro_sync_nodes.evaluation.scoring.trace import trace_from_runlog

    label, params, duration = case
    data = copy.deepcopy(_load_with_bases(B0))
    data['duration'] = duration
    data['controller'] = {'name': 'arc', 'params': params}
    scenario = scenario_from_dict(data, file=str(B0), base_dir=B0.parent)
    log = simulate(scenario)
    trace = trace_from_runlog(log)
    est = arc_estimates(trace, arc_truth(scenario.resolved()))
    beta = {e.name: e for e in est.estimates}['controller beta_e [Pa]']
    err = np.abs(trace.followers[0].position - trace.reference) * 1e3
    late = np.asarray(trace.t) >= 4.0
    late_max = '/'.join(f'{v:.2f}' for v in err[late].max(axis=0)) if late.any() else 'n/a'
    lo, hi = est.beta_time_at
    return (f'| {label} | {est.beta_switches:,} | {100 * hi / est.duration:.0f} % / {100 * lo / est.duration:.0f} % | '
            f'{np.mean(est.series["beta_e"]) / 1e8:.2f} | {beta.at_1s / 1e8:.2f} / {beta.final / 1e8:.2f} | '
            f'{"/".join(f"{v:.2f}" for v in err.max(axis=0))} | {late_max} |')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--gains', type=float, nargs='+', default=[3.0, 3e-2, 3e-3, 3e-4, 3e-6])
    parser.add_argument('--duration', type=float, default=8.0)
    parser.add_argument('--jobs', type=int, default=None)
    args = parser.parse_args()
    cases = [(f'{g:g}', {'Gamma': [1.0, 100.0, 20.0, 1.0, g]}, args.duration) for g in args.gains]
    cases.append(('in Pa (`beta_scale: 1`, 3)', {'beta_scale': 1.0, 'Gamma': [1.0, 100.0, 20.0, 1.0, 3.0]},
                  args.duration))
    print('| Gamma[4] (normalized) | bound-to-bound switches | time at 5e8 / 1e8 Pa | mean [1e8 Pa] | '
          'at 1 s / end [1e8 Pa] | peak \\|e\\| [mrad] | max \\|e\\| after 4 s [mrad] |')
    print('|---:|---:|---:|---:|---:|---:|---:|')
    with ProcessPoolExecutor(args.jobs) as pool:
        for line in pool.map(run, cases):
            print(line, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
