"""``hydrosync bag play`` and ``bag record``: a bag replayed into a live graph and re-recorded is the same bag."""
from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.nodes.player import load_playlist
from hydro_sync_nodes.nodes.system import free_domain_id, ros_env

HYDROSYNC = [sys.executable, '-m', 'hydro_sync_nodes.cli.main']


def _hydrosync(*args: str, env: dict[str, str] | None = None, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([*HYDROSYNC, *args], capture_output=True, text=True, env=env, timeout=timeout)


def test_replayed_bag_rerecorded_holds_the_same_messages_and_clock(kit, tmp_path):
    sc = kit.scenario('s0_step_disturbances.yaml', duration=0.4)
    original = kit.offline_bag(sc, tmp_path / 'original')
    topics = load_playlist(original).names
    env = ros_env(free_domain_id())
    rerecorded = tmp_path / 'replayed'
    recorder = subprocess.Popen(
        [*HYDROSYNC, 'bag', 'record', str(rerecorded), '--topics', *topics, '/clock', '--stamp', 'header',
         '--idle', '3', '--discovery', '40', '--compression', 'lz4'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    try:
        rate = 2.0
        played = _hydrosync('bag', 'play', str(original), '--rate', str(rate), '--clock', '--delay', '1',
                            '--wait-for-subscribers', '40', env=env, timeout=120)
        assert played.returncode == 0, played.stdout + played.stderr
        out, _ = recorder.communicate(timeout=60)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    assert recorder.returncode == 0, out
    # same messages per topic: bytes and header stamps, bit for bit (the markers too)
    assert kit.assert_same_messages(original, rerecorded) == len(load_playlist(original))
    from mcap.reader import make_reader

    with next(rerecorded.glob('*.mcap')).open('rb') as fh:  # --compression reached the writer
        assert {c.compression for c in make_reader(fh).get_summary().chunk_indexes} == {'lz4'}
    # /clock carried every recorded instant once, in order
    replay = load_playlist(rerecorded, topics=['/clock'])
    expected = np.unique(load_playlist(original).times_ns)
    assert np.array_equal(np.array(replay.times_ns), expected)
    # the recorded timing was kept, scaled by the rate: never faster than recorded / rate
    m = re.search(r'played (\d+) messages in ([0-9.]+) s', played.stdout)
    assert m is not None, played.stdout
    assert int(m.group(1)) == len(load_playlist(original))
    assert float(m.group(2)) >= 0.95 * load_playlist(original).duration_s / rate


@pytest.mark.parametrize('args, message', [
    (['--topics', '/nope'], 'has no topic /nope'),
    (['--rate', '0'], '--rate must be a positive number'),
    (['--start', '99'], 'past the end'),
])
def test_play_rejects_bad_options_with_one_line(kit, tmp_path, args, message):
    bag = kit.offline_bag(kit.scenario('s0_step_disturbances.yaml', duration=0.05), tmp_path / 'b')
    proc = _hydrosync('bag', 'play', str(bag), *args)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count('\n') == 1 and proc.stderr.startswith('hydrosync: error:') and message in proc.stderr


def test_record_refuses_an_existing_directory(tmp_path):
    (tmp_path / 'exists').mkdir()
    proc = _hydrosync('bag', 'record', str(tmp_path / 'exists'), '--duration', '1')
    assert proc.returncode == 2 and 'exists already' in proc.stderr and proc.stderr.count('\n') == 1


def test_play_of_a_file_that_is_not_a_bag_is_bad_input(tmp_path: Path):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'not an mcap file at all')
    proc = _hydrosync('bag', 'play', str(junk))
    assert proc.returncode == 2 and proc.stderr.startswith('hydrosync: error:') and proc.stderr.count('\n') == 1
