"""Fault detection and recovery times of the distributed system, measured into ``docs/reliability.md``.

Usage::

    .venv/bin/python bench/faults.py [--repeat 3] [--out runs/faults] [--doc docs/reliability.md]

Each trial is a realtime run of S0 (3 followers, 100 Hz control, the plant integrating at 1 kHz
inside) with one fault injected: a follower SIGKILLed; a follower SIGKILLed and a new process
started for it; the leader SIGKILLed; and, where network namespaces are available, a
follower's host link cut for 3 s and restored (every node on its own emulated host, see
:mod:`hydro_sync_nodes.nodes.netlab`). Times are taken from the wall-clock stamps of the
nodes' log lines against the moment the fault was injected. The figures go to
``<out>/faults.json`` and replace the part of the doc between the ``faults:begin`` and
``faults:end`` markers. Nothing here asserts a timing (the tests check behaviour).
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _common  # noqa: E402

from hydro_sync_nodes.nodes import netlab  # noqa: E402
from hydro_sync_nodes.nodes.qos import LIVELINESS_LEASE, stream_deadline  # noqa: E402
from hydro_sync_nodes.nodes.system import ProcessGroup, clean_stale_shm, run_system  # noqa: E402

BEGIN, END = '<!-- faults:begin -->', '<!-- faults:end -->'
DT = 0.01
LOG_LINE = re.compile(r'^\[(\w+)\] \[(\d+\.\d+)\] \[([^\]]+)\]: (.*)$')


def _scenario(duration: float):
    return _common.scenario(_common.S0, duration=duration, dt=DT, integrator__substeps=10)


def log_times(path: Path, needle: str) -> list[float]:
    """Wall-clock stamps [s since the epoch] of the lines of a node log that contain ``needle``."""
    out = []
    try:
        lines = path.read_text(errors='replace').splitlines()
    except OSError:
        return out
    for line in lines:
        m = LOG_LINE.match(line)
        if m and needle in m.group(4):
            out.append(float(m.group(2)))
    return out


def _first_after(path: Path, needle: str, t0: float) -> float | None:
    later = [t - t0 for t in log_times(path, needle) if t >= t0]
    return round(later[0], 4) if later else None


def _status(run_dir: Path) -> dict[str, Any]:
    try:
        return json.loads((run_dir / 'status.json').read_text())
    except (OSError, ValueError):
        return {}


def _sim_time(run_dir: Path) -> float:
    return float(_status(run_dir).get('sim_time', 0.0) or 0.0)


def _when(run_dir: Path, sim_time: float, timeout: float = 60.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if _sim_time(run_dir) >= sim_time:
            return True
        time.sleep(0.005)
    return False


def _node(group: ProcessGroup, name: str):
    return next(p for p in group.procs if p.name == name)


def _run(work: Path, duration: float, inject: Callable[[ProcessGroup, Path, dict], None], **kwargs: Any):
    out = work / 'bag'
    run_dir = work / 'bag.run'
    events: dict[str, Any] = {}

    def started(group: ProcessGroup) -> None:
        threading.Thread(target=inject, args=(group, run_dir, events), daemon=True).start()

    result = run_system(_scenario(duration), out, mode='realtime', startup_timeout=60.0, stall_timeout=10.0,
                        on_started=started, **kwargs)
    return result, events


def trial_follower_kill(work: Path) -> dict[str, Any]:
    def inject(group, run_dir, ev):
        if _when(run_dir, 2.0):
            os.killpg(_node(group, 'follower_2').popen.pid, signal.SIGKILL)
            ev['t'] = time.time()

    result, ev = _run(work, 6.0, inject)
    plant = result.run_dir / 'plant.log'
    return {'status': result.status,
            'deadline_s': _first_after(plant, 'follower 2: no command within the deadline', ev.get('t', 0.0)),
            'liveliness_s': _first_after(plant, 'follower 2 lost (liveliness)', ev.get('t', 0.0))}


def trial_follower_restart(work: Path) -> dict[str, Any]:
    def inject(group, run_dir, ev):
        if not _when(run_dir, 2.0):
            return
        proc = _node(group, 'follower_2')
        os.killpg(proc.popen.pid, signal.SIGKILL)
        time.sleep(1.5)  # past its liveliness lease: the plant has declared it lost
        ev['t'] = time.time()
        new = group.start('follower_2_restarted', proc.argv, proc.env, run_dir / 'follower_2_restarted.log')
        new.popen.wait()  # the starting thread must outlive the child (it dies with its parent thread)

    result, ev = _run(work, 12.0, inject)
    plant, new = result.run_dir / 'plant.log', result.run_dir / 'follower_2_restarted.log'
    t0 = ev.get('t', 0.0)
    return {'status': result.status,
            'process_ready_s': _first_after(new, 'ready after', t0),
            'alive_again_s': _first_after(plant, 'follower 2 alive again', t0),
            'commands_again_s': _first_after(plant, 'follower 2: commands again', t0)}


def trial_leader_kill(work: Path) -> dict[str, Any]:
    def inject(group, run_dir, ev):
        if _when(run_dir, 2.0):
            os.killpg(_node(group, 'leader').popen.pid, signal.SIGKILL)
            ev['t'] = time.time()
            ev['sim'] = _sim_time(run_dir)

    result, ev = _run(work, 6.0, inject)
    t0 = ev.get('t', 0.0)
    lost = [_first_after(result.run_dir / f'follower_{i}.log', 'lost the leader (liveliness)', t0) for i in (1, 2, 3)]
    safe = None
    try:
        from hydro_sync_nodes.bag import read_run

        run = read_run(result.bag)
        firsts = []
        for f in run.followers:
            u = f.command.effort[:, 0]
            t = f.command.stamps_ns / 1e9
            moving = [k for k in range(u.size) if u[k] != 0.0]
            last_moving = moving[-1] if moving else -1
            if last_moving + 1 < u.size:
                firsts.append(float(t[last_moving + 1]) - ev['sim'])
        safe = round(max(firsts), 3) if len(firsts) == len(run.followers) else None
    except Exception as exc:  # noqa: BLE001 - a figure is missing, the others stay
        print(f'leader kill: no safe-state figure ({exc})')
    return {'status': result.status, 'liveliness_s': max((x for x in lost if x is not None), default=None),
            'safe_state_sim_s': safe}


def trial_link_cut(work: Path) -> dict[str, Any]:
    with netlab.HostLab(['control', 'arm1', 'arm2', 'arm3']) as lab:
        prefix = {name: lab.prefix('control') for name in ('recorder', 'plant', 'leader')}
        prefix.update({f'follower_{i}': lab.prefix(f'arm{i}') for i in (1, 2, 3)})

        def inject(group, run_dir, ev):
            if not _when(run_dir, 3.0):
                return
            lab.cut('arm2')
            ev['cut'] = time.time()
            time.sleep(3.0)
            lab.restore('arm2')
            ev['restored'] = time.time()

        result, ev = _run(work, 10.0, inject, launch_prefix=prefix, discovery_range='SUBNET', udp_only=True)
    plant, far = result.run_dir / 'plant.log', result.run_dir / 'follower_2.log'
    cut, back = ev.get('cut', 0.0), ev.get('restored', 0.0)
    return {'status': result.status,
            'deadline_s': _first_after(plant, 'follower 2: no command within the deadline', cut),
            'liveliness_s': _first_after(plant, 'follower 2 lost (liveliness)', cut),
            'far_side_lost_plant_s': _first_after(far, 'lost the plant (liveliness)', cut),
            'alive_again_s': _first_after(plant, 'follower 2 alive again', back),
            'commands_again_s': _first_after(plant, 'follower 2: commands again', back)}


TRIALS: dict[str, Callable[[Path], dict[str, Any]]] = {
    'follower_kill': trial_follower_kill,
    'follower_restart': trial_follower_restart,
    'leader_kill': trial_leader_kill,
    'link_cut': trial_link_cut,
}


def summarize(values: list[float | None]) -> dict[str, Any]:
    got = [v for v in values if v is not None]
    if not got:
        return {'n': 0, 'missing': len(values)}
    return {'n': len(got), 'missing': len(values) - len(got), 'median': round(statistics.median(got), 3),
            'min': round(min(got), 3), 'max': round(max(got), 3)}


ROWS = [  # (trial, key, what)
    ('follower_kill', 'deadline_s', 'follower SIGKILLed: the plant misses its command deadline and centres the valve'),
    ('follower_kill', 'liveliness_s', 'follower SIGKILLed: the plant declares it lost (liveliness)'),
    ('follower_restart', 'process_ready_s', 'follower restarted: the new process has matched every endpoint and logs ready (from its start)'),
    ('follower_restart', 'alive_again_s', 'follower restarted: the plant sees it alive again (from its start)'),
    ('follower_restart', 'commands_again_s', 'follower restarted: its commands are integrated again (from its start)'),
    ('leader_kill', 'liveliness_s', 'leader SIGKILLed: the last pinned follower notices (liveliness)'),
    ('leader_kill', 'safe_state_sim_s', 'leader SIGKILLed: every follower commands the safe state (sim time)'),
    ('link_cut', 'deadline_s', 'host link cut: the plant misses the command deadline and centres the valve'),
    ('link_cut', 'liveliness_s', 'host link cut: the plant declares the follower lost (liveliness)'),
    ('link_cut', 'far_side_lost_plant_s', 'host link cut: the cut-off follower declares the plant lost'),
    ('link_cut', 'alive_again_s', 'link restored: the plant sees the follower alive again (from the restore)'),
    ('link_cut', 'commands_again_s', 'link restored: its commands are integrated again (from the restore)'),
]


def markdown(data: dict[str, Any]) -> str:
    m = data['machine']
    lines = [BEGIN,
             f'Measured by `make faults` (`bench/faults.py`, {data["repeat"]} trials each) on {data["date"]}, '
             f'{m.get("cpu_count", "?")} CPUs ({m.get("cpu_model", "?")}); realtime S0, 100 Hz control; stream deadline '
             f'{data["deadline_s"] * 1000:g} ms (10 periods), liveliness lease {data["lease_s"]:g} s, leader_timeout '
             '1 s. Times from the fault (or the restart / restore) to the node\'s log line, wall clock, '
             'median (min - max) over the trials.',
             '',
             '| event | median [s] | min - max [s] | trials |',
             '|---|---:|---:|---:|']
    for trial, key, what in ROWS:
        if trial not in data['trials']:
            continue
        s = data['summary'][trial][key]
        if s['n'] == 0:
            lines.append(f'| {what} | n/a | | 0 of {s["missing"]} |')
        else:
            lines.append(f'| {what} | {s["median"]:.3f} | {s["min"]:.3f} - {s["max"]:.3f} | '
                         f'{s["n"]} of {s["n"] + s["missing"]} |')
    skipped = data.get('skipped', {})
    for trial, why in skipped.items():
        lines.append('')
        lines.append(f'{trial}: not measured ({why}).')
    lines += ['', 'Run statuses (times and step counts left out):', '']
    for trial, runs in data['trials'].items():
        seen = sorted({re.sub(r'after [0-9]+ complete', 'after ... complete',
                              re.sub(r't = [0-9.]+ s', 't = ... s', r['status'])) for r in runs})
        lines.append(f'- {trial}: ' + '; '.join(f'`{s}`' for s in seen))
    lines.append(END)
    return '\n'.join(lines)


def update_doc(doc: Path, block: str) -> None:
    text = doc.read_text()
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        doc.write_text(head + block + tail)
    else:
        doc.write_text(text.rstrip('\n') + '\n\n## Measured detection and recovery times\n\n' + block + '\n')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3, help='trials per fault (default 3)')
    parser.add_argument('--out', type=Path, default=Path('runs/faults'), help='output directory (default runs/faults)')
    parser.add_argument('--doc', type=Path, default=_common.REPO / 'docs' / 'reliability.md',
                        help='Markdown page whose measured-times block is replaced (default docs/reliability.md)')
    parser.add_argument('--only', nargs='+', choices=list(TRIALS), help='run only these trials')
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error('--repeat must be at least 1')
    args.out.mkdir(parents=True, exist_ok=True)
    names = args.only or list(TRIALS)
    skipped: dict[str, str] = {}
    why = netlab.unavailable()
    if why is not None and 'link_cut' in names:
        names.remove('link_cut')
        skipped['link_cut'] = f'network namespaces are not available: {why}'
    trials: dict[str, list[dict[str, Any]]] = {}
    for name in names:
        trials[name] = []
        for n in range(args.repeat):
            work = Path(tempfile.mkdtemp(prefix=f'hs_{name}_'))
            t = time.monotonic()
            try:
                row = TRIALS[name](work)
            finally:
                clean_stale_shm()
                shutil.rmtree(work, ignore_errors=True)
            row['wall_s'] = round(time.monotonic() - t, 1)
            trials[name].append(row)
            print(f'{name} {n + 1}/{args.repeat}: {row}', flush=True)
    summary = {name: {key: summarize([r.get(key) for r in rows]) for key in rows[0] if key.endswith('_s')}
               for name, rows in trials.items()}
    data = {'date': time.strftime('%Y-%m-%d'), 'machine': _common.machine(), 'repeat': args.repeat,
            'deadline_s': stream_deadline('realtime', DT), 'lease_s': LIVELINESS_LEASE,
            'trials': trials, 'summary': summary, 'skipped': skipped}
    (args.out / 'faults.json').write_text(json.dumps(data, indent=2, sort_keys=True) + '\n')
    update_doc(args.doc, markdown(data))
    print(f'wrote {args.out / "faults.json"} and {args.doc}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
