"""Ceiling of a lockstep step: a bare plant/follower echo over the system's own transport (prints figures).

Usage::

    .venv/bin/python bench/echo_ceiling.py [--followers 1 3 5 10] [--steps 3000] [--warmup 300] [--json FILE]
    .venv/bin/python bench/echo_ceiling.py --rate 1000 --followers 3 --steps 5000   # timer-driven echo

One "plant" process publishes step k on every ``/arm_<i>/joint_states`` (a ``JointState`` of
S0's layout, header stamp ``k * dt``); N "follower" processes each answer on
``/arm_<i>/command`` with a command stamped k; the plant publishes step k+1 once all N
commands of step k are in. Everything is what the system uses: rclpy's EventsExecutor, the
QoS profiles of :mod:`hydro_sync_nodes.nodes.qos` (``stream`` offered, ``stream_in``
requested), raw CDR bytes laid out by :mod:`hydro_sync_nodes.nodes.wire`, the run's Fast DDS
profile, a fresh ``ROS_DOMAIN_ID`` with discovery on this host only. No controller, no plant
model, no recorder, no leader, no neighbour exchange: steps per second of this echo are the
most a lockstep step of the system can reach here with N followers.

With ``--rate HZ`` the plant publishes on a steady 1/HZ timer instead (it does not wait), and
the figures are the tick lateness and the publish-to-last-command latency per step, as a
histogram: the transport's own jitter at that rate.

Every process is stopped at the end, also on errors and Ctrl-C.
"""
from __future__ import annotations

import argparse
import json
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from hydro_sync_nodes.nodes.teardown import exit_if_teardown_hangs

_HERE = Path(__file__).resolve()
LAT_BINS_MS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, float('inf'))


def histogram(values_ms: np.ndarray, edges: tuple[float, ...] = LAT_BINS_MS) -> list[dict[str, Any]]:
    """Counts of ``values_ms`` in ``[edges[i], edges[i+1])`` as JSON-ready rows."""
    v = np.asarray(values_ms, dtype=float)
    v = v[np.isfinite(v)]
    rows = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        n = int(np.count_nonzero((v >= lo) & (v < hi)))
        rows.append({'lo_ms': lo, 'hi_ms': None if hi == float('inf') else hi, 'count': n,
                     'share': round(n / v.size, 6) if v.size else 0.0})
    return rows


def text_histogram(rows: list[dict[str, Any]], width: int = 40) -> str:
    peak = max([r['count'] for r in rows] + [1])
    lines = []
    for r in rows:
        label = f'{r["lo_ms"]:g}-{r["hi_ms"]:g} ms' if r['hi_ms'] is not None else f'>= {r["lo_ms"]:g} ms'
        bar = '#' * int(round(width * r['count'] / peak))
        lines.append(f'  {label:>14} {r["count"]:>8} {100 * r["share"]:6.2f} % {bar}')
    return '\n'.join(lines)


