"""Lockstep speed against the number of followers, on a chain and on an all-to-all graph (prints figures).

Usage::

    .venv/bin/python bench/scale.py [--followers 3 10] [--topologies chain all_to_all] [--json FILE]

Each run is S0 with N followers on a preset topology (``chain``: follower 1 pinned;
``all_to_all``: every follower pinned), initial positions repeated from S0's, for a short
simulated duration (shorter for larger N). Figures: the plant's real-time factor, the CPU
seconds of every node process during the run phase (``/proc/<pid>/stat``), and the messages
the graph delivers per step (:func:`deliveries_per_step`, from
:mod:`hydro_sync_nodes.nodes.graph_spec`). Target: N = 10 at 1 kHz >= 0.5x real time.

Several follower nodes in one process (one executor, intra-process hops) would need a change
of the node launcher; it is not available yet and is reported as such.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import rtf_of, run_distributed, scaled_scenario, write_json  # noqa: E402
from lockstep_system import cpu_summary  # noqa: E402

TARGET_N10_RTF = 0.5
DURATIONS = {3: 2.0, 10: 1.0, 30: 0.3}
LAYOUT_NOTE = ('layout per_node: a process per node; control: plant, leader and every follower in one process '
               '(one executor, ROS composition style), the recorder apart')


def deliveries_per_step(topology: Any, recording: str = 'direct', layout: str = 'per_node') -> dict[str, int]:
    """Messages per step on the per-step topics: publishers x matched subscriptions, per topic kind.

    ``/clock`` reaches only the leader (no node sets ``use_sim_time``). With direct recording
    (what ``run_system`` uses on one machine) the recorder subscribes to nothing per step, the
    recorder-only topics are not published on DDS, and ``record_link`` counts the messages the
    nodes hand the recorder over its socket instead; ``published`` counts DDS publications.
    Topics between nodes of one process (``layout``) go in-process: ``in_process`` counts those
    deliveries, which are neither DDS publications nor deliveries.
    """
    from hydro_sync_nodes.contract import TOPIC_VIZ, run_topics
    from hydro_sync_nodes.nodes import graph_spec
    from hydro_sync_nodes.nodes.node_set import process_groups

    names = graph_spec.node_names(topology.n)
    group_of = {name: tuple(g) for g in process_groups(topology.n, layout) for name in g}
    local = {g: graph_spec.local_topics(topology, g, recording) for g in set(group_of.values())}
    pubs: dict[str, list[str]] = {}
    subs: dict[str, list[str]] = {}
    for node, eps in graph_spec.system_endpoints(topology, recording).items():
        for e in eps:
            if e.topic in (graph_spec.TOPIC_NODE_STATUS, graph_spec.DIAGNOSTICS, graph_spec.VIZ):
                continue  # not once per step
            if recording == 'direct' and e.direction == 'pub' and graph_spec.recorder_only(e.topic):
                continue  # goes to the recorder's socket only
            (pubs if e.direction == 'pub' else subs).setdefault('/' + e.topic, []).append(node)
    out: dict[str, int] = {}
    published = in_process = 0
    for topic, publishers in pubs.items():
        kind = topic.rsplit('/', 1)[-1] if topic.startswith('/arm_') else topic
        for p in publishers:
            group = group_of[p]
            here = topic[1:] in local[group]
            remote = [s for s in subs.get(topic, []) if not (here and s in group)]
            in_process += len(subs.get(topic, [])) - len(remote)
            if remote:
                published += 1
                out[kind] = out.get(kind, 0) + len(remote)
    out['total'] = sum(out.values())
    out['published'] = published
    out['in_process'] = in_process
    if recording == 'direct':
        out['record_link'] = sum(1 for t in run_topics(topology.n) if t != TOPIC_VIZ)  # one of each per step
    assert set(group_of) == set(names)
    return out


def run(followers: tuple[int, ...] = (3, 10), topologies: tuple[str, ...] = ('chain', 'all_to_all'),
        out_dir: Path | None = None, durations: dict[int, float] | None = None,
        layouts: tuple[str, ...] = ('per_node',)) -> dict[str, Any]:
    base = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix='hydro_scale_'))
    durations = {**DURATIONS, **(durations or {})}
    rows = []
    for layout in layouts:
        for topo in topologies:
            for n in followers:
                duration = durations.get(n, 1.0)
                sc = scaled_scenario(n, topo, duration)
                r = run_distributed(sc, base / f'scale_{layout}_{topo}_{n}', layout=layout)
                rtf = rtf_of(r)
                cpu = cpu_summary(r)
                steps = int((r['plant'] or {}).get('steps') or 0)  # 0: the run failed before its first step
                row = {'layout': layout, 'topology': topo, 'n': n, 'duration_s': duration, 'ok': r['ok'],
                       'status': r['status'], 'problems': r['problems'], 'rtf': rtf,
                       'steps_per_s': round(rtf / sc.dt, 1) if rtf else None,
                       'wall_total_s': r['wall_total_s'], 'cpu': cpu,
                       'cpu_ms_per_step': (round(1e3 * cpu['run_phase_s']['all'] / steps, 3)
                                           if cpu.get('run_phase_s') and steps else None),
                       'deliveries_per_step': deliveries_per_step(sc.topology, layout=layout)}
                rows.append(row)
                print(f'scale {layout:>8} {topo:>10} N={n:>2}: {r["status"]}; RTF {rtf}; '
                      f'run-phase CPU {cpu.get("run_phase_s")}; '
                      f'{row["cpu_ms_per_step"]} CPU ms/step; {row["deliveries_per_step"]["total"]} deliveries/step; '
                      f'wall {r["wall_total_s"]} s', flush=True)
    return {'rows': rows, 'target_n10_rtf': TARGET_N10_RTF, 'layouts': LAYOUT_NOTE}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--followers', type=int, nargs='+', default=[3, 10], help='N values (default 3 10)')
    parser.add_argument('--topologies', nargs='+', default=['chain', 'all_to_all'], choices=('chain', 'all_to_all'))
    parser.add_argument('--out', type=Path, help='directory for the bags and run files (default: a temporary one)')
    parser.add_argument('--layouts', nargs='+', default=['per_node'], choices=('per_node', 'followers', 'control'))
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    args = parser.parse_args()
    write_json(args.json, run(tuple(args.followers), tuple(args.topologies), args.out, layouts=tuple(args.layouts)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
