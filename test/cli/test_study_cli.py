"""``hydrosync study`` as a program: a run, and one-line errors with exit 2."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / 'config' / 'studies' / 'example.yaml'


def _hydrosync(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', *args], capture_output=True, text=True,
                          cwd=REPO, timeout=300)


def test_study_runs_the_example_and_prints_the_intervals(tmp_path):
    out = tmp_path / 'st'
    proc = _hydrosync('study', str(EXAMPLE), '--out', str(out), '--samples', '2', '--duration', '0.5', '--no-bags',
                      '--jobs', '1', '--quiet')
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith('8 runs in ') and 'pid on chain3-first: RMSE ' in proc.stdout
    assert (out / 'results.csv').is_file() and not (out / 'bags').exists()
    again = _hydrosync('study', str(EXAMPLE), '--out', str(out), '--samples', '2', '--quiet')
    assert again.returncode == 2 and again.stderr.count('\n') == 1 and 'pass --overwrite' in again.stderr


def test_bad_study_input_exits_2_with_one_line(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('study:\n  scenario: ../nowhere.yaml\n', encoding='utf-8')
    for args, needle in (([str(bad)], 'file not found'), ([str(EXAMPLE), '--samples', '0'], 'samples'),
                         ([str(EXAMPLE), '--scheduler', 'tcp://h:1'], '--scheduler needs --executor dask')):
        proc = _hydrosync('study', *args, '--out', str(tmp_path / 'x'))
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and needle in lines[0], proc.stderr
        assert lines[0].startswith('hydrosync: error: ') and not (tmp_path / 'x').exists()
