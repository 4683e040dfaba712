"""BagWriter: rosbag2 layout, MCAP records, crash tolerance and refusals."""
from __future__ import annotations

import io
import shutil

import pytest
import yaml
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Message, Metadata
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, IndexType, Writer

from hydro_sync_nodes.bag import BagFormatError, BagWriter, encode_joint_state
from hydro_sync_nodes.bag.writer import _McapWriter

JS = 'sensor_msgs/msg/JointState'


def fill(bag: BagWriter, steps: int, topics: tuple[str, ...] = ('/a', '/b')) -> list[tuple[str, int, bytes]]:
    ids = {t: bag.add_topic(t, JS) for t in topics}
    written = []
    for k in range(steps):
        for t in topics:
            data = encode_joint_state(k * 1_000_000, [f'{t}/j'], [float(k)] * (1 + k % 3), [0.5], [])
            bag.write(ids[t], k * 1_000_000, data)
            written.append((t, k * 1_000_000, data))
    return written


def messages_of(reader_records) -> list[Message]:
    return [r for r in reader_records if isinstance(r, Message)]


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_lean_add_message_writes_the_same_bytes_as_the_library(compression):
    outputs = []
    for cls in (Writer, _McapWriter):
        buf = io.BytesIO()
        w = cls(buf, chunk_size=2000, compression=CompressionType[compression.upper()], index_types=IndexType.ALL,
                enable_crcs=True, enable_data_crcs=True)
        w.start(profile='ros2', library='x')
        schema = w.register_schema(JS, 'ros2msg', b'def')
        a = w.register_channel('/a', 'cdr', schema, {'k': 'v'})
        b = w.register_channel('/b', 'cdr', schema)
        for k in range(300):
            w.add_message(a if k % 3 else b, 10 * k + (k % 2), bytes(k % 50), 10 * k, sequence=k)
        w.add_metadata('m', {'x': 'y'})
        w.finish()
        outputs.append(buf.getvalue())
    assert outputs[0] == outputs[1]


@pytest.mark.parametrize('compression', ['zstd', 'none'])
def test_bulk_add_messages_writes_the_same_bytes_as_one_call_per_message(compression):
    outputs = []
    for bulk in (False, True):
        buf = io.BytesIO()
        w = _McapWriter(buf, chunk_size=1500, compression=CompressionType[compression.upper()],
                        index_types=IndexType.ALL, enable_crcs=True, enable_data_crcs=True)
        w.start(profile='ros2', library='x')
        schema = w.register_schema(JS, 'ros2msg', b'def')
        a = w.register_channel('/a', 'cdr', schema)
        b = w.register_channel('/b', 'cdr', schema)
        msgs = [(a if k % 3 else b, 10 * k - 7 * (k % 4), bytes(k % 70)) for k in range(500)]
        if bulk:
            for lo in (0, 1, 137, 320):  # uneven batches, some spanning several chunks
                part = msgs[lo:{0: 1, 1: 137, 137: 320, 320: 500}[lo]]
                w.add_messages([m[0] for m in part], [m[1] for m in part], [m[2] for m in part])
        else:
            for cid, t, data in msgs:
                w.add_message(cid, t, data, t, 0)
        w.finish()
        outputs.append(buf.getvalue())
    assert outputs[0] == outputs[1]


def test_write_many_checks_its_input_before_writing(tmp_path, typestore):
    with BagWriter(tmp_path / 'bag', typestore=typestore) as bag:
        cid = bag.add_topic('/a', JS)
        with pytest.raises(BagFormatError, match='equally long'):
            bag.write_many([cid, cid], [1], [b'x', b'y'])
        with pytest.raises(BagFormatError, match='was not added'):
            bag.write_many([cid, 99], [1, 2], [b'x', b'y'])
        with pytest.raises(BagFormatError, match='negative'):
            bag.write_many([cid], [-1], [b'x'])
        bag.write_many([cid, cid], [5, 3], [b'x', b'y'])
    summary = bag.close()
    assert summary.message_count == 2 and (summary.start_ns, summary.end_ns) == (3, 5)


