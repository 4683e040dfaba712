"""``hydrosync compare`` / ``report`` / ``tune`` as programs: a smoke run and one-line errors with exit 2."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'


def _hydrosync(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


def _one_error_line(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('hydrosync: error: '), proc.stderr
    assert 'Traceback' not in proc.stderr
    return lines[0]


def test_compare_and_report_smoke(tmp_path):
    out = tmp_path / 'cmp'
    proc = _hydrosync('compare', str(S0), '--controllers', 'pid,arc', '--duration', '0.3', '--out', str(out),
                      '--report', str(tmp_path / 'report.md'), '--quiet')
    assert proc.returncode == 0, proc.stderr
    assert '1 runs' in proc.stdout and 'skipped arc on S0' in proc.stdout
    assert (out / 'results.csv').is_file() and (out / 'bags' / 'S0__pid__seed0').is_dir()
    assert '0.08277' in (tmp_path / 'report.md').read_text(encoding='utf-8')
    proc = _hydrosync('report', str(out), '--out', str(tmp_path / 'again.md'), '--quiet')
    assert proc.returncode == 0, proc.stderr
    # both render the results file: the same report, figure for figure (compare once rendered its
    # unrounded rows, and a later `hydrosync report` moved figures in their 5th-7th digit)
    assert (tmp_path / 'again.md').read_text(encoding='utf-8') == (tmp_path / 'report.md').read_text(encoding='utf-8')


def test_compare_batches_by_default_and_no_batch_runs_each_alone(tmp_path):
    s3 = S0.parent / 's3_nonideal.yaml'
    for flag, batched in (([], True), (['--no-batch'], False)):
        out = tmp_path / f'cmp{len(flag)}'
        proc = _hydrosync('compare', str(S0), str(s3), '--controllers', 'smc', '--seeds', '2', '--duration', '0.3',
                          '--out', str(out), '--jobs', '1', '--quiet', *flag)
        assert proc.returncode == 0, proc.stderr
        assert json.loads((out / 'results.json').read_text())['info']['batch'] is batched
    strip = [{k: v for k, v in r.items() if k != 'wall_s'} for r in
             json.loads((tmp_path / 'cmp0' / 'results.json').read_text())['rows']]
    assert strip == [{k: v for k, v in r.items() if k != 'wall_s'} for r in
                     json.loads((tmp_path / 'cmp1' / 'results.json').read_text())['rows']]
    assert len(strip) == 7  # S0, two S3 seeds, their mean, std and interval bounds


@pytest.mark.parametrize('args, needle', [
    (['compare', str(S0), '--controllers', 'pid,warp_drive', '--out', 'x'], "unknown controller 'warp_drive'"),
    (['compare', 'no/such/config.yaml', '--out', 'x'], 'file not found'),
    (['compare', str(S0), '--seeds', '0', '--out', 'x'], 'seeds'),
    (['compare', str(S0), '--jobs', '0', '--out', 'x'], 'jobs'),
    (['compare', str(S0), '--gains', 'no_such_set', '--out', 'x'], 'no_such_set'),
    (['report', 'no/such/results', '--out', 'x.md'], 'results file not found'),
    (['tune', str(REPO / 'config' / 'comparison.yaml'), '--budget', '0', '--out', 'x'], '--budget must be'),
    (['tune', str(S0), '--workers', '2', '--out', 'x'], '--workers needs --executor dask'),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, needle):
    args = [a if a != 'x' else str(tmp_path / 'x') for a in args]
    assert needle in _one_error_line(_hydrosync(*args))
    assert not (tmp_path / 'x').exists()
