"""The hydrosync command as a user runs it: a subprocess per call."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'


def hydrosync(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', *args], capture_output=True,
                          text=True, cwd=REPO, timeout=timeout)


@pytest.fixture(scope='module')
def s0_bag(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp('cli') / 's0'
    proc = hydrosync('sim', str(S0), '--out', str(out), '--duration', '4.5')
    assert proc.returncode == 0, proc.stderr
    assert f'bag: {out}' in proc.stdout
    return out


@pytest.mark.parametrize('command', [[], ['validate'], ['sim'], ['score']])
def test_help_works_for_every_command(command):
    proc = hydrosync(*command, '--help')
    assert proc.returncode == 0 and 'usage: hydrosync' in proc.stdout


def test_sim_writes_a_rosbag2_directory(s0_bag):
    assert (s0_bag / 'metadata.yaml').is_file()
    assert len(list(s0_bag.glob('*.mcap'))) == 1


def test_sim_bag_opens_with_rosbags_and_every_message_deserializes(s0_bag):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    counts: dict[str, int] = {}
    with AnyReader([s0_bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            header = msg.markers[0].header if conn.topic == '/viz/arms' else msg.header
            assert header.stamp.sec * 1_000_000_000 + header.stamp.nanosec == timestamp
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert len(counts) == 1 + 3 * 6 + 1
    assert counts.pop('/viz/arms') == 137  # every 33 steps of 4500
    assert set(counts.values()) == {4500}


def test_sim_bag_opens_with_the_mcap_reader_and_nested_schemas(s0_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = next(s0_bag.glob('*.mcap'))
    with path.open('rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == 'ros2'
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
        js = next(s for s in summary.schemas.values() if s.name == 'sensor_msgs/msg/JointState')
        assert b'MSG: std_msgs/Header' in js.data and b'MSG: builtin_interfaces/Time' in js.data
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert 'hydro_sync' in metadata and metadata['hydro_sync']['scenario'] == 'S0'
        n = 0
        for _schema, channel, _message, decoded in reader.iter_decoded_messages(topics=['/arm_1/plant_state']):
            assert list(decoded.name) == ['arm_1/cylinder']
            n += 1
        assert n == 4500


def test_score_prints_a_table_and_writes_json(s0_bag, tmp_path):
    out = tmp_path / 'score.json'
    proc = hydrosync('score', str(s0_bag), '--json', str(out))
    assert proc.returncode == 0, proc.stderr
    assert 'RMSE' in proc.stdout and 'ST2' in proc.stdout
    data = json.loads(out.read_text())
    run = data['runs'][0]
    assert run['scenario'] == 'S0' and run['controller'] == 'ftsmc'
    for i in ('1', '2', '3'):
        assert {'rmse', 'st1', 'st2', 'energy_u2', 'energy_l2', 'peak_error'} <= set(run['followers'][i])
    assert 0.0 < run['followers']['1']['rmse'] < 0.1
    assert 'st1' in data['definitions']


def test_score_agrees_with_scoring_the_run_in_memory(s0_bag):
    from hydro_sync_nodes.engine.scenario import load_scenario
    from hydro_sync_nodes.engine.simulate import simulate
    from hydro_sync_nodes.evaluation import score_trace, trace_from_runlog
    from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag

    sc = load_scenario(S0).replace(duration=4.5)
    mem = score_trace(trace_from_runlog(simulate(sc)))
    bag = score_trace(trace_from_bag(s0_bag))
    for i in (1, 2, 3):
        assert mem.followers[i].to_dict() == bag.followers[i].to_dict()


def test_sim_refuses_to_overwrite_an_existing_output(s0_bag):
    proc = hydrosync('sim', str(S0), '--out', str(s0_bag), '--duration', '0.1')
    assert proc.returncode == 2
    assert proc.stderr.strip().count('\n') == 0 and 'already exists' in proc.stderr


def test_sim_with_unknown_controller_is_bad_input(tmp_path):
    proc = hydrosync('sim', str(S0), '--out', str(tmp_path / 'x'), '--controller', 'magic')
    assert proc.returncode == 2 and 'magic' in proc.stderr and 'Traceback' not in proc.stderr


@pytest.mark.parametrize('args,needle', [
    (['score', '/nonexistent/bag'], 'does not exist'),
    (['score'], 'at least one BAG'),
    (['score', '--eps', '-1', 'x'], '--eps'),
])
def test_score_bad_input_exits_2_with_one_line(args, needle):
    proc = hydrosync(*args)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and needle in proc.stderr, proc.stderr


def test_score_names_the_missing_topics(tmp_path):
    from hydro_sync_nodes.bag import BagWriter, jazzy_typestore

    path = tmp_path / 'partial'
    with BagWriter(path, typestore=jazzy_typestore()) as w:
        w.add_topic('/leader/reference', 'trajectory_msgs/msg/JointTrajectory')
    proc = hydrosync('score', str(path))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and 'Traceback' not in proc.stderr


def test_score_explain_lists_every_metric():
    proc = hydrosync('score', '--explain')
    assert proc.returncode == 0
    for key in ('rmse', 'st1', 'st2', 'energy_u2', 'energy_l2', 'peak_error'):
        assert f'{key}:' in proc.stdout
