"""Where a lockstep step spends its time: the plant and one follower under cProfile (prints a summary).

Usage::

    .venv/bin/python bench/profile_nodes.py [--duration 3] [--nodes plant follower_1] [--top 15] [--json FILE]

One lockstep run of S0 in which the named node processes start as ``python -m cProfile -o FILE
-m hydro_sync_nodes.nodes.<kind> ...`` (the bench swaps ``run_system``'s command builder for
the run; the package is unchanged). cProfile writes its file when the node exits normally.
The summary per node: the top functions by own time (``tottime``) and by cumulative time, per
step (microseconds), and the share of the node's profiled time. cProfile slows Python code
down, so the RTF of this run is not a figure; the shares are.
"""
from __future__ import annotations

import argparse
import pstats
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, S0, run_distributed, scenario, write_json  # noqa: E402


def _where(key: tuple[str, int, str]) -> str:
    file, line, func = key
    if file == '~':
        return func  # a builtin, e.g. <method 'publish' of ...>
    p = Path(file)
    parts = p.parts
    if 'site-packages' in parts:
        short = '/'.join(parts[parts.index('site-packages') + 1:])
    else:
        try:
            short = str(p.resolve().relative_to(REPO))
        except ValueError:
            short = p.name
    return f'{short}:{line}({func})'


_STARTUP = ('<frozen ', 'builtins.compile', 'builtins.exec', 'marshal.loads', '_imp.create_dynamic',
            'builtins.__build_class__', '_imp.exec_dynamic', 'posix.stat', 'io.open_code', 'builtins.__import__')
_WRAPPERS = ('<module>', 'run_module', '_run_module_code', '_run_code', 'main_for', '(main)', 'runctx', '(_spin)',
             'spin_until_future_complete', 'spin_once')


def summarize(path: Path, steps: int, top: int = 15) -> dict[str, Any]:
    """Top entries of one cProfile file, start-up (imports) left out, and where the node's wall time went.

    ``breakdown`` (seconds and microseconds per step): ``startup_imports`` (importing modules);
    ``executor`` (own time of the EventsExecutor's spin call: blocking waits for the next
    message, plus the C++ work of taking messages and running timers); ``callbacks`` (Python
    callbacks the executor ran, their publishing included); ``publish`` (rclpy ``publish``
    calls inside them); ``time_source`` (rclpy's ``/clock`` callback of ``use_sim_time``).
    """
    st = pstats.Stats(str(path))
    raw = st.stats  # type: ignore[attr-defined]
    total = st.total_tt  # type: ignore[attr-defined]
    rows = []
    spin_keys = [k for k in raw if 'spin_until_future_complete' in k[2]]
    imports = max([v[3] for k, v in raw.items() if k[2] == '_find_and_load'] or [0.0])
    executor = sum(raw[k][2] for k in spin_keys)
    callbacks = sum(v[3] for k, v in raw.items() if any(s in v[4] for s in spin_keys))
    publish = sum(v[3] for k, v in raw.items() if k[0].endswith('rclpy/publisher.py') and k[2] == 'publish')
    time_source = sum(v[3] for k, v in raw.items() if k[0].endswith('rclpy/time_source.py') and k[2] == 'clock_callback')
    for key, (cc, nc, tt, ct, _callers) in raw.items():
        where = _where(key)
        if any(m in where for m in _STARTUP) or (nc < steps and 'spin' not in where):
            continue  # start-up work, or called too rarely to matter per step
        rows.append({'function': where, 'ncalls': nc, 'tottime_s': round(tt, 4), 'cumtime_s': round(ct, 4),
                     'tot_us_per_step': round(1e6 * tt / steps, 2) if steps else None,
                     'cum_us_per_step': round(1e6 * ct / steps, 2) if steps else None,
                     'tot_share': round(tt / total, 4) if total else None,
                     'cum_share': round(ct / total, 4) if total else None})
    by_tot = sorted(rows, key=lambda r: -r['tottime_s'])[:top]
    by_cum = [r for r in sorted(rows, key=lambda r: -r['cumtime_s'])
              if not any(w in r['function'] for w in _WRAPPERS)][:top]
    parts = {'startup_imports': imports, 'executor': executor, 'callbacks': callbacks, 'publish': publish,
             'time_source': time_source, 'total': total}
    breakdown = {k: {'s': round(v, 3), 'us_per_step': round(1e6 * v / steps, 1) if steps else None,
                     'share': round(v / total, 4) if total else None} for k, v in parts.items()}
    return {'total_s': round(total, 3), 'steps': steps, 'us_per_step': round(1e6 * total / steps, 1) if steps else None,
            'breakdown': breakdown, 'top_tottime': by_tot, 'top_cumtime': by_cum}


def run(duration: float = 3.0, nodes: tuple[str, ...] = ('plant', 'follower_1'), top: int = 15,
        out_dir: Path | None = None) -> dict[str, Any]:
    base = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix='hydro_profile_'))
    base.mkdir(parents=True, exist_ok=True)
    files = {name: (base / f'{name}.prof').absolute() for name in nodes}
    for f in files.values():
        f.unlink(missing_ok=True)
    sc = scenario(S0, duration=duration)
    r = run_distributed(sc, base / 'profiled', profile=files)
    steps = int((r['plant'] or {}).get('steps') or 0)
    out: dict[str, Any] = {'scenario': 'S0', 'duration_s': duration, 'status': r['status'], 'steps': steps,
                           'rtf_under_profiler': (r['plant'] or {}).get('rtf'), 'nodes': {}}
    for name, f in files.items():
        if not f.exists():
            out['nodes'][name] = {'error': 'no profile written (the process did not exit through cProfile)'}
            continue
        s = summarize(f, steps, top)
        out['nodes'][name] = s
        b = s['breakdown']
        print(f'{name}: {s["total_s"]} s profiled; per step: callbacks {b["callbacks"]["us_per_step"]} us (publish '
              f'{b["publish"]["us_per_step"]} us, /clock time source {b["time_source"]["us_per_step"]} us), executor '
              f'{b["executor"]["us_per_step"]} us; start-up imports {b["startup_imports"]["s"]} s; top own time:')
        for row in s['top_tottime'][:10]:
            print(f'  {100 * row["tot_share"]:5.1f} %  {row["tot_us_per_step"]:8.1f} us/step  {row["ncalls"]:>8}  '
                  f'{row["function"]}')
        print('  top cumulative:')
        for row in s['top_cumtime'][:10]:
            print(f'  {100 * row["cum_share"]:5.1f} %  {row["cum_us_per_step"]:8.1f} us/step  {row["ncalls"]:>8}  '
                  f'{row["function"]}')
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=3.0, help='simulated seconds (default 3)')
    parser.add_argument('--nodes', nargs='+', default=['plant', 'follower_1'],
                        help='node processes to profile (plant, leader, recorder, follower_<n>)')
    parser.add_argument('--top', type=int, default=15, help='entries per table (default 15)')
    parser.add_argument('--out', type=Path, help='directory for the profiles and the run (default: a temporary one)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the summary as JSON')
    args = parser.parse_args()
    write_json(args.json, run(args.duration, tuple(args.nodes), args.top, args.out))
    return 0


if __name__ == '__main__':
    sys.exit(main())
