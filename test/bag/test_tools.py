"""bag info / verify / recover as a library: reports, every check, recovery of cut and damaged bags."""
from __future__ import annotations

import hashlib
import io
import json
import random
import resource
import shutil
import struct
import tempfile
import zlib
from pathlib import Path

import numpy as np
import pytest
import yaml
import zstandard
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import Reader

from hydro_sync_nodes.bag import BagFormatError, BagWriter, encode_joint_state, read_run, write_run
from hydro_sync_nodes.bag.info import bag_report, format_report
from hydro_sync_nodes.bag.recover import RecoverError, format_recover, recover_bag
from hydro_sync_nodes.bag.verify import format_problems, format_verify, verify_bag
from hydro_sync_nodes.contract import METADATA_NAME, TOPIC_VIZ, run_topics


def _load_conftest():
    """This directory's conftest as a module (test directories are not packages)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location('_bag_conftest', Path(__file__).with_name('conftest.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_conftest = _load_conftest()
make_runlog = _conftest.make_runlog
REPO = Path(__file__).resolve().parents[2]
S0 = REPO / 'config' / 'scenarios' / 's0_step_disturbances.yaml'
MAGIC = b'\x89MCAP0\r\n'
JS = 'sensor_msgs/msg/JointState'
HANG_GUARD_S = 20.0  # only catches a hang; each call takes well under a second here
S0_VIZ = 46  # /viz/arms every 33 steps of 1500
S0_MESSAGES = 19 * 1500 + S0_VIZ
SMALL = 14 * 150 + 5  # small_bag: 14 step topics of 150 messages (arm 2's actuator_states one) and 5 marker messages


# --------------------------------------------------------------------------- fixtures and shared functions


@pytest.fixture(scope='module')
def s0_log():
    """1.5 s of scenario S0 (3 followers, 1 kHz): 19 step topics of 1500 messages, 46 markers."""
    from hydro_sync_nodes.engine.scenario import load_scenario, scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate

    scenario = load_scenario(S0)
    return simulate(scenario_from_dict({**scenario.resolved(), 'duration': 1.5}, 'S0 for 1.5 s', S0.parent))


@pytest.fixture(scope='module')
def s0_bag(tmp_path_factory, s0_log) -> Path:
    path = tmp_path_factory.mktemp('tools') / 's0'
    write_run(s0_log, path)
    return path


@pytest.fixture(scope='module')
def s0_small_chunks(tmp_path_factory, s0_log) -> Path:
    path = tmp_path_factory.mktemp('tools') / 's0c'
    write_run(s0_log, path, chunk_size=4096)
    return path


@pytest.fixture(scope='module')
def small_bag(tmp_path_factory) -> Path:
    """150 steps of 2 followers (2100 step messages, 5 markers) in chunks of 4 KiB: about 75 chunks."""
    path = tmp_path_factory.mktemp('tools') / 'small'
    write_run(make_runlog(steps=150), path, chunk_size=4096)
    return path


@pytest.fixture(scope='module')
def plain_bag(tmp_path_factory) -> Path:
    """As ``small_bag`` with uncompressed chunks: a flipped record byte is a CRC mismatch."""
    path = tmp_path_factory.mktemp('tools') / 'plain'
    write_run(make_runlog(steps=150), path, chunk_size=4096, compression='none')
    return path


def mcap_of(bag: Path) -> Path:
    return next(bag.glob('*.mcap'))


def chunk_table(mcap: Path) -> list[tuple[int, int, int]]:
    """``(offset, end, messages)`` of every chunk, found with the ``mcap`` library alone."""
    data = mcap.read_bytes()
    with mcap.open('rb') as fh:
        summary = make_reader(fh).get_summary()
    table = []
    for index in summary.chunk_indexes:
        start, end = index.chunk_start_offset, index.chunk_start_offset + index.chunk_length
        n = 0
        records = StreamReader(io.BytesIO(data[start:end]), skip_magic=True).records
        try:
            for record in records:
                n += isinstance(record, Message)
        except EndOfFile:
            pass
        table.append((start, end, n))
    return table


def summary_start(mcap: Path) -> int:
    data = mcap.read_bytes()
    return struct.unpack_from('<Q', data, len(data) - 8 - 20)[0]


def copy_mcap(src: Path, dst_dir: Path, data: bytes) -> Path:
    """A bag directory holding only ``data`` as its MCAP file (as a killed recorder leaves it)."""
    dst_dir.mkdir(parents=True)
    (dst_dir / f'{dst_dir.name}_0.mcap').write_bytes(data)
    return dst_dir


def copy_bag(src: Path, dst: Path, data: bytes) -> Path:
    """A copy of bag ``src`` (with its metadata.yaml) whose MCAP file holds ``data``."""
    shutil.copytree(src, dst)
    mcap_of(dst).write_bytes(data)
    return dst


def problems_text(result) -> str:
    return '\n'.join(str(p) for p in result.problems)


def hang_guard(seconds: float = HANG_GUARD_S):
    """Fail (TimeoutError) instead of hanging when the block takes longer than ``seconds``."""
    return _conftest.hang_guard(seconds)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# --------------------------------------------------------------------------- info


def test_info_lists_every_topic_with_counts_rates_and_the_scenario(s0_bag):
    report = bag_report(s0_bag)
    assert report.complete and report.source == 'summary' and report.storage == 'mcap'
    assert report.ros_distro == 'jazzy' and report.profile == 'ros2'
    assert report.message_count == S0_MESSAGES and report.chunk_count >= 1
    assert (report.start_ns, report.end_ns) == (0, 1_499_000_000)
    assert {t.name: (t.msgtype, t.message_count) for t in report.topics} == {
        t: (m, S0_VIZ if t == TOPIC_VIZ else 1500) for t, m in run_topics(3).items()}
    assert all(t.rate_hz == pytest.approx(30.0 if t.name == TOPIC_VIZ else 1000.0, rel=0.02)
               and t.serialization == 'cdr' for t in report.topics)
    assert report.metadata['scenario'] == 'S0' and report.metadata['controller']
    assert report.metadata_names == (METADATA_NAME, 'rosbag2')
    text = format_report(report)
    assert 'Topic: /leader/reference | Type: trajectory_msgs/msg/JointTrajectory | Count: 1500' in text
    assert 'scenario S0' in text and 'Complete:          yes' in text
    assert json.loads(json.dumps(report.to_dict()))['topics'][0]['count'] == 1500


def test_info_of_a_bare_mcap_file_matches_the_directory(s0_bag):
    a, b = bag_report(s0_bag).to_dict(), bag_report(mcap_of(s0_bag)).to_dict()
    assert a['topics'] == b['topics'] and a['hydro_sync'] == b['hydro_sync']
    assert b['ros_distro'] is None


def test_info_of_a_truncated_bag_counts_its_complete_chunks(small_bag, tmp_path):
    table = chunk_table(mcap_of(small_bag))
    cut = (table[20][1] + table[21][1]) // 2  # inside chunk 21
    bag = copy_mcap(small_bag, tmp_path / 'cut', mcap_of(small_bag).read_bytes()[:cut])
    report = bag_report(bag)
    assert not report.complete and report.source == 'scan'
    assert report.message_count == sum(n for _, _, n in table[:21])
    assert report.chunk_count == 21
    assert 'Complete:          no' in format_report(report)


# --------------------------------------------------------------------------- verify


def test_verify_passes_on_fresh_bags(s0_bag, s0_small_chunks, small_bag, plain_bag):
    for bag in (s0_small_chunks, small_bag, plain_bag, mcap_of(small_bag)):
        result = verify_bag(bag)
        assert result.ok, problems_text(result)
    result = verify_bag(s0_bag)
    assert result.ok, problems_text(result)
    assert result.message_count == S0_MESSAGES and result.topic_count == 20 and result.complete


def test_verify_names_a_crc_mismatch_inside_a_chunk(plain_bag, tmp_path):
    mcap = mcap_of(plain_bag)
    start, end, _ = chunk_table(mcap)[5]
    data = bytearray(mcap.read_bytes())
    data[(start + end) // 2] ^= 0x10
    bag = copy_bag(plain_bag, tmp_path / 'flip', bytes(data))
    result = verify_bag(bag)
    assert not result.ok
    crc = [p for p in result.problems if 'fails its CRC check' in p.text and p.offset == start]
    assert crc, problems_text(result)
    assert crc[0].where == mcap.name and 'messages per its message index' in crc[0].text
    assert any('data section' in p.text for p in result.problems)  # the data-section CRC as well


def test_verify_names_a_damaged_zstd_chunk(small_bag, tmp_path):
    mcap = mcap_of(small_bag)
    start, end, _ = chunk_table(mcap)[7]
    data = bytearray(mcap.read_bytes())
    data[end - 40] ^= 0xFF
    bag = copy_mcap(small_bag, tmp_path / 'flip', bytes(data))
    result = verify_bag(bag)
    assert any(p.offset == start and p.text.startswith('chunk ') for p in result.problems), problems_text(result)


def test_verify_fails_on_a_file_cut_before_its_footer(small_bag, tmp_path):
    data = mcap_of(small_bag).read_bytes()
    bag = copy_mcap(small_bag, tmp_path / 'cut', data[:len(data) - 100])
    result = verify_bag(bag)
    text = problems_text(result)
    assert not result.ok and 'ends before its footer' in text and 'no metadata.yaml' in text


def test_verify_fails_when_metadata_yaml_counts_disagree(small_bag, tmp_path):
    bag = shutil.copytree(small_bag, tmp_path / 'meta')
    doc = yaml.safe_load((bag / 'metadata.yaml').read_text())
    info = doc['rosbag2_bagfile_information']
    info['message_count'] += 1
    info['topics_with_message_count'][2]['message_count'] = 7
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(doc))
    result = verify_bag(bag)
    topic = info['topics_with_message_count'][2]['topic_metadata']['name']
    assert [p.where for p in result.problems] == ['metadata.yaml', 'metadata.yaml']
    assert f'message_count is {SMALL + 1}, the bag holds {SMALL}' in problems_text(result)
    assert f'counts 7 messages on {topic}, the bag holds 150' in problems_text(result)


def _patch_summary_record(mcap: Path, opcode: int, patch) -> bytes:
    """The file with one summary record's body patched and the summary CRC made to match."""
    data = bytearray(mcap.read_bytes())
    footer = len(data) - 8 - 29
    start = summary_start(mcap)
    pos = start
    while pos < footer:
        op, length = struct.unpack_from('<BQ', data, pos)
        if op == opcode:
            patch(data, pos + 9)
            break
        pos += 9 + length
    crc = zlib.crc32(bytes(data[start:footer + 25]))
    struct.pack_into('<I', data, footer + 25, crc)
    return bytes(data)


