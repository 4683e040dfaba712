"""write_run -> read_run round trips, and the bags open in rosbags, mcap and mcap_ros2."""
from __future__ import annotations

import io
import json
import shutil

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

from hydro_sync_nodes.bag import (
    BagFormatError,
    BagWriter,
    bag_info,
    encode_joint_state,
    encode_joint_trajectory,
    read_run,
    write_run,
)
from hydro_sync_nodes.contract import METADATA_NAME, MSG_MARKER_ARRAY, TOPIC_VIZ, run_topics, step_topics

JS = 'sensor_msgs/msg/JointState'
JT = 'trajectory_msgs/msg/JointTrajectory'
VIZ_STEPS = (0, 33)  # markers every round(1 / (30 dt)) = 33 steps of the 50 at 1 ms
# follower 2's plant has measured actuator states (chamber pressures): its actuator_states topic
COUNTS = {**{t: 50 for t in step_topics(2)}, '/arm_2/actuator_states': 50, TOPIC_VIZ: len(VIZ_STEPS)}
MESSAGES = 50 * 14 + len(VIZ_STEPS)


def same(a, b) -> bool:
    """Equal bit for bit, so NaN in the same places compares equal."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def expected_messages(log):
    """{topic: list of per-step dicts} as the contract lays the run out."""
    stamps = (np.arange(len(log.t)) * round(log.dt * 1e9)).tolist()
    out = {'/leader/reference': [
        {'stamp': s, 'names': [f'leader/{j}' for j in log.leader_joint_names],
         'positions': log.reference_position[k], 'velocities': log.reference_velocity[k],
         'accelerations': log.reference_acceleration[k], 'effort': []}
        for k, s in enumerate(stamps)]}
    for i, f in enumerate(log.followers):
        p = f'arm_{i + 1}/'
        joints = [p + j for j in f.joint_names]
        topic = f'/arm_{i + 1}/'
        out[topic + 'joint_states'] = [
            {'stamp': s, 'names': joints, 'position': f.measured_position[k], 'velocity': f.measured_velocity[k],
             'effort': []} for k, s in enumerate(stamps)]
        if f.extra_names:
            out[topic + 'actuator_states'] = [
                {'stamp': s, 'names': [p + e for e in f.extra_names], 'position': f.measured_extra[k],
                 'velocity': [], 'effort': []} for k, s in enumerate(stamps)]
        out[topic + 'shared_state'] = [
            {'stamp': s, 'names': joints, 'positions': f.measured_position[k], 'velocities': f.measured_velocity[k],
             'accelerations': [], 'effort': []} for k, s in enumerate(stamps)]
        out[topic + 'command'] = [
            {'stamp': s, 'names': [p + u for u in f.input_names], 'position': [], 'velocity': [],
             'effort': f.command[k]} for k, s in enumerate(stamps)]
        out[topic + 'controller_state'] = [
            {'stamp': s, 'names': list(f.diagnostic_names), 'position': f.diagnostics[k], 'velocity': [],
             'effort': []} for k, s in enumerate(stamps)]
        out[topic + 'plant_state'] = [
            {'stamp': s, 'names': joints, 'position': f.true_position[k], 'velocity': f.true_velocity[k],
             'effort': f.applied_input[k]} for k, s in enumerate(stamps)]
        out[topic + 'plant_internals'] = [
            {'stamp': s, 'names': list(f.internal_names), 'position': f.internals[k], 'velocity': [],
             'effort': []} for k, s in enumerate(stamps)]
    return out


def check_message(msg, want) -> None:
    """Compare a deserialized rosbags / mcap_ros2 message with the expected field values."""
    stamp = msg.header.stamp
    assert stamp.sec * 10**9 + stamp.nanosec == want['stamp']
    assert msg.header.frame_id == ''
    if hasattr(msg, 'points'):
        assert list(msg.joint_names) == want['names']
        (point,) = msg.points
        for field in ('positions', 'velocities', 'accelerations', 'effort'):
            assert same(list(getattr(point, field)), want[field]), field
        assert (point.time_from_start.sec, point.time_from_start.nanosec) == (0, 0)
    else:
        assert list(msg.name) == want['names']
        for field in ('position', 'velocity', 'effort'):
            assert same(list(getattr(msg, field)), want[field]), field


@pytest.fixture
def bag(tmp_path, runlog, typestore):
    path = tmp_path / 'run'
    summary = write_run(runlog, path, typestore=typestore, chunk_size=8192)
    assert summary.message_count == MESSAGES
    return path


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_a_run_reads_back_unchanged(tmp_path, runlog, compression):
    summary = write_run(runlog, tmp_path / 'run', compression=compression, chunk_size=4096)
    assert summary.compression == compression
    assert summary.topic_message_counts == COUNTS
    data = read_run(tmp_path / 'run')
    assert data.complete and data.other_topics == {TOPIC_VIZ: MSG_MARKER_ARRAY} and data.namespace == ''
    assert data.metadata == runlog.metadata
    assert len(data.followers) == 2
    back = data.to_runlog()
    assert np.array_equal(back.t, runlog.t) and back.dt == runlog.dt
    assert back.leader_joint_names == runlog.leader_joint_names
    for name in ('reference_position', 'reference_velocity', 'reference_acceleration'):
        assert same(getattr(back, name), getattr(runlog, name)), name
    for mine, theirs in zip(back.followers, runlog.followers, strict=True):
        for name, value in vars(theirs).items():
            if isinstance(value, np.ndarray):
                assert same(getattr(mine, name), value), name
            elif value is None:
                assert getattr(mine, name) is None, name
            else:
                assert tuple(getattr(mine, name)) == tuple(value), name
    ref = data.reference
    assert ref.stamps_ns.dtype == np.int64 and np.array_equal(ref.stamps_ns, np.arange(50) * 1_000_000)
    assert np.array_equal(ref.log_times_ns, ref.stamps_ns) and not ref.time_from_start_ns.any()
    assert ref.joint_names == ('leader/boom', 'leader/stick') and ref.effort.shape == (50, 0)
    js = data.followers[1].joint_states
    assert js.names == ('arm_2/boom', 'arm_2/stick')  # the joints only (contract 4)
    actuators = data.followers[1].actuator_states
    assert actuators.names[0] == 'arm_2/p1/boom' and actuators.velocity.shape[1] == 0
    assert data.followers[0].actuator_states.stamps_ns.size == 0  # follower 1's plant has none
    assert data.followers[0].shared_state.accelerations.shape == (50, 0)  # position and velocity only


def test_messages_are_interleaved_per_step_with_log_and_publish_time_equal_to_the_stamp(bag):
    order = list(run_topics(2))
    order.insert(order.index('/arm_2/joint_states') + 1, '/arm_2/actuator_states')  # only arm 2's plant has some
    with next(bag.glob('*.mcap')).open('rb') as fh:
        got = [(c.topic, m.log_time, m.publish_time) for _, c, m in make_reader(fh).iter_messages(log_time_order=False)]
    want = []
    for k in range(50):  # the markers of a step come after its other messages
        want += [(t, k * 1_000_000, k * 1_000_000) for t in order if t != TOPIC_VIZ or k in VIZ_STEPS]
    assert got == want


def test_every_message_deserializes_in_rosbags_to_the_run_values(bag, runlog, typestore):
    want = expected_messages(runlog)
    with Reader(bag) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {**run_topics(2), '/arm_2/actuator_states': JS}
        assert all(c.digest == typestore.hash_rihs01(c.msgtype) for c in reader.connections)
        assert all(c.ext.offered_qos_profiles[0].depth == 10 for c in reader.connections)
        assert reader.message_count == MESSAGES and reader.duration == 49_000_001
        assert reader.ros_distro == 'jazzy'
        assert json.loads(reader.storage.metadata.custom[METADATA_NAME]) == runlog.metadata
        seen = {t: 0 for t in want}
        for connection, timestamp, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, connection.msgtype)
            if connection.topic == TOPIC_VIZ:  # the markers: test/bag/test_markers.py
                assert timestamp in [k * 1_000_000 for k in VIZ_STEPS] and len(msg.markers) == 8
                continue
            expected = want[connection.topic][seen[connection.topic]]
            assert timestamp == expected['stamp']
            check_message(msg, expected)
            seen[connection.topic] += 1
    assert seen == {t: 50 for t in want}
    with AnyReader([bag], default_typestore=typestore) as reader:
        count = 0
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    assert count == MESSAGES


def test_mcap_ros2_decodes_every_message_from_the_embedded_schemas(bag, runlog):
    want = expected_messages(runlog)
    seen = {t: 0 for t in want}
    with next(bag.glob('*.mcap')).open('rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        for schema, channel, _, msg in reader.iter_decoded_messages(log_time_order=False):
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            if channel.topic == TOPIC_VIZ:
                assert msg.markers[0].header.frame_id == 'world'
                continue
            check_message(msg, want[channel.topic][seen[channel.topic]])
            seen[channel.topic] += 1
    assert seen == {t: 50 for t in want}


def test_run_metadata_is_an_mcap_record_and_in_custom_data(bag, runlog):
    with next(bag.glob('*.mcap')).open('rb') as fh:
        records = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert records[METADATA_NAME] == runlog.metadata
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert yaml.safe_load(records['rosbag2']['serialized_metadata']) == info
    assert json.loads(info['custom_data'][METADATA_NAME]) == runlog.metadata
    assert info['message_count'] == MESSAGES
    assert {t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']} == COUNTS
    assert info['duration']['nanoseconds'] == 49_000_000


def test_metadata_falls_back_to_custom_data_without_the_record(tmp_path, runlog, typestore):
    with BagWriter(tmp_path / 'bag', typestore=typestore) as bag:
        bag.set_custom_data(METADATA_NAME, json.dumps({'seed': '7'}))
        ids = {t: bag.add_topic(t, m) for t, m in step_topics(1).items()}
        for t, m in step_topics(1).items():
            enc = encode_joint_trajectory if m == JT else encode_joint_state
            bag.write(ids[t], 0, enc(0, ['arm_1/j'], [1.0], [2.0]) if m == JT else enc(0, ['arm_1/j'], [1.0]))
    assert read_run(tmp_path / 'bag').metadata == {'seed': '7'}


def test_bag_info_reports_topics_counts_and_time_range(bag):
    info = bag_info(bag)
    assert info.complete and info.profile == 'ros2' and info.ros_distro == 'jazzy'
    assert info.message_count == MESSAGES and (info.start_ns, info.end_ns, info.duration_ns) == (0, 49_000_000,
                                                                                                49_000_000)
    assert {t.name: (t.msgtype, t.message_count, t.message_encoding) for t in info.topics} == {
        t: (m, COUNTS[t], 'cdr') for t, m in {**run_topics(2), '/arm_2/actuator_states': JS}.items()}
    assert info.metadata_names == (METADATA_NAME, 'rosbag2')
    assert info.size_bytes == next(bag.glob('*.mcap')).stat().st_size


def test_a_single_mcap_file_or_a_directory_without_metadata_yaml_reads(bag, runlog, tmp_path):
    mcap = next(bag.glob('*.mcap'))
    assert read_run(mcap).metadata == runlog.metadata
    (bag / 'metadata.yaml').unlink()
    assert same(read_run(bag).followers[1].command.effort, runlog.followers[1].command)


def test_a_killed_recording_reads_as_far_as_its_complete_chunks(tmp_path, make_log, typestore):
    log = make_log(steps=400)
    write_run(log, tmp_path / 'run', typestore=typestore, chunk_size=2048)
    mcap = next((tmp_path / 'run').glob('*.mcap'))
    data = mcap.read_bytes()
    cut = tmp_path / 'cut'
    cut.mkdir()
    (cut / 'cut_0.mcap').write_bytes(data[:len(data) // 2])  # no summary, no metadata.yaml
    with pytest.raises(BagFormatError, match='ends before its footer'):
        read_run(cut)
    info = bag_info(cut)
    assert not info.complete
    linear = []
    with pytest.raises(Exception):  # noqa: B017, PT011 - the cut ends in some decode error
        linear.extend(r for r in StreamReader(io.BytesIO(data[:len(data) // 2])).records if isinstance(r, Message))
    assert info.message_count == len(linear) > 0
    part = read_run(cut, allow_truncated=True)
    assert not part.complete
    k = len(part.reference.stamps_ns)
    assert 0 < k < 400
    assert same(part.reference.positions, log.reference_position[:k])
    assert len(part.followers) == 2
    plant = part.followers[1].plant_state
    assert same(plant.position, log.followers[1].true_position[:len(plant.stamps_ns)])


def test_reader_errors_are_one_line_and_name_the_problem(tmp_path, bag, typestore):
    def error(path, **kwargs) -> str:
        with pytest.raises(BagFormatError) as excinfo:
            read_run(path, **kwargs)
        text = str(excinfo.value)
        assert '\n' not in text and text.endswith('.')
        return text

    assert 'does not exist' in error(tmp_path / 'nope')
    (tmp_path / 'empty').mkdir()
    assert 'is not a bag' in error(tmp_path / 'empty')
    (tmp_path / 'notes.txt').write_text('hello')
    assert 'is not an MCAP file' in error(tmp_path / 'notes.txt')
    (tmp_path / 'fake.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\xff' * 40)
    assert 'fake.mcap' in error(tmp_path / 'fake.mcap')

    sqlite = tmp_path / 'sqlite'
    shutil.copytree(bag, sqlite)
    meta = yaml.safe_load((sqlite / 'metadata.yaml').read_text())
    meta['rosbag2_bagfile_information']['storage_identifier'] = 'sqlite3'
    (sqlite / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    assert "uses storage 'sqlite3'" in error(sqlite)
    (sqlite / 'metadata.yaml').write_text('just: text\n')
    assert 'not a rosbag2 metadata file' in error(sqlite)

    with BagWriter(tmp_path / 'partial', typestore=typestore) as partial:
        partial.add_topic('/leader/reference', JT)
        partial.add_topic('/arm_1/joint_states', JS)
        partial.add_topic('/arm_1/command', JT)
    text = error(tmp_path / 'partial')
    assert text.endswith('lacks required topics: /arm_1/shared_state.')  # the plant's and controller_state may lack

    with BagWriter(tmp_path / 'wrongtype', typestore=typestore) as wrong:
        for topic, msgtype in step_topics(1).items():
            wrong.add_topic(topic, JT if topic == '/arm_1/command' else msgtype)
    text = error(tmp_path / 'wrongtype')
    assert 'records /arm_1/command as trajectory_msgs/msg/JointTrajectory, expected sensor_msgs/msg/JointState' in text

    with BagWriter(tmp_path / 'noarms', typestore=typestore) as noarms:
        noarms.add_topic('/leader/reference', JT)
    assert 'lacks required topics: /arm_1/...' in error(tmp_path / 'noarms')

    with BagWriter(tmp_path / 'changing', typestore=typestore) as changing:
        ids = {t: changing.add_topic(t, m) for t, m in step_topics(1).items()}
        for k in range(3):
            for t, m in step_topics(1).items():
                names = ['arm_1/j'] if not (t == '/arm_1/plant_state' and k == 2) else ['arm_1/j', 'arm_1/q']
                data = encode_joint_trajectory(k, names, [1.0]) if m == JT else encode_joint_state(k, names, [1.0])
                changing.write(ids[t], k, data)
    assert '/arm_1/plant_state change their frame id, names or array lengths at message 2' in error(
        tmp_path / 'changing')


def test_to_runlog_refuses_topics_without_a_common_time_base(tmp_path, typestore):
    with BagWriter(tmp_path / 'bag', typestore=typestore) as bag:
        ids = {t: bag.add_topic(t, m) for t, m in step_topics(1).items()}
        for k in range(3):
            for t, m in step_topics(1).items():
                if t == '/arm_1/command' and k == 1:
                    continue
                data = encode_joint_trajectory(k, ['arm_1/j'], [1.0]) if m == JT else encode_joint_state(
                    k, ['arm_1/j'], [1.0])
                bag.write(ids[t], k, data)
    data = read_run(tmp_path / 'bag')
    assert data.followers[0].command.stamps_ns.tolist() == [0, 2]
    with pytest.raises(BagFormatError, match='/arm_1/command does not have the stamps of /leader/reference'):
        data.to_runlog()


def test_write_run_refuses_bad_logs_and_existing_paths(tmp_path, runlog, make_log):
    write_run(runlog, tmp_path / 'run')
    with pytest.raises(BagFormatError, match='exists already'):
        write_run(runlog, tmp_path / 'run')
    bad = make_log()
    bad.followers[1].diagnostics = bad.followers[1].diagnostics[:, :1]
    with pytest.raises(BagFormatError, match=r'follower 1 diagnostics has shape \(50, 1\), expected \(50, 3\)'):
        write_run(bad, tmp_path / 'bad')
    assert not (tmp_path / 'bad').exists()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_small_run_reads_back_unchanged(tmp_path_factory, typestore, make_log, data):
    steps = data.draw(st.integers(min_value=1, max_value=6), label='steps')  # names travel in messages
    log = make_log(data.draw(st.integers(min_value=1, max_value=3), label='followers'), steps,
                   seed=data.draw(st.integers(min_value=0, max_value=2**16), label='seed'))
    for f in log.followers:  # vary widths, down to zero
        width = data.draw(st.integers(min_value=0, max_value=4), label='diagnostics')
        f.diagnostic_names = tuple(f'diag/{c}' for c in range(width))
        f.diagnostics = np.full((steps, width), data.draw(st.floats(allow_nan=True), label='value'))
        cut = data.draw(st.integers(min_value=0, max_value=len(f.internal_names)), label='internals')
        f.internal_names, f.internals = f.internal_names[:cut], f.internals[:, :cut]
    path = tmp_path_factory.mktemp('prop') / 'run'
    write_run(log, path, typestore=typestore, chunk_size=512)
    back = read_run(path).to_runlog()
    assert back.leader_joint_names == log.leader_joint_names
    assert same(back.reference_position, log.reference_position)
    for mine, theirs in zip(back.followers, log.followers, strict=True):
        for name, value in vars(theirs).items():
            if isinstance(value, np.ndarray):
                assert same(getattr(mine, name), value), name
            elif value is None:
                assert getattr(mine, name) is None, name
            else:
                assert tuple(getattr(mine, name)) == tuple(value), name


def test_an_interrupted_export_leaves_no_bag(tmp_path, runlog, monkeypatch):
    from hydro_sync_nodes.bag import writer

    def fail(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(writer.BagWriter, 'write_many', fail)
    with pytest.raises(KeyboardInterrupt):
        write_run(runlog, tmp_path / 'run')
    assert not (tmp_path / 'run').exists()


def test_a_bag_of_contract_3_with_the_actuator_states_in_joint_states_still_reads_and_scores(tmp_path, runlog, typestore):
    """Contract 3 and earlier: joint_states held the joints, then the measured actuator states (NaN velocity)."""
    from hydro_sync_nodes.bag.export import run_messages, step_stamps_ns
    from hydro_sync_nodes.bag.cdr import encode_joint_state_batch

    stamps = step_stamps_ns(runlog)
    every = slice(0, stamps.size)
    with BagWriter(tmp_path / 'old', typestore=typestore) as bag:
        bag.set_metadata(METADATA_NAME, {**runlog.metadata, 'contract_version': '3'})
        for topic, msgtype, encode in run_messages(runlog):
            if topic.endswith('/actuator_states'):
                continue
            if topic.endswith('/joint_states'):
                i = int(topic.split('/')[1].split('_')[1]) - 1
                f = runlog.followers[i]
                names = [f'arm_{i + 1}/{n}' for n in (*f.joint_names, *f.extra_names)]
                nan = np.full((stamps.size, len(f.extra_names)), np.nan)
                batch = encode_joint_state_batch(stamps, names, position=np.hstack((f.measured_position, f.measured_extra)),
                                                 velocity=np.hstack((f.measured_velocity, nan)))
            else:
                batch = encode(stamps, every)
            cid = bag.add_topic(topic, msgtype)
            bag.write_many([cid] * stamps.size, stamps.tolist(), [bytes(batch[k]) for k in range(stamps.size)])
    back = read_run(tmp_path / 'old').to_runlog()
    for mine, theirs in zip(back.followers, runlog.followers, strict=True):
        assert mine.extra_names == theirs.extra_names and mine.joint_names == theirs.joint_names
        assert same(mine.measured_extra, theirs.measured_extra) and same(mine.measured_position, theirs.measured_position)
        assert same(mine.measured_velocity, theirs.measured_velocity)
    from hydro_sync_nodes.evaluation.scoring.score import score_trace
    from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag

    write_run(runlog, tmp_path / 'new')
    old_score, new_score = (score_trace(trace_from_bag(tmp_path / name)) for name in ('old', 'new'))
    assert json.dumps(old_score.mean, sort_keys=True) == json.dumps(new_score.mean, sort_keys=True)
    assert old_score.mean['rmse'] > 0
