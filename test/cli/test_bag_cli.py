"""``hydrosync bag info|verify|recover`` as a user runs them: subprocesses, exit codes, one-line errors."""
from __future__ import annotations

import json
import resource
import shutil
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'
MAGIC = b'\x89MCAP0\r\n'
MEMORY_LIMIT = 1 << 30  # address space of each subprocess [B]; a 2^60 allocation would fail loudly


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def hydrosync(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', *args], capture_output=True,
                          text=True, cwd=REPO, timeout=timeout, preexec_fn=_limit_memory, check=False)


# Runs many commands in one interpreter (each through the same main() as the console script)
# and prints, per command, its exit code and what it wrote: keeps the matrix below fast.
_DRIVER = textwrap.dedent('''
    import contextlib, io, json, sys
    from hydro_sync_nodes.cli.main import main
    results = []
    for argv in json.loads(sys.stdin.read()):
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else 2
        results.append({'argv': argv, 'code': code, 'stdout': out.getvalue(), 'stderr': err.getvalue()})
    print(json.dumps(results))
''')


def hydrosync_many(commands: list[list[str]]) -> list[dict]:
    proc = subprocess.run([sys.executable, '-c', _DRIVER], input=json.dumps(commands), capture_output=True,
                          text=True, cwd=REPO, timeout=300, preexec_fn=_limit_memory, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


@pytest.fixture(scope='module')
def s0_bag(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp('bagcli') / 's0'
    proc = hydrosync('sim', str(S0), '--out', str(out), '--duration', '1.5', '--quiet')
    assert proc.returncode == 0, proc.stderr
    return out


def test_every_bag_command_has_help():
    results = hydrosync_many([['bag', '--help'], ['bag', 'info', '--help'], ['bag', 'verify', '--help'],
                              ['bag', 'recover', '--help'], ['bag']])
    for r in results[:4]:
        assert r['code'] == 0 and 'usage: hydrosync bag' in r['stdout'], r
    assert results[4]['code'] == 2 and 'SUBCOMMAND' in results[4]['stderr']


def test_info_lists_the_20_topics_with_counts_and_the_scenario(s0_bag):
    proc = hydrosync('bag', 'info', str(s0_bag))
    assert proc.returncode == 0, proc.stderr
    topics = [line for line in proc.stdout.splitlines() if 'Topic: ' in line]
    steps = [line for line in topics if '/viz/arms' not in line]
    assert len(steps) == 19 and all('Count: 1500 | Rate: 1000.0 Hz' in line for line in steps)
    assert len(topics) == 20 and 'Topic: /viz/arms | Type: visualization_msgs/msg/MarkerArray | Count: 46' in proc.stdout
    assert 'scenario S0' in proc.stdout and 'Complete:          yes' in proc.stdout
    proc = hydrosync('bag', 'info', str(s0_bag), '--json')
    report = json.loads(proc.stdout)
    assert len(report['topics']) == 20 and report['message_count'] == 28546
    assert report['hydro_sync']['scenario'] == 'S0' and report['complete'] is True


def test_verify_says_ok_and_recover_rebuilds_a_killed_recording(s0_bag, tmp_path):
    data = next(s0_bag.glob('*.mcap')).read_bytes()
    killed = tmp_path / 'killed'
    killed.mkdir()
    (killed / 'killed_0.mcap').write_bytes(data[:len(data) * 2 // 3])
    ok, bad, rec, again, fixed, score = hydrosync_many([
        ['bag', 'verify', str(s0_bag)],
        ['bag', 'verify', str(killed)],
        ['bag', 'recover', str(killed)],
        ['bag', 'recover', str(killed)],
        ['bag', 'verify', str(tmp_path / 'killed.recovered')],
        ['score', str(tmp_path / 'killed.recovered')],
    ])
    assert ok['code'] == 0 and ok['stdout'].startswith(f'ok: {s0_bag}: 28546 messages on 20 topics'), ok
    assert bad['code'] == 1 and 'ends before its footer' in bad['stdout']
    assert bad['stderr'].count('\n') == 1 and 'failed verification' in bad['stderr']
    assert rec['code'] == 0, rec
    assert 'saved ' in rec['stdout'] and 'damage starts at byte' in rec['stdout']
    assert again['code'] == 2 and 'exists already' in again['stderr']
    assert fixed['code'] == 0 and fixed['stdout'].startswith('ok: '), fixed
    assert score['code'] == 0 and 'S0' in score['stdout'], score


def _hostile_inputs(root: Path, s0_bag: Path) -> dict[str, Path]:
    header = struct.pack('<I', 4) + b'ros2' + struct.pack('<I', 0)
    (root / 'huge.mcap').write_bytes(MAGIC + struct.pack('<BQ', 1, len(header)) + header
                                     + struct.pack('<BQ', 6, 2**60) + bytes(64))
    (root / 'empty.mcap').write_bytes(b'')
    (root / 'text.mcap').write_text('this is not a bag\n')
    (root / 'nomcap').mkdir()
    (root / 'nomcap' / 'metadata.yaml').write_text('rosbag2_bagfile_information: {storage_identifier: mcap}\n')
    garbage = shutil.copytree(s0_bag, root / 'garbage')
    (garbage / 'metadata.yaml').write_bytes(b'\x00\xff{{[[ not yaml')
    inside = shutil.copytree(s0_bag, root / 'inside')
    mcap = next(inside.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    first_chunk = data.index(b'\x04\x00\x00\x00zstd') - 37  # compression name at +37: the first chunk
    struct.pack_into('<Q', data, first_chunk + 1, 2**60)
    mcap.write_bytes(data)
    return {'huge.mcap': root / 'huge.mcap', 'empty.mcap': root / 'empty.mcap', 'text.mcap': root / 'text.mcap',
            'missing': root / 'missing', 'nomcap': root / 'nomcap', 'garbage': garbage, 'inside': inside}


# exit codes of info, verify, recover
EXPECTED = {
    'huge.mcap': (0, 1, 1),  # an MCAP file holding one record that claims 2^60 bytes: damaged, nothing to save
    'empty.mcap': (2, 2, 2),
    'text.mcap': (2, 2, 2),
    'missing': (2, 2, 2),
    'nomcap': (2, 2, 2),  # a directory without an .mcap file
    'garbage': (0, 1, 0),  # an intact MCAP beside a metadata.yaml that is garbage
    'inside': (0, 1, 0),  # a real bag whose first chunk claims 2^60 bytes: the rest is saved
}


def test_hostile_inputs_give_one_line_errors_and_the_documented_exit_codes(s0_bag, tmp_path):
    cases = _hostile_inputs(tmp_path, s0_bag)
    commands = [['bag', command, str(path)] for path in cases.values() for command in ('info', 'verify', 'recover')]
    ran = hydrosync_many(commands)
    results = iter(ran)
    for name in cases:
        for command, want in zip(('info', 'verify', 'recover'), EXPECTED[name], strict=True):
            r = next(results)
            where = f'bag {command} {name}: {r}'
            assert r['code'] == want, where
            assert 'Traceback' not in r['stdout'] + r['stderr'] and 'unexpected' not in r['stderr'], where
            if want:
                assert r['stderr'].count('\n') == 1 and r['stderr'].startswith('hydrosync: error: '), where
            else:
                assert r['stderr'] == '', where
    by_case = {(r['argv'][1], Path(r['argv'][2]).name): r for r in ran}
    assert 'is empty' in by_case['info', 'empty.mcap']['stderr']
    assert 'not an MCAP file' in by_case['verify', 'text.mcap']['stderr']
    assert 'does not exist' in by_case['recover', 'missing']['stderr']
    assert 'declares 1152921504606846976 bytes' in by_case['verify', 'huge.mcap']['stdout']
    assert 'no intact message' in by_case['recover', 'huge.mcap']['stderr']
    assert 'metadata.yaml is not a rosbag2 metadata file' in by_case['verify', 'garbage']['stdout']
    inside = by_case['recover', 'inside']['stdout']
    assert 'damage starts at byte' in inside and 'on 20 topics' in inside