def percentiles_ms(values_ns: np.ndarray) -> dict[str, float | int | None]:
    v = np.asarray(values_ns, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {'n': 0, 'p50': None, 'p99': None, 'max': None}
    p50, p99 = np.percentile(v, [50.0, 99.0])
    return {'n': int(v.size), 'p50': round(p50 / 1e6, 4), 'p99': round(p99 / 1e6, 4), 'max': round(v.max() / 1e6, 4)}


# --------------------------------------------------------------------------- the two roles (child processes)

def _layouts(n: int):
    """Per arm: the ``joint_states`` and ``command`` wires of S0's plant kind."""
    from hydro_sync_nodes.contract import joint_name
    from hydro_sync_nodes.engine.scenario import load_scenario
    from hydro_sync_nodes.nodes.wire import joint_state_wire

    plant = load_scenario(_HERE.parents[1] / 'config' / 'scenarios' / 's0_step_disturbances.yaml').true_plant(0)
    out = []
    for i in range(n):
        measured = [joint_name(i, j) for j in plant.joint_names] + [joint_name(i, e) for e in plant.extra_names]
        js = joint_state_wire(measured, len(measured), len(measured), 0)
        cmd = joint_state_wire([joint_name(i, u) for u in plant.input_names], 0, 0, plant.n_inputs)
        out.append((js, cmd))
    return out


def _spin(executor: Any, future: Any, limit: float) -> bool:
    import rclpy

    end = time.monotonic() + limit
    while not future.done() and rclpy.ok() and time.monotonic() < end:
        executor.spin_until_future_complete(future, timeout_sec=1.0)
    return future.done()


def _role_plant(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future
    from sensor_msgs.msg import JointState

    from hydro_sync_nodes.contract import arm_topic
    from hydro_sync_nodes.nodes.qos import profile, to_rclpy
    from hydro_sync_nodes.nodes.wire import stamp_ns

    n, dt = args.n, args.dt
    dt_ns = int(round(dt * 1e9))
    mode = 'realtime' if args.rate else 'lockstep'
    total = args.warmup + args.steps
    wires = _layouts(n)
    rclpy.init()
    node = Node('echo_plant', start_parameter_services=False)
    steady = Clock(clock_type=ClockType.STEADY_TIME)
    q_out, q_in = to_rclpy(profile('stream', mode, dt)), to_rclpy(profile('stream_in', mode, dt))
    pubs = [node.create_publisher(JointState, arm_topic(i, 'joint_states'), q_out) for i in range(n)]
    t_pub = np.zeros(total, dtype=np.int64)
    t_done = np.zeros(total, dtype=np.int64)
    tick_late = np.zeros(total, dtype=np.int64)
    replies: dict[int, int] = {}
    done = Future()
    state = {'bad': 0, 'ready_checks': 0, 'next': 0, 't0': 0}

    def publish(k: int) -> None:
        stamp = k * dt_ns
        t_pub[k] = time.perf_counter_ns()
        for i, (js, _) in enumerate(wires):
            js.fields['position'][:] = 0.001 * k
            js.set_stamp(stamp)
            pubs[i].publish(js.pack())

    def on_command(i: int, data: bytes) -> None:
        cmd = wires[i][1]
        k = stamp_ns(data) // dt_ns
        if not cmd.matches(data) or not 0 <= k < total:
            state['bad'] += 1
            return
        cmd.read(data, 'effort')
        c = replies.get(k, 0) + 1
        if c < n:
            replies[k] = c
            return
        replies.pop(k, None)
        t_done[k] = time.perf_counter_ns()
        if k + 1 >= total:
            done.set_result(True)
        elif not args.rate:
            publish(k + 1)

    subs = [node.create_subscription(JointState, arm_topic(i, 'command'), lambda d, i=i: on_command(i, d), q_in,
                                     raw=True) for i in range(n)]

    def on_tick() -> None:  # like the realtime plant: every step whose time has come, at most 5 per tick
        now = time.monotonic_ns()
        due = (now - state['t0']) // dt_ns
        for _ in range(5):
            k = state['next']
            if k >= total or due < k:
                return
            tick_late[k] = now - (state['t0'] + k * dt_ns)
            state['next'] = k + 1
            publish(k)
            if k + 1 == total:
                end_soon()

    def end_soon() -> None:  # the last step is out: give its replies 0.5 s, then end (a lost reply is counted)
        def end() -> None:
            if not done.done():
                done.set_result(False)
        state['end_timer'] = node.create_timer(0.5, end, clock=steady)

    def check_ready() -> None:
        matched = all(p.get_subscription_count() >= 1 for p in pubs) and all(s.get_publisher_count() >= 1
                                                                           for s in subs)
        if matched:
            state['ready_checks'] += 1
        if state['ready_checks'] == 10:  # matched for 0.2 s: the other side has matched too
            ready_timer.cancel()
            if args.rate:
                state['t0'] = time.monotonic_ns()
                node.create_timer(dt, on_tick, clock=steady)
            else:
                publish(0)

    ready_timer = node.create_timer(0.02, check_ready, clock=steady)
    executor = EventsExecutor()
    executor.add_node(node)
    finished = _spin(executor, done, args.timeout)
    if args.rate and not finished:
        finished = state['next'] >= total  # some replies of the last steps may be missing
    usage = resource.getrusage(resource.RUSAGE_SELF)
    m = slice(args.warmup, total)
    result: dict[str, Any] = {'n': n, 'dt_s': dt, 'steps': args.steps, 'warmup': args.warmup, 'finished': finished,
                              'bad_messages': state['bad'], 'plant_cpu_s': round(usage.ru_utime + usage.ru_stime, 3)}
    done_m, pub_m = t_done[m], t_pub[m]
    lat = np.where(done_m > 0, done_m - pub_m, np.nan).astype(float)
    result['step_latency_ms'] = percentiles_ms(lat)
    if not args.rate and finished:
        span = (t_done[total - 1] - t_done[args.warmup - 1]) / 1e9 if args.warmup else (t_done[-1] - t_pub[0]) / 1e9
        result['wall_s'] = round(span, 4)
        result['steps_per_s'] = round(args.steps / span, 1)
        result['rtf_at_dt'] = round(args.steps * dt / span, 4)
    if args.rate:
        result['rate_hz'] = args.rate
        result['missing_replies'] = int(np.count_nonzero(done_m == 0))
        result['tick_lateness_ms'] = percentiles_ms(tick_late[m].astype(float))
        result['latency_hist'] = histogram(lat / 1e6)
        result['tick_lateness_hist'] = histogram(tick_late[m] / 1e6)
        result['late_share_over_period'] = round(float(np.mean(~(lat <= dt_ns))), 6)
    Path(args.result).write_text(json.dumps(result))
    exit_if_teardown_hangs(0 if finished else 1)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if finished else 1


def _role_follower(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future
    from sensor_msgs.msg import JointState

    from hydro_sync_nodes.contract import arm_topic
    from hydro_sync_nodes.nodes.qos import profile, to_rclpy
    from hydro_sync_nodes.nodes.wire import stamp_ns

    i, dt = args.index, args.dt
    dt_ns = int(round(dt * 1e9))
    mode = 'realtime' if args.rate else 'lockstep'
    last = args.warmup + args.steps - 1
    js, cmd = _layouts(i + 1)[i]
    rclpy.init()
    node = Node(f'echo_follower_{i + 1}', start_parameter_services=False)
    pub = node.create_publisher(JointState, arm_topic(i, 'command'), to_rclpy(profile('stream', mode, dt)))
    done = Future()
    effort = cmd.fields['effort']

    def on_state(data: bytes) -> None:
        k = stamp_ns(data) // dt_ns
        if not js.matches(data):
            return
        pos = js.read(data, 'position')
        effort[:] = -pos[0]
        cmd.set_stamp(k * dt_ns)
        pub.publish(cmd.pack())
        if k >= last and not done.done():
            done.set_result(True)

    node.create_subscription(JointState, arm_topic(i, 'joint_states'), on_state,
                             to_rclpy(profile('stream_in', mode, dt)), raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    _spin(executor, done, args.timeout)
    pub.wait_for_all_acked(Duration(seconds=2.0))
    exit_if_teardown_hangs(0)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# --------------------------------------------------------------------------- driver

def measure(n: int, *, steps: int = 3000, warmup: int = 300, dt: float = 0.001, rate: float = 0.0,
            timeout: float = 120.0) -> dict[str, Any]:
    """One echo with ``n`` follower processes; returns the plant's figures (``error`` set if it failed)."""
    from hydro_sync_nodes.nodes.system import FASTDDS_PROFILES, ProcessGroup, free_domain_id, ros_env

    tmp = Path(tempfile.mkdtemp(prefix='hydro_echo_'))
    profiles = tmp / 'fastdds.xml'
    profiles.write_text(FASTDDS_PROFILES)
    domain = free_domain_id()
    env = ros_env(domain, profiles=profiles)
    common = ['--n', str(n), '--steps', str(steps), '--warmup', str(warmup), '--dt', repr(dt),
              '--rate', repr(rate), '--timeout', repr(timeout)]
    result_file = tmp / 'result.json'
    group = ProcessGroup()
    t0 = time.monotonic()
    try:
        for i in range(n):
            group.start(f'follower_{i + 1}', [sys.executable, str(_HERE), '--role', 'follower', '--index', str(i),
                                              *common], env, tmp / f'follower_{i + 1}.log')
        plant = group.start('plant', [sys.executable, str(_HERE), '--role', 'plant', '--result', str(result_file),
                                      *common], env, tmp / 'plant.log')
        end = time.monotonic() + timeout + 30.0
        while plant.running and time.monotonic() < end:
            time.sleep(0.05)
        out: dict[str, Any] = json.loads(result_file.read_text()) if result_file.exists() else {}
        if not out or not out.get('finished'):
            tail = (tmp / 'plant.log').read_text(errors='replace').splitlines()[-5:] if (tmp / 'plant.log').exists() else []
            out['error'] = 'the echo did not finish: ' + ' | '.join(tail)
        out['wall_total_s'] = round(time.monotonic() - t0, 2)
        out['domain_id'] = domain
        return out
    finally:
        group.stop_all()
        shutil.rmtree(tmp, ignore_errors=True)


def run(followers: tuple[int, ...] = (1, 3, 5, 10), *, steps: int = 3000, warmup: int = 300, dt: float = 0.001,
        repeat: int = 1) -> dict[str, Any]:
    """Lockstep echo for each N; with ``repeat`` > 1 the best and median of the repeats."""
    rows = {}
    for n in followers:
        tries = [measure(n, steps=steps, warmup=warmup, dt=dt) for _ in range(repeat)]
        good = [t for t in tries if 'steps_per_s' in t]
        row: dict[str, Any] = {'n': n, 'tries': tries}
        if good:
            rates = [t['steps_per_s'] for t in good]
            best = max(good, key=lambda t: t['steps_per_s'])
            row.update(steps_per_s=statistics.median(rates), steps_per_s_best=max(rates),
                       rtf_at_1ms=round(statistics.median(rates) * 0.001, 4),
                       step_latency_ms=best['step_latency_ms'])
        rows[str(n)] = row
        print(f'echo N={n:>2}: ' + (f'{row["steps_per_s"]:>8,.0f} steps/s (best {row["steps_per_s_best"]:,.0f}), '
                                     f'RTF at 1 ms {row["rtf_at_1ms"]:.2f}, round trip p50 '
                                     f'{row["step_latency_ms"]["p50"]} ms p99 {row["step_latency_ms"]["p99"]} ms'
                                     if good else f'failed: {tries[-1].get("error")}'), flush=True)
    return {'steps': steps, 'warmup': warmup, 'dt_s': dt, 'repeat': repeat, 'by_n': rows}


def run_timed(n: int = 3, rate: float = 1000.0, steps: int = 5000, warmup: int = 500) -> dict[str, Any]:
    """Timer-driven echo at ``rate`` Hz: tick lateness and latency histograms."""
    out = measure(n, steps=steps, warmup=warmup, dt=1.0 / rate, rate=rate)
    if 'latency_hist' in out:
        print(f'timer echo N={n} at {rate:g} Hz: latency {out["step_latency_ms"]}, tick lateness '
              f'{out["tick_lateness_ms"]}, missing replies {out["missing_replies"]}')
        print(text_histogram(out['latency_hist']))
    else:
        print(f'timer echo failed: {out.get("error")}')
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--followers', type=int, nargs='+', default=[1, 3, 5, 10], help='N values (default 1 3 5 10)')
    parser.add_argument('--steps', type=int, default=3000, help='measured steps per N (default 3000)')
    parser.add_argument('--warmup', type=int, default=300, help='steps before the measurement (default 300)')
    parser.add_argument('--dt', type=float, default=0.001, help='step stamp increment [s] (default 0.001)')
    parser.add_argument('--repeat', type=int, default=1, help='echoes per N (default 1)')
    parser.add_argument('--rate', type=float, default=0.0, help='timer-driven echo at this rate [Hz] instead')
    parser.add_argument('--json', type=Path, metavar='FILE', help='also write the figures as JSON')
    parser.add_argument('--role', choices=('plant', 'follower'), help=argparse.SUPPRESS)
    parser.add_argument('--index', type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument('--n', type=int, default=1, help=argparse.SUPPRESS)
    parser.add_argument('--result', default='', help=argparse.SUPPRESS)
    parser.add_argument('--timeout', type=float, default=120.0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.role == 'plant':
        return _role_plant(args)
    if args.role == 'follower':
        return _role_follower(args)
    sys.path.insert(0, str(_HERE.parent))
    from _common import write_json

    if args.rate:
        payload = run_timed(args.followers[0], args.rate, args.steps, args.warmup)
    else:
        payload = run(tuple(args.followers), steps=args.steps, warmup=args.warmup, dt=args.dt, repeat=args.repeat)
    write_json(args.json, payload)
    return 0


if __name__ == '__main__':
    sys.exit(main())
