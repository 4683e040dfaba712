"""Benchmark of the bag layer (prints figures; not collected by pytest).

Usage::

    .venv/bin/python test/bag/bench_bag_io.py [--scenario config/scenarios/s0_step_disturbances.yaml]

Without ``--scenario`` the run is synthetic: 3 followers x 20 s at 1 kHz (380 k messages) of
random values, which compress worse than a real run.
"""
from __future__ import annotations

import argparse
import importlib.util
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

from hydro_sync_nodes.bag import (
    encode_joint_state,
    encode_joint_state_batch,
    jazzy_typestore,
    read_run,
    write_run,
)

JS = 'sensor_msgs/msg/JointState'


def synthetic_log():
    spec = importlib.util.spec_from_file_location('bag_conftest', Path(__file__).with_name('conftest.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.make_runlog(3, 20_000)


def scenario_log(path: str):
    from hydro_sync_nodes.engine.scenario import load_scenario  # noqa: PLC0415
    from hydro_sync_nodes.engine.simulate import simulate  # noqa: PLC0415

    return simulate(load_scenario(path))


def best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bench_encode(n: int = 20_000) -> None:
    ts = jazzy_typestore()
    names = ['arm_1/boom', 'arm_1/stick', 'arm_1/p1/boom', 'arm_1/p1/stick']
    pos, vel = np.random.default_rng(0).normal(size=(2, n, 4))
    header = ts.types['std_msgs/msg/Header']
    stamp = ts.types['builtin_interfaces/msg/Time']
    msgs = [ts.types[JS](header=header(stamp=stamp(sec=k // 1000, nanosec=k % 1000 * 10**6), frame_id=''),
                         name=names, position=pos[k], velocity=vel[k], effort=np.empty(0)) for k in range(n)]
    t_ros = best(lambda: [ts.serialize_cdr(m, JS) for m in msgs])
    t_build = best(lambda: [ts.serialize_cdr(ts.types[JS](
        header=header(stamp=stamp(sec=k // 1000, nanosec=0), frame_id=''), name=names, position=pos[k],
        velocity=vel[k], effort=np.empty(0)), JS) for k in range(n)])
    t_one = best(lambda: [encode_joint_state(k * 10**6, names, pos[k], vel[k]) for k in range(n)])
    stamps = np.arange(n, dtype=np.int64) * 10**6
    t_batch = best(lambda: list(encode_joint_state_batch(stamps, names, pos, vel)))
    print(f'encode JointState x{n}: serialize_cdr {t_ros / n * 1e6:.2f} us/msg '
          f'(with message construction {t_build / n * 1e6:.2f}), encode_joint_state {t_one / n * 1e6:.2f} '
          f'({t_ros / t_one:.1f}x), batch {t_batch / n * 1e6:.3f} ({t_ros / t_batch:.0f}x)')


def bench_bags(log, tmp: Path) -> Path:
    n = None
    for compression in ('zstd', 'lz4', 'none'):
        path = tmp / compression
        times = []
        for _ in range(3):
            shutil.rmtree(path, ignore_errors=True)
            start = time.perf_counter()
            summary = write_run(log, path, compression=compression)
            times.append(time.perf_counter() - start)
        n = summary.message_count
        print(f'write_run {compression:>4}: {n} messages in {min(times):.2f} s = {n / min(times):,.0f} msg/s, '
              f'{summary.size_bytes / 1e6:.1f} MB')
    path = tmp / 'zstd'
    t_ours = best(lambda: read_run(path))
    print(f'read_run   zstd: {t_ours:.2f} s = {n / t_ours:,.0f} msg/s')
    ts = jazzy_typestore()

    def rosbags_read() -> None:
        with Reader(path) as reader:
            for connection, _, raw in reader.messages():
                ts.deserialize_cdr(raw, connection.msgtype)

    def rosbags_raw() -> None:
        with Reader(path) as reader:
            for _ in reader.messages():
                pass

    def mcap_raw() -> None:
        with next(path.glob('*.mcap')).open('rb') as fh:
            for _ in make_reader(fh).iter_messages(log_time_order=False):
                pass

    for label, fn in (('rosbags Reader + deserialize_cdr', rosbags_read), ('rosbags Reader, raw only', rosbags_raw),
                      ('mcap make_reader iter_messages, raw only', mcap_raw)):
        t = best(fn, repeat=1)
        print(f'{label}: {t:.2f} s = {n / t:,.0f} msg/s ({t / t_ours:.1f}x read_run time)')
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenario', help='scenario YAML to simulate instead of the synthetic run')
    args = parser.parse_args()
    bench_encode()
    log = scenario_log(args.scenario) if args.scenario else synthetic_log()
    with tempfile.TemporaryDirectory() as tmp:
        bench_bags(log, Path(tmp))


if __name__ == '__main__':
    main()
