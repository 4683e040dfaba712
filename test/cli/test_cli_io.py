"""What the hydrosync command writes where: --compression, validate --print into a file, a closed pipe,
tqdm progress bars on a terminal (and nothing without one), layouts."""
from __future__ import annotations

import fcntl
import io
import json
import os
import pty
import re
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest
from mcap.reader import make_reader

from hydro_sync_nodes.cli.common import RunsProgress

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'
CMD = [sys.executable, '-m', 'hydro_sync_nodes.cli.main']


def hydrosync(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([*CMD, *args], capture_output=True, text=True, cwd=REPO, timeout=timeout)


def _chunk_compression(bag: Path) -> set[str]:
    with next(bag.glob('*.mcap')).open('rb') as fh:
        return {c.compression for c in make_reader(fh).get_summary().chunk_indexes}


@pytest.mark.parametrize('compression', ['lz4', 'none'])
def test_sim_writes_the_compression_it_is_given(tmp_path, compression):
    proc = hydrosync('sim', str(S0), '--out', str(tmp_path / 'bag'), '--duration', '0.2', '--compression', compression)
    assert proc.returncode == 0, proc.stderr
    assert _chunk_compression(tmp_path / 'bag') == {'' if compression == 'none' else compression}
    assert f'({compression})' in proc.stdout


def test_sim_under_a_namespace_scores_like_any_bag(tmp_path):
    proc = hydrosync('sim', str(S0), '--out', str(tmp_path / 'bag'), '--duration', '0.2', '--namespace', 'cell_a')
    assert proc.returncode == 0, proc.stderr
    info = json.loads(hydrosync('bag', 'info', str(tmp_path / 'bag'), '--json').stdout)
    assert {t['name'] for t in info['topics']} >= {'/cell_a/leader/reference', '/cell_a/viz/arms'}
    assert hydrosync('score', str(tmp_path / 'bag')).returncode == 0
    bad = hydrosync('sim', str(S0), '--out', str(tmp_path / 'bad'), '--namespace', '/9lives')
    assert bad.returncode == 2 and bad.stderr.count('\n') == 1 and 'not a valid ROS namespace' in bad.stderr


def test_validate_print_writes_only_the_yaml_to_stdout(tmp_path):
    proc = hydrosync('validate', '--print', str(REPO / 'config' / 'scenarios' / 's3_nonideal.yaml'))
    assert proc.returncode == 0 and proc.stderr.startswith(f'{REPO}/config/scenarios/s3_nonideal.yaml: ok')
    (tmp_path / 'x.yaml').write_text(proc.stdout)
    again = hydrosync('validate', str(tmp_path / 'x.yaml'))
    assert again.returncode == 0 and 'ok (scenario S3' in again.stdout, again.stderr
    plain = hydrosync('validate', str(S0))
    assert plain.stdout.startswith(f'{S0}: ok') and plain.stderr == ''  # without --print, as before


def test_a_closed_output_pipe_ends_quietly(tmp_path):
    bag = tmp_path / 'bag'
    assert hydrosync('sim', str(S0), '--out', str(bag), '--duration', '0.05').returncode == 0
    read, write = os.pipe()
    os.close(read)  # the reader is gone before anything is written, like `| head -1` after its line
    proc = subprocess.run([*CMD, 'bag', 'info', str(bag)], stdout=write, stderr=subprocess.PIPE, text=True, cwd=REPO,
                          timeout=60)
    os.close(write)
    assert (proc.returncode, proc.stderr) == (0, '')
    head = subprocess.run(f'{sys.executable} -m hydro_sync_nodes.cli.main bag info {bag} | head -1', shell=True,
                          capture_output=True, text=True, cwd=REPO, timeout=60)
    assert head.stdout.startswith('Files:') and head.stderr == ''


def _on_a_terminal(args: list[str]) -> tuple[int, str]:
    """Run with stderr on a pseudo-terminal; returns the exit code and what the terminal showed."""
    main, child = pty.openpty()
    fcntl.ioctl(child, termios.TIOCSWINSZ, struct.pack('HHHH', 40, 160, 0, 0))  # a terminal 160 columns wide
    proc = subprocess.Popen([*CMD, *args], stdout=subprocess.DEVNULL, stderr=child, cwd=REPO)
    os.close(child)
    shown = b''
    while True:
        try:
            data = os.read(main, 4096)
        except OSError:
            break
        if not data:
            break
        shown += data
    os.close(main)
    return proc.wait(timeout=120), shown.decode(errors='replace')


def test_sim_shows_a_tqdm_bar_on_a_terminal_and_nothing_without(tmp_path):
    code, shown = _on_a_terminal(['sim', str(S0), '--out', str(tmp_path / 'tty'), '--duration', '0.5'])
    assert code == 0
    assert 'sim S0/ftsmc: 100%' in shown and '500/500' in shown and 'rtf ' in shown
    # the bar's time fields, [elapsed<remaining]: both shown, and nothing remains at 100 %
    assert re.search(r'\[\d\d:\d\d<00:00', shown), shown[-400:]
    piped = hydrosync('sim', str(S0), '--out', str(tmp_path / 'pipe'), '--duration', '0.5')
    assert piped.returncode == 0 and piped.stderr == ''
    code, shown = _on_a_terminal(['sim', str(S0), '--out', str(tmp_path / 'quiet'), '--duration', '0.5', '--quiet'])
    assert code == 0 and 'rtf' not in shown


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_compare_progress_moves_a_bar_and_prints_the_other_lines():
    out = _Terminal()
    bar = RunsProgress('compare', stream=out)
    bar('4 runs, 2 jobs')
    for k in range(1, 5):
        bar(f'[{k}/4] spec S0 ftsmc seed {k}: RMSE 0.01, ST2 1 s, E 3 (1.0 s, completed)')
    assert bar.bar.n == 4 and bar.bar.total == 4
    bar.close()
    text = out.getvalue()
    assert '4 runs, 2 jobs' in text and '4/4' in text and 'S0 ftsmc seed 4' in text
    silent = io.StringIO()
    quiet = RunsProgress('compare', stream=silent)
    quiet('[1/2] spec S0 ftsmc seed 1')
    quiet('skipped: arc on S0')
    quiet.close()
    assert silent.getvalue() == 'skipped: arc on S0\n'  # no terminal: no bar, the notes still


def test_layout_writes_foxglove_and_plotjuggler_files(tmp_path):
    proc = hydrosync('layout', str(S0), '--foxglove', str(tmp_path / 'f.json'), '--plotjuggler', str(tmp_path / 'p.xml'),
                     '--namespace', '/cell_a')
    assert proc.returncode == 0, proc.stderr
    layout = json.loads((tmp_path / 'f.json').read_text())
    assert '/cell_a/viz/arms' in layout['configById']['3D!arms']['topics']
    assert '/cell_a/arm_1/plant_state' in (tmp_path / 'p.xml').read_text()
    none = hydrosync('layout', str(S0))
    assert none.returncode == 2 and 'give --foxglove' in none.stderr