def test_bag_is_a_ros2_mcap_with_nested_schemas_and_indexes(tmp_path, typestore):
    with BagWriter(tmp_path / 'bag', typestore=typestore, chunk_size=4096) as bag:
        written = fill(bag, 200)
        bag.add_topic('/t', 'trajectory_msgs/msg/JointTrajectory')
    mcap_path = tmp_path / 'bag' / 'bag_0.mcap'
    assert sorted(p.name for p in (tmp_path / 'bag').iterdir()) == ['bag_0.mcap', 'metadata.yaml']
    with mcap_path.open('rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert {s.name: s.encoding for s in summary.schemas.values()} == {
            JS: 'ros2msg', 'trajectory_msgs/msg/JointTrajectory': 'ros2msg'}
        text = next(s.data.decode() for s in summary.schemas.values() if s.name == JS)
        assert 'MSG: std_msgs/Header' in text and 'MSG: builtin_interfaces/Time' in text
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
            qos = yaml.safe_load(channel.metadata['offered_qos_profiles'])
            assert qos[0]['reliability'] == 'reliable' and qos[0]['durability'] == 'volatile'
            assert qos[0]['history'] == 'keep_last'
        assert summary.statistics.message_count == len(written)
        assert len(summary.chunk_indexes) > 5
        assert all(ci.message_index_offsets and ci.compression == 'zstd' for ci in summary.chunk_indexes)
        got = [(c.topic, m.log_time, m.publish_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)]
    assert got == [(t, s, s, d) for t, s, d in written]
    with mcap_path.open('rb') as fh:  # linear read validating the data section CRC
        assert sum(1 for _ in NonSeekingReader(fh, validate_crcs=True).iter_messages()) == len(written)


def test_metadata_yaml_is_rosbag2_version_9_and_counts_match(tmp_path, typestore):
    with BagWriter(tmp_path / 'bag', typestore=typestore) as bag:
        fill(bag, 30)
        bag.set_custom_data('note', 'x')
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap' and info['ros_distro'] == 'jazzy'
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['message_count'] == 60 and info['files'][0]['message_count'] == 60
    assert info['starting_time'] == {'nanoseconds_since_epoch': 0}
    assert info['duration'] == {'nanoseconds': 29_000_000}
    assert [(t['topic_metadata']['name'], t['message_count']) for t in info['topics_with_message_count']] == [
        ('/a', 30), ('/b', 30)]
    meta = info['topics_with_message_count'][0]['topic_metadata']
    assert meta['type'] == JS and meta['serialization_format'] == 'cdr'
    assert meta['type_description_hash'] == typestore.hash_rihs01(JS)
    assert meta['offered_qos_profiles'][0]['depth'] == 10
    assert info['custom_data'] == {'note': 'x'}
    with (tmp_path / 'bag' / 'bag_0.mcap').open('rb') as fh:
        records = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert yaml.safe_load(records['rosbag2']['serialized_metadata']) == info


def test_metadata_record_is_written_at_once(tmp_path, typestore):
    bag = BagWriter(tmp_path / 'bag', typestore=typestore)
    bag.open()
    bag.set_metadata('hydro_sync', {'seed': '3', 'config_yaml': 'a: 1\n'})
    data = (tmp_path / 'bag' / 'bag_0.mcap').read_bytes()  # before close: already on disk
    records = []
    with pytest.raises(McapError):  # the open file ends after the record
        records.extend(StreamReader(io.BytesIO(data)).records)
    assert [(r.name, r.metadata) for r in records if isinstance(r, Metadata)] == [
        ('hydro_sync', {'seed': '3', 'config_yaml': 'a: 1\n'})]
    bag.close()
    with (tmp_path / 'bag' / 'bag_0.mcap').open('rb') as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert meta['hydro_sync'] == {'seed': '3', 'config_yaml': 'a: 1\n'}


def test_writer_refuses_an_existing_path(tmp_path, typestore):
    (tmp_path / 'bag').mkdir()
    with pytest.raises(BagFormatError, match=r'bag exists already, not overwriting\.$'):
        BagWriter(tmp_path / 'bag', typestore=typestore)
    (tmp_path / 'file').write_text('x')
    with pytest.raises(BagFormatError, match='exists already'):
        BagWriter(tmp_path / 'file', typestore=typestore)


