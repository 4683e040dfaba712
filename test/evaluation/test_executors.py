"""Executors: the Dask cluster gives the process pool's rows and bags, and a killed worker costs only its runs."""
from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.evaluation.campaigns.compare import load_comparison, run_comparison
from hydro_sync_nodes.evaluation.campaigns.executors import DaskExecutor, ProcessExecutor, make_executor

pytest.importorskip('distributed')

REPO = Path(__file__).resolve().parents[2]
S3 = REPO / 'config' / 'scenarios' / 's3_nonideal.yaml'
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob('*')) if p.is_file()}


def _csv_without_wall(out: Path) -> list[dict[str, str]]:
    with (out / 'results.csv').open(encoding='utf-8') as fh:
        return [{k: v for k, v in row.items() if k != 'wall_s'} for row in csv.DictReader(fh)]


def test_dask_local_cluster_gives_the_rows_and_bags_of_the_process_pool(tmp_path):
    # S3 is noisy (2 seeds: one batch), S0 deterministic: batched and lone work items both go through the cluster
    config = load_comparison([S0, S3], controllers='ftsmc,pid', seeds=2, duration=0.4)
    pool = run_comparison(config, tmp_path / 'pool', executor=ProcessExecutor(2))
    messages: list[str] = []
    with DaskExecutor(n_workers=2) as dask:
        assert dask.describe() == {'executor': 'dask', 'scheduler': 'LocalCluster', 'workers': 2}
        dist = run_comparison(config, tmp_path / 'dask', executor=dask, progress=messages.append)
    assert len(pool.runs()) == 6
    assert _csv_without_wall(tmp_path / 'dask') == _csv_without_wall(tmp_path / 'pool')  # row for row
    bags_pool, bags_dask = _files(tmp_path / 'pool' / 'bags'), _files(tmp_path / 'dask' / 'bags')
    assert len(bags_pool) >= 6 and bags_dask == bags_pool  # byte for byte
    runs = [m for m in messages if m.startswith('[')]
    assert len(runs) == 6 and runs[-1].startswith('[6/6]')  # progress from the futures as they complete
    assert dist.info['executor']['executor'] == 'dask'


KILLER = """
import os, signal


def kill_first_time(item):
    # item 2 kills its worker process the first time (a marker file remembers); every call is logged with its pid
    k, folder = item
    with open(os.path.join(folder, 'calls.log'), 'a', encoding='utf-8') as fh:
        fh.write(f'{k} {os.getpid()}\\n')
    marker = os.path.join(folder, 'killed')
    if k == 2 and not os.path.exists(marker):
        with open(marker, 'w', encoding='utf-8') as fh:
            fh.write(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return k, k * k
"""


def test_a_killed_worker_costs_only_its_runs_which_are_retried(tmp_path):
    # a module of its own: the workers import the function by name (spawned processes inherit sys.path)
    (tmp_path / 'lib').mkdir()
    (tmp_path / 'lib' / 'killer_task.py').write_text(KILLER, encoding='utf-8')
    sys.path.insert(0, str(tmp_path / 'lib'))
    try:
        import killer_task

        with DaskExecutor(n_workers=2) as dask:
            got = sorted(dask.map_unordered(killer_task.kill_first_time, [(k, str(tmp_path)) for k in range(8)]))
    finally:
        sys.path.remove(str(tmp_path / 'lib'))
        sys.modules.pop('killer_task', None)
    assert got == [(k, k * k) for k in range(8)]  # every item once, the killed one included
    dead = (tmp_path / 'killed').read_text()
    calls = [line.split() for line in (tmp_path / 'calls.log').read_text().splitlines()]
    assert [pid for k, pid in calls if k == '2'][0] == dead and len([k for k, _ in calls if k == '2']) == 2
    again = {k for k, _ in calls if [c[0] for c in calls].count(k) > 1}
    # what ran twice had run on the dead worker (its unfetched results died with it), nothing else
    assert again <= {k for k, pid in calls if pid == dead}


def test_process_executor_runs_largest_first_and_keeps_its_pool_in_a_with_block():
    with ProcessExecutor(2) as ex:
        first = sorted(ex.map_unordered(abs, [-1, -2, -3], costs=[1.0, 3.0, 2.0]))
        pool = ex._pool
        again = sorted(ex.map_unordered(abs, [-4, -5]))
        assert ex._pool is pool and pool is not None
    assert first == [1, 2, 3] and again == [4, 5] and ex._pool is None
    assert list(ProcessExecutor(1).map_unordered(abs, [-1, -2], costs=[1.0, 2.0])) == [1, 2]  # inline, in order


SLOW = """
import os, time


def fail_first(item):
    # item 0 (the largest, started first) fails at once; the others leave a marker, then take 0.5 s
    k, folder = item
    if k == 0:
        raise RuntimeError('run 0 failed')
    open(os.path.join(folder, f'started_{k}'), 'w').close()
    time.sleep(0.5)
    return k
"""


def test_an_error_in_a_run_stops_the_kept_pool_without_running_the_queue(tmp_path):
    (tmp_path / 'lib').mkdir()
    (tmp_path / 'lib' / 'slow_task.py').write_text(SLOW, encoding='utf-8')
    sys.path.insert(0, str(tmp_path / 'lib'))
    try:
        import slow_task

        items = [(k, str(tmp_path)) for k in range(12)]
        with pytest.raises(RuntimeError, match='run 0 failed'):
            with ProcessExecutor(2) as ex:
                list(ex.map_unordered(slow_task.fail_first, items, costs=[12.0 - k for k in range(12)]))
    finally:
        sys.path.remove(str(tmp_path / 'lib'))
        sys.modules.pop('slow_task', None)
    assert ex._pool is None
    assert len(list(tmp_path.glob('started_*'))) < 11  # the queued runs were dropped, not all run to the end


@pytest.mark.parametrize('kwargs, match', [
    ({'kind': 'spark'}, '--executor must be one of process, dask'),
    ({'kind': 'process', 'scheduler': 'tcp://h:1'}, '--scheduler needs --executor dask'),
    ({'kind': 'process', 'jobs': 0}, '--jobs must be an integer >= 1'),
    ({'kind': 'dask', 'scheduler': 'localhost'}, 'tcp://HOST:PORT'),
    ({'kind': 'dask', 'n_workers': 0}, '--workers must be an integer >= 1'),
])
def test_bad_executor_arguments_are_one_line_config_errors(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        make_executor(**kwargs)


def test_a_kept_process_pool_reports_its_workers_cpu_time(monkeypatch):
    # compare's cpu_time_s counts the workers of a pool kept alive past the measurement (they are no
    # finished children yet); before, such a comparison reported 0.3 s of CPU for 381 s on 2 cores
    monkeypatch.syspath_prepend(str(Path(__file__).parent))
    from helpers_cpu import burn

    with ProcessExecutor(2) as ex:
        assert ex.cpu_seconds() == 0.0  # no pool yet
        used = sum(ex.map_unordered(burn, [0.3] * 4))
        assert used >= 1.2
        assert ex.cpu_seconds() >= 0.9 * used  # the workers' own CPU, start-up included
    assert ex.cpu_seconds() == 0.0  # closed: what its workers used is the caller's children's now