def test_verify_checks_counts_against_the_statistics_record(small_bag, tmp_path):
    def one_more(data, body):
        struct.pack_into('<Q', data, body, struct.unpack_from('<Q', data, body)[0] + 1)

    bag = copy_bag(small_bag, tmp_path / 'stats', _patch_summary_record(mcap_of(small_bag), Opcode.STATISTICS,
                                                                         one_more))
    result = verify_bag(bag)
    assert [p.text for p in result.problems] == [f'the statistics record counts {SMALL + 1} messages, the file holds {SMALL}']


def test_verify_checks_the_chunk_index_against_the_chunk(small_bag, tmp_path):
    def later_end(data, body):
        struct.pack_into('<Q', data, body + 8, struct.unpack_from('<Q', data, body + 8)[0] + 1)

    bag = copy_mcap(small_bag, tmp_path / 'index', _patch_summary_record(mcap_of(small_bag), Opcode.CHUNK_INDEX,
                                                                          later_end))
    text = problems_text(verify_bag(bag))
    assert 'summary chunk index of this chunk disagrees with it (end time)' in text


def test_verify_checks_schemas_have_every_nested_definition(tmp_path, typestore, monkeypatch):
    import hydro_sync_nodes.bag.writer as writer

    monkeypatch.setattr(writer, 'msgdef_ros2', lambda store, msgtype: typestore.generate_msgdef(
        msgtype, ros_version=2)[0].split('=' * 80)[0])
    with BagWriter(tmp_path / 'b', typestore=typestore) as bag:
        bag.set_metadata(METADATA_NAME, {'scenario': 'X'})
        cid = bag.add_topic('/extra', JS)
        bag.write(cid, 5, encode_joint_state(5, ['a'], [1.0]))
    text = problems_text(verify_bag(tmp_path / 'b'))
    assert 'schema sensor_msgs/msg/JointState lacks the nested definition(s) std_msgs/Header, ' \
           'builtin_interfaces/Time' in text


