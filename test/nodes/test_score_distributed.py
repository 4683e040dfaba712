"""``hydrosync score`` on a bag of ``hydrosync run``: the same tables and figures as for the offline bag."""
from __future__ import annotations

import subprocess
import sys

HYDROSYNC = [sys.executable, '-m', 'hydro_sync_nodes.cli.main']


def _score(bag, out, *extra):
    out.mkdir()
    proc = subprocess.run([*HYDROSYNC, 'score', str(bag), '--csv', str(out / 's.csv'), '--md', str(out / 's.md'),
                           '--json', str(out / 's.json'), '--plot', str(out / 'fig'), *extra],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def test_a_distributed_bag_scores_like_the_offline_bag_of_the_same_run(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=1.5, controller={'name': 'etasmc'})
    result = kit.distributed(sc, tmp_path / 'dist')
    assert result.ok, f'{result.status}\n{kit.log_tail(result)}'
    offline = kit.offline_bag(sc, tmp_path / 'offline')
    _score(result.bag, tmp_path / 'score_dist')
    _score(offline, tmp_path / 'score_offline')
    # lockstep reproduces the offline run, so the tables are equal but for the bag column
    def rows(path):
        lines = path.read_text().splitlines()
        assert lines[0].startswith('bag,')
        return [line.split(',', 1)[1] for line in lines]

    dist_rows = rows(tmp_path / 'score_dist' / 's.csv')
    assert dist_rows == rows(tmp_path / 'score_offline' / 's.csv')
    assert len(dist_rows) == 1 + sc.n_followers + 2  # a row per follower, then mean and worst
    figures = sorted(p.name for p in (tmp_path / 'score_dist' / 'fig').glob('*.png'))
    assert figures == sorted(p.name.replace('offline', 'dist') for p in (tmp_path / 'score_offline' / 'fig').glob('*.png'))
    assert figures and all((tmp_path / 'score_dist' / 'fig' / f).stat().st_size > 10_000 for f in figures)