def test_writer_refuses_bad_use(tmp_path, typestore):
    with pytest.raises(BagFormatError, match='unknown compression'):
        BagWriter(tmp_path / 'x', typestore=typestore, compression='gzip')
    with pytest.raises(BagFormatError, match='chunk_size'):
        BagWriter(tmp_path / 'x', typestore=typestore, chunk_size=0)
    bag = BagWriter(tmp_path / 'bag', typestore=typestore)
    with pytest.raises(BagFormatError, match='is not open'):
        bag.add_topic('/a', JS)
    with bag:
        cid = bag.add_topic('/a', JS)
        with pytest.raises(BagFormatError, match='registered already'):
            bag.add_topic('/a', JS)
        with pytest.raises(BagFormatError, match="not in the typestore"):
            bag.add_topic('/b', 'foo_msgs/msg/Bar')
        with pytest.raises(BagFormatError, match="topic '/zzz' was not added"):
            bag.write('/zzz', 0, b'')
        with pytest.raises(BagFormatError, match='was not added'):
            bag.write(99, 0, b'')
        with pytest.raises(BagFormatError, match='negative'):
            bag.write(cid, -1, encode_joint_state(0, []))
        with pytest.raises(BagFormatError, match='reserved'):
            bag.set_metadata('rosbag2', {})
        with pytest.raises(BagFormatError, match='not a string'):
            bag.set_metadata('hydro_sync', {'n': 3})
        bag.write('/a', 5, encode_joint_state(5, ['x']))
    assert bag.summary.topic_message_counts == {'/a': 1}


def test_closing_after_an_exception_still_writes_summary_and_metadata_yaml(tmp_path, typestore):
    with pytest.raises(RuntimeError, match='boom'), BagWriter(tmp_path / 'bag', typestore=typestore) as bag:
        fill(bag, 10)
        raise RuntimeError('boom')
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 20
    with (tmp_path / 'bag' / 'bag_0.mcap').open('rb') as fh:
        assert make_reader(fh).get_summary().statistics.message_count == 20


def chunk_ends(path) -> list[tuple[int, int]]:
    """(end offset, messages so far) after each chunk of a complete file."""
    with path.open('rb') as fh:
        summary = make_reader(fh).get_summary()
    ends, total = [], 0
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        with path.open('rb') as fh:
            fh.seek(ci.chunk_start_offset)
            rec = next(StreamReader(fh, skip_magic=True, emit_chunks=True).records)
        assert isinstance(rec, Chunk)
        total += sum(isinstance(r, Message) for r in breakup_chunk(rec))
        ends.append((ci.chunk_start_offset + ci.chunk_length, total))
    return ends


def read_until_cut(data: bytes) -> list[Message]:
    got = []
    with pytest.raises(Exception):  # noqa: B017, PT011 - a cut file ends in some decode error
        for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
            if isinstance(record, Message):
                got.append(record)
    return got


def test_a_file_cut_anywhere_still_yields_its_complete_chunks(tmp_path, typestore):
    with BagWriter(tmp_path / 'bag', typestore=typestore, chunk_size=1500) as bag:
        written = fill(bag, 120)
    full = (tmp_path / 'bag' / 'bag_0.mcap').read_bytes()
    ends = chunk_ends(tmp_path / 'bag' / 'bag_0.mcap')
    assert len(ends) > 10
    for cut in (ends[3][0] + 1, (ends[5][0] + ends[6][0]) // 2, ends[8][0] - 1, ends[-1][0] - 20):
        got = read_until_cut(full[:cut])
        complete = max(n for end, n in ends if end <= cut)
        assert len(got) == complete
        assert [(m.log_time, m.data) for m in got[:complete]] == [(s, d) for _, s, d in written[:complete]]
    with pytest.raises(McapError):  # an indexed reader refuses the cut file
        make_reader(io.BytesIO(full[:ends[4][0]])).get_summary()


def test_completed_chunks_reach_the_file_while_the_writer_is_open(tmp_path, typestore):
    bag = BagWriter(tmp_path / 'bag', typestore=typestore, chunk_size=1500)
    bag.open()
    written = fill(bag, 100)
    on_disk = (tmp_path / 'bag' / 'bag_0.mcap').read_bytes()  # what a SIGKILL now would leave
    got = read_until_cut(on_disk)
    assert len(got) > len(written) * 0.8
    assert [(m.log_time, m.data) for m in got] == [(s, d) for _, s, d in written[:len(got)]]
    bag.flush()  # closes the open chunk: everything is on disk
    assert len(read_until_cut((tmp_path / 'bag' / 'bag_0.mcap').read_bytes())) == len(written)
    bag.close()
    shutil.rmtree(tmp_path / 'bag')