def _commands_out_of_time(path, record=None, typestore=None):
    with BagWriter(path, typestore=typestore) as bag:
        if record is not None:
            bag.set_metadata(METADATA_NAME, record)
        ref = bag.add_topic('/arm_1/command', JS)
        bag.write(ref, 2_000, encode_joint_state(2_000, ['arm_1/valve'], effort=[0.5]))
        bag.write(ref, 1_000, encode_joint_state(1_000, ['arm_1/valve'], effort=[0.5]))  # back in time
        bag.write(ref, 3_000, encode_joint_state(2_500, ['arm_1/valve'], effort=[0.5]))  # stamp != log time
    return path


def test_verify_checks_a_run_bag_for_stamps_log_times_and_contract_topics(tmp_path, typestore):
    result = verify_bag(_commands_out_of_time(tmp_path / 'b', {'scenario': 'X'}, typestore))
    text = problems_text(result)
    assert result.kind == 'run' and not result.ok
    assert 'log time of /arm_1/command goes back from 2000 to 1000 ns' in text
    assert 'have a header stamp other than their log time (first: 2500 != 3000 ns)' in text
    assert 'the run lacks contract topic(s) /leader/reference, /arm_1/joint_states' in text


def test_verify_calls_a_bag_without_the_hydro_sync_record_a_foreign_recording(tmp_path, typestore):
    result = verify_bag(_commands_out_of_time(tmp_path / 'b', None, typestore))
    text = problems_text(result)
    assert result.kind == 'foreign recording' and result.notes and 'foreign recording' in result.notes[0]
    assert 'log time of /arm_1/command goes back from 2000 to 1000 ns' in text  # still a problem in any bag
    assert 'header stamp other than their log time' not in text and 'lacks contract topic' not in text
    assert 'metadata record' not in text


