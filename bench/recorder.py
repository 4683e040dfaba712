"""Recorder throughput and losses in a lockstep run, and the bag writer's own ceiling (prints figures).

Usage::

    .venv/bin/python bench/recorder.py [--duration 5] [--json FILE]

From a lockstep run of S0 (``bench/lockstep_system.py``): messages the recorder wrote per
second of the run phase, messages it missed (every topic of a completed lockstep run must hold
one message per step: target 0 dropped), and the recorder process's CPU share.

The system cannot run without its recorder (the plant waits for it at start-up and paces
itself on its progress, ``recorder_window``), so the recorder's cost on the RTF cannot be
taken as the difference of two runs. Instead the writer's ceiling is measured offline: the
messages of an S0 bag, written again with :class:`hydro_sync_nodes.bag.writer.BagWriter`
one ``write`` call per message (what the recorder node does) and with ``write_many``.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import S0, scenario, write_json  # noqa: E402

TARGET_DROPPED = 0


def from_run(run: dict[str, Any]) -> dict[str, Any]:
    """Recorder figures of one lockstep run (``lockstep_system.run(...)['raw']``)."""
    plant = run.get('plant') or {}
    recorded = run.get('recorded') or {}
    steps = int(plant.get('steps') or 0)
    from hydro_sync_nodes.contract import TOPIC_VIZ
    from hydro_sync_nodes.engine.viz import viz_steps

    # lockstep and completed: one message per step on every topic, the markers every viz_every steps (S0: dt 1 ms)
    expected = {t: (len(viz_steps(steps, 1_000_000)) if t == TOPIC_VIZ else steps) for t in recorded}
    dropped = sum(max(0, expected[t] - int(n)) for t, n in recorded.items())
    total = sum(int(n) for n in recorded.values())
    wall = float(plant.get('wall_time') or 0.0)
    cpu = ((run.get('cpu') or {}).get('run_phase_s') or {}).get('recorder')
    return {'topics': len(recorded), 'recorded': total, 'expected': sum(expected.values()), 'dropped': dropped,
            'msg_per_s': round(total / wall, 0) if wall else None, 'run_wall_s': wall,
            'recorder_cpu_s': cpu, 'recorder_core_share': round(cpu / wall, 3) if cpu and wall else None,
            'status': run.get('status'), 'target_dropped': TARGET_DROPPED}


def writer_ceiling(duration: float = 5.0) -> dict[str, Any]:
    """Messages per second of ``BagWriter.write`` (one call each) and ``write_many`` on S0's messages."""
    from rosbags.rosbag2 import Reader

    from hydro_sync_nodes.bag import jazzy_typestore, write_run
    from hydro_sync_nodes.bag.writer import BagWriter
    from hydro_sync_nodes.engine.simulate import simulate

    tmp = Path(tempfile.mkdtemp(prefix='hydro_writer_'))
    try:
        src = tmp / 'src'
        write_run(simulate(scenario(S0, duration=duration)), src)
        topics: dict[str, str] = {}
        msgs: list[tuple[str, int, bytes]] = []
        with Reader(src) as reader:
            for c in reader.connections:
                topics[c.topic] = c.msgtype
            for c, stamp, raw in reader.messages():
                msgs.append((c.topic, stamp, bytes(raw)))
        ts = jazzy_typestore()
        out: dict[str, Any] = {'messages': len(msgs), 'topics': len(topics), 'duration_s': duration}
        for label in ('write', 'write_many'):
            path = tmp / label
            bag = BagWriter(path, typestore=ts)
            bag.open()
            ids = {t: bag.add_topic(t, m) for t, m in topics.items()}
            cids = [ids[t] for t, _, _ in msgs]
            t0 = time.perf_counter()
            if label == 'write':
                w = bag.write
                for cid, (_, stamp, raw) in zip(cids, msgs):
                    w(cid, stamp, raw)
            else:
                bag.write_many(cids, [s for _, s, _ in msgs], [r for _, _, r in msgs])
            bag.close()
            dt = time.perf_counter() - t0
            out[label] = {'seconds': round(dt, 3), 'msg_per_s': round(len(msgs) / dt, 0)}
            shutil.rmtree(path, ignore_errors=True)
        steps_per_s = duration / 0.001
        out['messages_per_step'] = round(len(msgs) / steps_per_s, 2)
        out['write_core_share_at_1kHz'] = round(out['messages_per_step'] * 1000 / out['write']['msg_per_s'], 3)
        print(f'bag writer on {len(msgs):,} S0 messages: write {out["write"]["msg_per_s"]:,.0f} msg/s, write_many '
              f'{out["write_many"]["msg_per_s"]:,.0f} msg/s; at 1 kHz real time the per-message path needs '
              f'{100 * out["write_core_share_at_1kHz"]:.1f} % of a core', flush=True)
        return out
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=5.0, help='simulated seconds of the runs (default 5)')
    parser.add_argument('--offline-only', action='store_true', help='only the writer ceiling (no ROS processes)')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    payload: dict[str, Any] = {'writer_ceiling': writer_ceiling(args.duration)}
    if not args.offline_only:
        from lockstep_system import run as lockstep_run

        run = lockstep_run(args.duration)['raw']
        payload['from_run'] = from_run(run)
        print(f'recorder in a lockstep run: {payload["from_run"]}')
    payload['without_recorder'] = 'not possible: the plant waits for the recorder at start-up and paces on it'
    write_json(args.json, payload)
    return 0


if __name__ == '__main__':
    sys.exit(main())