def test_verify_passes_a_foreign_recording_and_says_what_it_is(tmp_path, typestore):
    with BagWriter(tmp_path / 'b', typestore=typestore) as bag:
        cid = bag.add_topic('/arm_1/command', JS)
        for k, t in enumerate((5_000, 7_000, 9_000)):  # arrival times: not the header stamps
            bag.write(cid, t, encode_joint_state(k, ['arm_1/valve'], effort=[0.5]))
    result = verify_bag(tmp_path / 'b')
    assert result.ok and result.kind == 'foreign recording'
    assert format_verify(result).splitlines()[0].endswith('(foreign recording)')
    assert format_verify(result).splitlines()[1].startswith('note: a foreign recording: the bag has no hydro_sync record')


def test_verify_of_a_re_recorded_run_compares_stamps_only_where_they_are_header_stamps(tmp_path, typestore):
    header = {'scenario': 'X', 'rerecorded_from': '/runs/s0', 'rerecorded_stamp': 'header'}
    text = problems_text(verify_bag(_commands_out_of_time(tmp_path / 'h', header, typestore)))
    assert 'header stamp other than their log time' in text
    assert 'lacks contract topic' not in text  # a re-recording may hold some topics only: a note
    receive = {**header, 'rerecorded_stamp': 'receive'}
    result = verify_bag(_commands_out_of_time(tmp_path / 'r', receive, typestore))
    assert result.kind == 're-recorded run'
    assert result.problems and all('goes back from 2000 to 1000 ns' in p.text for p in result.problems)
    assert any('header stamps are not compared' in n for n in result.notes)
    assert any('without 6 of its contract topics' in n for n in result.notes), result.notes


def test_verify_caps_the_problem_lines(tmp_path, small_bag):
    data = bytearray(mcap_of(small_bag).read_bytes())
    for start, end, _ in chunk_table(mcap_of(small_bag))[:40]:
        data[end - 30] ^= 0xFF
    result = verify_bag(copy_mcap(small_bag, tmp_path / 'many', bytes(data)))
    lines = format_problems(result, 20)
    assert result.problem_count > 40 and len(lines) == 21
    assert lines[-1] == f'... and {result.problem_count - 20} more problems'


# --------------------------------------------------------------------------- recover


def test_recover_of_cuts_at_40_offsets_saves_exactly_the_complete_chunks(small_bag, tmp_path):
    mcap = mcap_of(small_bag)
    data = mcap.read_bytes()
    table = chunk_table(mcap)
    first_start, first_end, _ = table[0]
    cuts = sorted({5, 20, (first_start + first_end) // 2, first_end, (summary_start(mcap) + len(data)) // 2,
                   len(data) - 1, *np.linspace(first_end + 1, len(data) - 2, 34).astype(int).tolist()})
    assert len(cuts) == 40
    before = digest(mcap)
    for i, cut in enumerate(cuts):
        expected = sum(n for _, end, n in table if end <= cut)
        bag = copy_mcap(small_bag, tmp_path / f'cut{i}', data[:cut])
        source = mcap_of(bag)
        if expected == 0:
            with pytest.raises(BagFormatError, match='not an MCAP file' if cut < 8 else 'no intact message'):
                recover_bag(bag)
            assert not (tmp_path / f'cut{i}.recovered').exists()
            continue
        with hang_guard():
            result = recover_bag(bag)
        assert result.out == tmp_path / f'cut{i}.recovered'
        assert result.messages == expected, (cut, result.messages, expected)
        assert result.chunks == sum(1 for _, end, _ in table if end <= cut)
        assert result.damage_offset is not None and result.damage_offset <= cut  # the lost tail starts there
        check = verify_bag(result.out)
        assert check.ok, (cut, problems_text(check))
        run = read_run(result.out)
        markers = sum(t.message_count for t in bag_report(result.out).topics if t.name == TOPIC_VIZ)
        assert len(run.reference.stamps_ns) + sum(
            len(getattr(f, leaf).stamps_ns) for f in run.followers for leaf in (
                'joint_states', 'actuator_states', 'shared_state', 'command', 'controller_state', 'plant_state',
                'plant_internals',
            )) + markers == expected
        recovered_from = json.loads(run.metadata['recovered_from'])
        assert recovered_from['messages'] == expected and recovered_from['damage_offset'] == result.damage_offset
        assert {k: v for k, v in run.metadata.items() if k != 'recovered_from'} == make_runlog().metadata
        assert source.read_bytes() == data[:cut]  # the input is never modified
        if i % 8 == 0:
            with Reader(result.out) as reader:
                assert sum(1 for _ in reader.messages()) == expected
        shutil.rmtree(result.out)
    assert digest(mcap) == before


def test_a_recovered_sim_bag_reads_and_scores(s0_small_chunks, tmp_path):
    from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag
    from hydro_sync_nodes.evaluation.scoring.score import score_trace

    data = mcap_of(s0_small_chunks).read_bytes()
    bag = copy_mcap(s0_small_chunks, tmp_path / 'killed', data[:int(len(data) * 0.6)])
    with pytest.raises(BagFormatError, match='ends before its footer'):
        read_run(bag)
    result = recover_bag(bag, tmp_path / 'fixed')
    lines = format_recover(result)
    assert lines[0] == f'recovered {bag} -> {tmp_path / "fixed"}'
    assert f'damage starts at byte {result.damage_offset}' in '\n'.join(lines)
    assert 'hydro_sync metadata carried over' in lines[-1]
    trace = trace_from_bag(tmp_path / 'fixed')
    assert 0.5 < trace.t[-1] < 1.5 and trace.metadata['scenario'] == 'S0'
    score = score_trace(trace)
    assert score.scenario == 'S0' and np.isfinite(score.followers[1].rmse)
    report = bag_report(tmp_path / 'fixed')
    assert report.complete and report.message_count == result.messages
    assert 'Recovered from:' in format_report(report)


def test_recover_keeps_the_chunks_after_a_damaged_one(plain_bag, tmp_path):
    mcap = mcap_of(plain_bag)
    table = chunk_table(mcap)
    start, end, lost = table[10]
    data = bytearray(mcap.read_bytes())
    data[(start + end) // 2] ^= 0x01
    bag = copy_mcap(plain_bag, tmp_path / 'flip', bytes(data))
    result = recover_bag(bag)
    assert result.messages == SMALL - lost
    [dropped] = result.dropped
    assert (dropped.offset, dropped.end, dropped.messages) == (start, end, lost)
    assert 'fails its CRC check' in dropped.reason
    assert verify_bag(result.out).ok


@pytest.mark.parametrize('length', [2**60, 2**32 + 7, 3])
def test_recover_resynchronizes_after_a_damaged_length_field(small_bag, tmp_path, length):
    mcap = mcap_of(small_bag)
    table = chunk_table(mcap)
    start, _, lost = table[3]
    data = bytearray(mcap.read_bytes())
    struct.pack_into('<Q', data, start + 1, length)
    bag = copy_mcap(small_bag, tmp_path / 'len', bytes(data))
    result = recover_bag(bag)
    assert result.messages == SMALL - lost
    assert result.dropped[0].offset == start and result.dropped[-1].end == table[4][0]
    assert verify_bag(result.out).ok
    check = verify_bag(bag)
    assert not check.ok and check.problems[0].offset == start


def test_recover_uses_the_summary_when_the_first_chunk_held_the_channels(small_bag, tmp_path):
    mcap = mcap_of(small_bag)
    start, end, lost = chunk_table(mcap)[0]
    data = bytearray(mcap.read_bytes())
    data[end - 20] ^= 0x40  # the first chunk carries every schema and channel record
    result = recover_bag(copy_mcap(small_bag, tmp_path / 'first', bytes(data)))
    assert result.messages == SMALL - lost and len(result.topics) == 15
    assert verify_bag(result.out).ok


def test_recover_refuses_an_existing_output_and_handles_a_bare_file(small_bag, tmp_path):
    mcap = shutil.copy(mcap_of(small_bag), tmp_path / 'run.mcap')
    result = recover_bag(mcap)
    assert result.out == tmp_path / 'run.mcap.recovered' and result.damage_offset is None
    assert result.messages == SMALL and not result.dropped
    with pytest.raises(BagFormatError, match='exists already'):
        recover_bag(mcap)


# --------------------------------------------------------------------------- hostile input


def _minimal_mcap(chunk_body: bytes) -> bytes:
    """Magic, header, one chunk record with the given body, data end, footer, magic."""
    header = struct.pack('<I', 4) + b'ros2' + struct.pack('<I', 0)
    out = MAGIC + struct.pack('<BQ', Opcode.HEADER, len(header)) + header
    out += struct.pack('<BQ', Opcode.CHUNK, len(chunk_body)) + chunk_body
    out += struct.pack('<BQI', Opcode.DATA_END, 4, 0)
    return out + struct.pack('<BQQQI', Opcode.FOOTER, 20, 0, 0, 0) + MAGIC


def _chunk_body(compression: bytes, payload: bytes, size: int) -> bytes:
    return struct.pack('<QQQII', 0, 0, size, 0, len(compression)) + compression + struct.pack('<Q', len(payload)) \
        + payload


def _zstd_zeros(n_mib: int, content_size: bool) -> bytes:
    """A zstd frame of ``n_mib`` MiB of zeros, with its size in the frame header or not (streamed)."""
    if content_size:
        return zstandard.ZstdCompressor().compress(bytes(n_mib << 20))
    compressor = zstandard.ZstdCompressor().compressobj()
    block = bytes(1 << 20)
    return b''.join(compressor.compress(block) for _ in range(n_mib)) + compressor.flush()


@pytest.mark.parametrize(('name', 'body', 'expected'), [
    ('declared 2^60', _chunk_body(b'', b'', 2**60), 'more than the'),
    ('declared 1 GiB - 1', _chunk_body(b'zstd', _zstd_zeros(1, True), 2**30 - 1), 'more than the'),
    ('zstd bomb, size hidden', _chunk_body(b'zstd', _zstd_zeros(600, False), 1 << 20), 'decompresses to more than'),
    ('zstd frame of another size', _chunk_body(b'zstd', _zstd_zeros(1, True), 1000), 'has a zstd frame of 1048576'),
    ('unknown compression', _chunk_body(b'brotli', b'x' * 100, 100), "unsupported compression 'brotli'"),
])
def test_decompression_bombs_and_huge_sizes_cost_no_memory(tmp_path, name, body, expected):
    path = tmp_path / 'bomb.mcap'
    path.write_bytes(_minimal_mcap(body))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    result = verify_bag(path)
    with pytest.raises(RecoverError, match='no intact message'):
        recover_bag(path)
    assert bag_report(path).message_count == 0
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100 * 1024  # KiB: under 100 MiB more
    assert any(expected in p.text and p.offset == 29 for p in result.problems), (name, problems_text(result))


@pytest.mark.parametrize('text', [
    '{{{{ [[[ : : garbage\n',
    '[' * 200_000,  # deeply nested: the pure-Python YAML scanner would take hours on this
    'rosbag2_bagfile_information: {storage_identifier: mcap, relative_file_paths: 5}\n',
    'rosbag2_bagfile_information: {storage_identifier: mcap, starting_time: 2001-13-45}\n',
    b'\xff\xfe\x00garbage'.decode('latin-1'),
])
def test_a_garbage_metadata_yaml_is_reported_not_fatal(small_bag, tmp_path, text):
    bag = shutil.copytree(small_bag, tmp_path / 'garbage')
    (bag / 'metadata.yaml').write_text(text, encoding='latin-1')
    report = bag_report(bag)
    assert report.message_count == SMALL and report.notes
    result = verify_bag(bag)
    assert not result.ok and all('metadata.yaml' in str(p) for p in result.problems), problems_text(result)
    assert recover_bag(bag).messages == SMALL
    with pytest.raises(BagFormatError):
        read_run(bag)
    (bag / mcap_of(bag).name).unlink()
    with pytest.raises(BagFormatError):
        verify_bag(bag)


def test_paths_that_are_not_bags_raise_one_sentence_errors(tmp_path):
    (tmp_path / 'empty.mcap').write_bytes(b'')
    (tmp_path / 'text.mcap').write_text('not a bag at all\n')
    (tmp_path / 'dir').mkdir()
    cases = {'empty.mcap': 'is empty', 'text.mcap': 'is not an MCAP file', 'dir': 'is not a bag', 'nope': 'does not exist'}
    for name, match in cases.items():
        for fn in (bag_report, verify_bag, recover_bag):
            with pytest.raises(BagFormatError, match=match) as excinfo:
                fn(tmp_path / name)
            assert '\n' not in str(excinfo.value) and str(excinfo.value).endswith('.')


@pytest.fixture(scope='module')
def tiny_bag(tmp_path_factory) -> tuple[Path, bytes]:
    """30 steps of 1 follower (210 messages) in 4 KiB chunks, and its MCAP bytes."""
    path = tmp_path_factory.mktemp('tools') / 'tiny'
    write_run(make_runlog(n_followers=1, steps=30), path, chunk_size=4096)
    return path, mcap_of(path).read_bytes()


_RSS_START = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


@settings(max_examples=100, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(position=st.floats(0, 1, exclude_max=True), bit=st.integers(0, 7))
def test_any_flipped_bit_gives_a_clean_result_quickly_in_bounded_memory(tiny_bag, position, bit):
    src, data = tiny_bag
    offset = int(position * len(data))
    flipped = bytearray(data)
    flipped[offset] ^= 1 << bit
    with tempfile.TemporaryDirectory() as tmp:
        bag = copy_mcap(src, Path(tmp) / 'flip', bytes(flipped))  # metadata.yaml is tested elsewhere
        outcomes = []
        for fn in (bag_report, verify_bag, recover_bag):
            try:
                with hang_guard():
                    outcomes.append(fn(bag))
            except BagFormatError as exc:  # RecoverError included; nothing else may escape
                assert '\n' not in str(exc)
                outcomes.append(exc)
        report, result, recovered = outcomes
        if isinstance(result, BagFormatError):
            assert offset < 8 and 'not an MCAP file' in str(result)  # only a flip of the magic
            return
        assert not result.ok, f'a flip at byte {offset} went unnoticed'
        if not isinstance(recovered, BagFormatError):
            check = verify_bag(recovered.out)
            assert check.ok, (offset, problems_text(check))
    # ru_maxrss is in KiB: the peak of the whole run may grow by 200 MiB at most
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - _RSS_START < 200 * 1024


def test_random_damage_never_escapes_as_another_exception(small_bag, tmp_path):
    """Cuts, overwritten length fields and bursts of random bytes (a sample of what a fuzzer does)."""
    data = mcap_of(small_bag).read_bytes()
    rng = random.Random(7)
    for i in range(9):
        damaged = bytearray(data)
        kind = i % 3
        if kind == 0:
            offset = rng.randrange(len(damaged))
            damaged[offset:offset + 8] = struct.pack('<Q', rng.choice([2**60, 2**40, 2**31, rng.randrange(1 << 20)]))
            del damaged[len(data):]
        elif kind == 1:
            for _ in range(rng.randrange(2, 40)):
                damaged[rng.randrange(len(damaged))] = rng.randrange(256)
        else:
            del damaged[rng.randrange(len(damaged)):]
        bag = copy_mcap(small_bag, tmp_path / f'd{i}', bytes(damaged))
        for fn in (bag_report, verify_bag, recover_bag):
            try:
                with hang_guard():
                    fn(bag)
            except BagFormatError:
                pass
