"""Check a bag and list every problem, the library behind ``hydrosync bag verify``.

:func:`verify_bag` checks structure, CRCs, schemas, decoding, time stamps and counts and
returns every problem found, each naming what is wrong and where (file and byte offset).
A path that is not a bag at all raises :class:`~hydro_sync_nodes.bag.errors.BagFormatError`
(one sentence); a damaged bag is a :class:`VerifyResult` with problems.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mcap.opcode import Opcode

from hydro_sync_nodes.contract import (
    ACTUATOR_LEAF,
    FOLLOWER_LEAVES,
    MEASURED_LEAVES,
    METADATA_NAME,
    MSG_JOINT_STATE,
    SIMULATED_LEAVES,
    TOPIC_REFERENCE,
    TOPIC_VIZ,
    arm_topic,
    parse_arm_topic,
    split_topic,
)

from .cdr import decode_joint_state, decode_joint_state_batch, decode_joint_trajectory, decode_joint_trajectory_batch
from .errors import BagFormatError
from .reader import contract_topic_type, contract_type, custom_data_metadata
from .records import MAGIC, opname
from .typestore import SCHEMA_ENCODING, jazzy_typestore, msgdef_ros2
from .walk import MAX_PROBLEMS_KEPT, FileWalk, McapFile, Problem, Problems, locate_bag

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

    from .records import Message, Schema
    from .walk import BagLocation

__all__ = [
    'MAX_PROBLEMS_KEPT',
    'Problem',
    'VerifyResult',
    'format_problems',
    'format_verify',
    'verify_bag',
]


@dataclass(frozen=True)
class VerifyResult:
    """What :func:`verify_bag` found.

    Attributes:
        path: the bag path as given.
        problems: the first :data:`MAX_PROBLEMS_KEPT` problems, in the order found.
        problem_count: all problems found (may exceed ``len(problems)``).
        message_count, chunk_count, topic_count: what the bag holds (intact chunks only).
        start_ns, end_ns: earliest and latest log time [ns].
        complete: every file ends with its footer.
        kind: ``'run'`` (a ``hydro_sync`` record), ``'re-recorded run'`` (a run bag played and
            recorded again: its record carries ``rerecorded_from``) or ``'foreign recording'``
            (no ``hydro_sync`` record: checked as any rosbag2/MCAP bag).
        notes: what the checks left out for that kind, one line each (not problems).
    """

    path: Path
    problems: tuple[Problem, ...]
    problem_count: int
    message_count: int
    chunk_count: int
    topic_count: int
    start_ns: int
    end_ns: int
    complete: bool
    kind: str = 'run'
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        """No problem was found."""
        return self.problem_count == 0


def _msgdef_sections(text: str) -> dict[str, list[str]]:
    """``{type: normalized lines}`` of a ``ros2msg`` text ('' is the top-level type)."""
    sections: dict[str, list[str]] = {}
    name, lines = '', []
    for raw in text.splitlines():
        line = ' '.join(raw.split('#', 1)[0].split())
        if raw.strip() and set(raw.strip()) == {'='}:
            sections[name] = lines
            name, lines = '', []
        elif line.startswith('MSG: ') and not lines and not name:
            name = line[5:].strip()
        elif line:
            lines.append(line)
    sections[name] = lines
    return sections


def _schema_problems(schema: Schema, typestore: Typestore) -> list[str]:
    """What is wrong with one schema against the Jazzy typestore (empty if nothing)."""
    if schema.encoding != SCHEMA_ENCODING:
        return [f'schema {schema.name} has encoding {schema.encoding!r}, expected {SCHEMA_ENCODING}']
    try:
        expected = msgdef_ros2(typestore, schema.name)
    except BagFormatError:
        return [f'schema {schema.name} names a type outside the ROS 2 Jazzy typestore']
    try:
        text = schema.data.decode('utf-8')
    except UnicodeDecodeError:
        return [f'schema {schema.name} is not UTF-8 text']
    have, want = _msgdef_sections(text), _msgdef_sections(expected)
    out = []
    missing = [name for name in want if name and name not in have]
    if missing:
        out.append(f'schema {schema.name} lacks the nested definition(s) {", ".join(missing)}')
    differ = [name or schema.name for name in want if name in have and have[name] != want[name]]
    if differ:
        out.append(f'schema {schema.name} defines {", ".join(differ)} unlike ROS 2 Jazzy')
    return out


class _MessageChecks:
    """Per-message checks of :func:`verify_bag`, fed one chunk at a time."""

    def __init__(self, problems: Problems, typestore: Typestore) -> None:
        self.problems = problems
        self.typestore = typestore
        self.last_log: dict[str, int] = {}
        self.shapes: dict[str, tuple[Any, ...]] = {}
        self.early: set[tuple[str, int]] = set()
        # a contract topic's header stamp or publish time other than its log time: a problem in a run
        # bag, expected where another recorder stamped arrival times (decided once the record is known)
        self.timeline: list[tuple[str, int | None, str, str]] = []  # (file, chunk, problem, topic)

    def __call__(self, walk: FileWalk, chunk: int | None, messages: list[Message]) -> None:
        where = walk.f.name
        place = 'outside chunks' if chunk is None else f'in the chunk at byte {chunk}'
        groups: dict[int, list[Message]] = {}
        for m in messages:
            groups.setdefault(m.channel_id, []).append(m)
        for cid, group in groups.items():
            channel = walk.channels.get(cid)
            if channel is None:
                at = chunk if chunk is not None else group[0].offset
                if (where, cid) not in self.early:
                    self.early.add((where, cid))
                    later = 'before its channel record' if walk.channel(cid) else 'on a channel that has no record'
                    self.problems.add(where, at, f'{len(group)} messages {place} come {later} (channel {cid})')
                channel = walk.channel(cid)
                if channel is None:
                    continue
            self._times(where, chunk, place, channel.topic, group)
            contract = contract_type(channel.topic)
            if contract is not None:
                self._contract(where, chunk, place, channel.topic, contract, group)
            else:
                schema = walk.schema(channel.schema_id)
                if schema is not None and schema.name in self.typestore.types and channel.encoding == 'cdr':
                    self._generic(where, chunk, place, channel.topic, schema.name, group)

    def _times(self, where: str, chunk: int | None, place: str, topic: str, group: list[Message]) -> None:
        prev = self.last_log.get(topic)
        for m in group:
            if prev is not None and m.log_ns < prev:
                self.problems.add(where, chunk, f'log time of {topic} goes back from {prev} to {m.log_ns} ns '
                                                f'{place}')
                break
            prev = m.log_ns
        self.last_log[topic] = group[-1].log_ns if prev is None else max(prev, group[-1].log_ns)

    def _contract(self, where: str, chunk: int | None, place: str, topic: str, msgtype: str,
                  group: list[Message]) -> None:
        data = [m.data for m in group]
        joint_state = msgtype == MSG_JOINT_STATE
        try:
            if joint_state:
                batch: Any = decode_joint_state_batch(data, what=topic)
                shape: tuple[Any, ...] = (batch.frame_id, batch.names, batch.position.shape[1],
                                          batch.velocity.shape[1], batch.effort.shape[1])
            else:
                batch = decode_joint_trajectory_batch(data, what=topic)
                shape = (batch.frame_id, batch.joint_names, batch.positions.shape[1], batch.velocities.shape[1],
                         batch.accelerations.shape[1], batch.effort.shape[1])
        except Exception as exc:  # noqa: BLE001 - any decoder failure is a problem to report
            self.problems.add(where, chunk, self._decode_failure(topic, place, group, joint_state, exc))
            return
        known = self.shapes.setdefault(topic, shape)
        if known != shape:
            self.problems.add(where, chunk, f'{topic} changes its frame id, names or array lengths {place}')
        stamps = batch.stamps_ns
        logs = np.fromiter((m.log_ns for m in group), dtype=np.uint64, count=len(group))
        bad = np.flatnonzero(stamps.astype(np.uint64) != logs)
        if bad.size:
            k = int(bad[0])
            self.timeline.append((where, chunk, f'{bad.size} messages of {topic} {place} have a header stamp '
                                                f'other than their log time (first: {int(stamps[k])} != '
                                                f'{group[k].log_ns} ns)', topic))
        late = next((m for m in group if m.publish_ns != m.log_ns), None)
        if late is not None:
            self.timeline.append((where, chunk, f'messages of {topic} {place} have a publish time other than '
                                                f'their log time (first: {late.publish_ns} != {late.log_ns} ns)',
                                  topic))

    @staticmethod
    def _decode_failure(topic: str, place: str, group: list[Message], joint_state: bool, exc: Exception) -> str:
        decode = decode_joint_state if joint_state else decode_joint_trajectory
        for k, m in enumerate(group):
            try:
                decode(m.data)
            except Exception as one:  # noqa: BLE001 - the first message that fails is the one to name
                return f'message {k} of {topic} {place} does not decode ({str(one).rstrip(".") or type(one).__name__})'
        return f'messages of {topic} {place} do not decode as one series ({str(exc).rstrip(".")})'

    def _generic(self, where: str, chunk: int | None, place: str, topic: str, msgtype: str,
                 group: list[Message]) -> None:
        for k, m in enumerate(group):
            try:
                self.typestore.deserialize_cdr(m.data, msgtype)
            except Exception as exc:  # noqa: BLE001 - any deserializer failure is a problem to report
                self.problems.add(where, chunk, f'message {k} of {topic} {place} does not deserialize as '
                                                f'{msgtype} ({type(exc).__name__})')
                return


def _check_file(walk: FileWalk, typestore: Typestore) -> None:
    """Checks of one walked file: header, schemas, channels, summary against the data section."""
    p = walk.problem
    if walk.header is None:
        p(len(MAGIC), 'the file has no readable header record')
    elif walk.header[0] != 'ros2':
        p(len(MAGIC), f'the header profile is {walk.header[0]!r}, expected ros2')
    if not walk.complete:
        p(walk.f.size, 'the file ends before its footer (the writer did not finish); run `hydrosync bag recover`')
    elif not walk.footer or not walk.footer.summary_start:
        p(walk.footer.offset if walk.footer else None, 'the file has no summary section')
    channels = dict(walk.summary_channels)
    channels.update(walk.channels)
    schemas = dict(walk.summary_schemas)
    schemas.update(walk.schemas)
    bad_schemas: set[int] = set()
    for channel in channels.values():
        schema = schemas.get(channel.schema_id)
        if schema is None:
            p(None, f'channel {channel.topic} refers to schema {channel.schema_id}, which is not in the file')
            continue
        if channel.encoding != 'cdr':
            p(None, f'channel {channel.topic} has message encoding {channel.encoding!r}, expected cdr')
        contract = contract_topic_type(channel.topic)
        if contract is not None and schema.name != contract:
            p(None, f'channel {channel.topic} has type {schema.name}, the topic contract says {contract}')
        if schema.id not in bad_schemas:
            for text in _schema_problems(schema, typestore):
                p(None, text)
                bad_schemas.add(schema.id)
    for cid, channel in walk.summary_channels.items():
        data = walk.channels.get(cid)
        if data is not None and data != channel:
            p(None, f'the summary copy of channel {cid} ({channel.topic}) differs from the data section one')
    for sid, schema in walk.summary_schemas.items():
        data_schema = walk.schemas.get(sid)
        if data_schema is not None and data_schema != schema:
            p(None, f'the summary copy of schema {sid} ({schema.name}) differs from the data section one')
    if walk.footer is not None and walk.footer.summary_start:
        _check_summary(walk)


def _check_summary(walk: FileWalk) -> None:
    p = walk.problem
    footer = walk.footer
    assert footer is not None  # noqa: S101 - the caller checks it
    stats = walk.statistics
    if stats is None:
        p(footer.summary_start, 'the summary has no statistics record')
    elif not walk.dropped:
        counted = walk.message_count
        if stats.message_count != counted:
            p(footer.summary_start, f'the statistics record counts {stats.message_count} messages, the file '
                                    f'holds {counted}')
        for cid in sorted(set(stats.channel_counts) | {c for c, n in walk.counts.items() if n}):
            want, got = stats.channel_counts.get(cid, 0), walk.counts.get(cid, 0)
            if want != got:
                p(footer.summary_start, f'the statistics record counts {want} messages on {walk.topic(cid)}, '
                                        f'the file holds {got}')
        expected = {'chunk_count': len(walk.chunks), 'schema_count': len(walk.schemas),
                    'channel_count': len(walk.channels), 'metadata_count': len(walk.metadata),
                    'attachment_count': walk.attachments}
        for name, got in expected.items():
            if getattr(stats, name) != got:
                p(footer.summary_start, f'the statistics record has {name} {getattr(stats, name)}, the file holds {got}')
        if counted and (stats.start_ns, stats.end_ns) != (walk.start_ns, walk.end_ns):
            p(footer.summary_start, f'the statistics record spans {stats.start_ns}-{stats.end_ns} ns, the messages '
                                    f'span {walk.start_ns}-{walk.end_ns} ns')
    chunks = {c.offset: c for c in walk.chunks}
    dropped = {d.offset for d in walk.dropped}
    if len(walk.chunk_indexes) != len(walk.chunks) + sum(1 for d in walk.dropped if d.reason.startswith('chunk')):
        p(footer.summary_start, f'the summary indexes {len(walk.chunk_indexes)} chunks, the file holds '
                                f'{len(walk.chunks)} intact ones')
    for index in walk.chunk_indexes:
        chunk = chunks.get(index.offset)
        if chunk is None:
            if index.offset not in dropped:
                p(footer.summary_start, f'a chunk index points at byte {index.offset}, where no chunk starts')
            continue
        head = chunk.head
        got = (chunk.length, head.start_ns, head.end_ns, head.compression, head.data_len, head.size,
               chunk.indexed, chunk.index_bytes)
        want = (index.length, index.start_ns, index.end_ns, index.compression, index.compressed_size,
                index.uncompressed_size, index.index_offsets, index.index_length)
        if got != want:
            fields = ('length', 'start time', 'end time', 'compression', 'compressed size', 'uncompressed size',
                      'message index offsets', 'message index length')
            wrong = ', '.join(f for f, a, b in zip(fields, got, want, strict=True) if a != b)
            p(index.offset, f'the summary chunk index of this chunk disagrees with it ({wrong})')
    metadata = {offset: (length, name) for offset, length, name, _ in walk.metadata}
    for offset, length, name in walk.metadata_indexes:
        if metadata.get(offset) != (length, name):
            p(footer.summary_start, f'the metadata index of {name!r} points at byte {offset}, where that record '
                                    'does not start')
    records = walk.summary_records
    for opcode, start, length in walk.summary_offsets:
        group = [r for r in records if start <= r[0] < start + length]
        if not length and not group:
            continue  # an empty group (no attachments, say)
        if not group or group[0][0] != start or group[-1][1] != start + length or any(
                r[2] != opcode for r in group):
            p(start, f'the summary offset of the {opname(opcode)} group does not match the records there')
    if footer.summary_offset_start:
        first = next((r[0] for r in records if r[2] == Opcode.SUMMARY_OFFSET), None)
        if first != footer.summary_offset_start:
            p(footer.offset, f'the footer puts the summary offsets at byte {footer.summary_offset_start}, '
                             f'they start at {first}')


def _check_metadata_yaml(bag: BagLocation, walks: list[FileWalk], problems: Problems) -> None:
    where = 'metadata.yaml'
    if bag.meta_path is None:
        if bag.path.is_dir():
            problems.add(where, None, 'the bag directory has no metadata.yaml (the recorder did not finish)')
        return
    if bag.meta_error:
        problems.add(str(bag.path), None, bag.meta_error)
        return
    info = bag.info or {}
    total = sum(w.message_count for w in walks)
    if info.get('message_count') != total:
        problems.add(where, None, f'message_count is {info.get("message_count")!r}, the bag holds {total}')
    types: dict[str, str] = {}
    counts: Counter[str] = Counter()
    for walk in walks:
        for cid, channel in {**walk.summary_channels, **walk.channels}.items():
            schema = walk.schema(channel.schema_id)
            types.setdefault(channel.topic, schema.name if schema else '')
            counts[channel.topic] += walk.counts.get(cid, 0)
    listed: dict[str, Any] = {}
    entries = info.get('topics_with_message_count')
    for entry in entries if isinstance(entries, list) else []:
        meta = entry.get('topic_metadata') if isinstance(entry, dict) else None
        name = meta.get('name') if isinstance(meta, dict) else None
        if not isinstance(name, str):
            problems.add(where, None, 'an entry of topics_with_message_count has no topic name')
            continue
        listed[name] = entry
        if name not in types:
            problems.add(where, None, f'lists topic {name}, which the bag does not record')
            continue
        if entry.get('message_count') != counts[name]:
            problems.add(where, None, f'counts {entry.get("message_count")!r} messages on {name}, the bag holds '
                                      f'{counts[name]}')
        if meta.get('type') != types[name]:
            problems.add(where, None, f'gives {name} type {meta.get("type")!r}, the bag records {types[name]}')
    for name in types:
        if name not in listed:
            problems.add(where, None, f'does not list topic {name}')
    starts = [w.start_ns for w in walks if w.start_ns is not None]
    ends = [w.end_ns for w in walks if w.end_ns is not None]
    if starts and ends:
        start, end = min(starts), max(ends)
        starting, duration = info.get('starting_time'), info.get('duration')
        got_start = starting.get('nanoseconds_since_epoch') if isinstance(starting, dict) else None
        got_duration = duration.get('nanoseconds') if isinstance(duration, dict) else None
        if got_start != start or got_duration != end - start:
            problems.add(where, None, f'gives start {got_start!r} ns and duration {got_duration!r} ns, the messages '
                                      f'start at {start} ns and span {end - start} ns')


FOREIGN_NOTE = ('a foreign recording: the bag has no hydro_sync record (not written by a run, nor by `bag record` '
                'of a played run bag), so it is checked as any rosbag2/MCAP bag: structure, CRCs, schemas, decoding, '
                'log times per topic and counts; not the run contract')


EXTERNAL_NOTE = ('a run against an external plant (real arms): its joint_states (and actuator_states) are the '
                 'hardware\'s messages, logged at their arrival (their header stamps are the hardware\'s clock), '
                 'and it has no plant_state, plant_internals or /viz/arms')


def _check_run(bag: BagLocation, walks: list[FileWalk], problems: Problems,
               timeline: list[tuple[str, int | None, str, str]]) -> tuple[str, tuple[str, ...]]:
    """The ``hydro_sync`` record and, for a run, the full set of contract topics and its sim-time stamps.

    Returns the bag's kind (see :class:`VerifyResult`) and the notes on what was not checked.
    """
    where = walks[0].f.name if len(walks) == 1 else str(bag.path)
    records = [data for w in walks for _, _, name, data in w.metadata if name == METADATA_NAME]
    record = records[-1] if records else None
    if record is None:
        return 'foreign recording', (FOREIGN_NOTE,)
    copy = custom_data_metadata(bag.info)
    if copy and copy != record:
        problems.add('metadata.yaml', None, f'custom_data {METADATA_NAME} differs from the MCAP metadata record')
    source = record.get('rerecorded_from')
    kind = 'run' if source is None else 're-recorded run'
    notes: list[str] = []
    external = record.get('plant') == 'external'
    if external:
        notes.append(EXTERNAL_NOTE)
        timeline = [item for item in timeline if item[3].rsplit('/', 1)[-1] not in MEASURED_LEAVES]
    if source is not None and record.get('rerecorded_stamp') != 'header':
        notes.append(f're-recorded from {source} with arrival times as log times (--stamp '
                     f'{record.get("rerecorded_stamp", "?")}): header stamps are not compared with log times')
    else:
        for item in timeline:
            problems.add(*item[:3])
    topics = {c.topic for w in walks for c in {**w.summary_channels, **w.channels}.values()}
    by_space: dict[str, set[str]] = {}
    for t in topics:
        parts = split_topic(t)
        if parts is not None and parts[1] != TOPIC_VIZ:
            by_space.setdefault(parts[0], set()).add(parts[1])
    for space, bases in sorted(by_space.items()):
        arms = sorted({parsed[0] for t in bases if (parsed := parse_arm_topic(t))})
        followers = arms[-1] + 1 if arms else 1
        # actuator_states only where a follower's plant has measured actuator states
        leaves = [leaf for leaf in FOLLOWER_LEAVES if not (external and leaf in SIMULATED_LEAVES)
                  and leaf != ACTUATOR_LEAF]
        required = [TOPIC_REFERENCE] + [arm_topic(i, leaf) for i in range(followers) for leaf in leaves]
        missing = [space + t for t in required if t not in bases]
        if missing and source is None:
            problems.add(where, None, f'the run lacks contract topic(s) {", ".join(missing)}')
        elif missing:
            notes.append(f're-recorded from {source} without {len(missing)} of its contract topics '
                         f'({", ".join(missing[:3])}{", ..." if len(missing) > 3 else ""})')
    return kind, tuple(notes)


def verify_bag(path: Path | str, *, typestore: Typestore | None = None) -> VerifyResult:
    """Check a bag and return every problem found.

    Checks, per MCAP file: magic, header (profile ``ros2``), footer, summary and closing magic;
    every record's length; every chunk (header, decompression, size, CRC, records, declared
    time range, message indexes); the data-section and summary CRCs; statistics, chunk,
    metadata and summary-offset indexes against what the data section holds; every channel's
    schema (``ros2msg``, a Jazzy type, every nested definition) and encoding (``cdr``); each
    message: known channel, log time not going back per topic, contract-topic messages decode
    with the fast decoders with header stamp and publish time equal to the log time (other
    topics with rosbags' ``deserialize_cdr``). Per bag: ``metadata.yaml`` counts, types, start and
    duration; the ``hydro_sync`` record; a run's full set of contract topics.

    Args:
        path: bag directory, its ``metadata.yaml``, or one ``.mcap`` file.
        typestore: typestore for schemas and decoding; :func:`jazzy_typestore` when ``None``.

    Raises:
        BagFormatError: the path is missing, is not an MCAP file, or holds no MCAP file.
    """
    store = jazzy_typestore() if typestore is None else typestore
    bag = locate_bag(path)
    problems = Problems()
    checks = _MessageChecks(problems, store)
    walks = []
    for file_path in bag.files:
        with McapFile(file_path) as file:
            walk = FileWalk(file, problems, check=True, on_messages=checks)
            walk.run()
            _check_file(walk, store)
            walk.on_messages = None
            walks.append(walk)
    _check_metadata_yaml(bag, walks, problems)
    kind, notes = _check_run(bag, walks, problems, checks.timeline)
    starts = [w.start_ns for w in walks if w.start_ns is not None]
    ends = [w.end_ns for w in walks if w.end_ns is not None]
    topics = {c.topic for w in walks for c in {**w.summary_channels, **w.channels}.values()}
    return VerifyResult(
        path=Path(path),
        problems=tuple(problems.items),
        problem_count=problems.count,
        message_count=sum(w.message_count for w in walks),
        chunk_count=sum(len(w.chunks) for w in walks),
        topic_count=len(topics),
        start_ns=min(starts) if starts else 0,
        end_ns=max(ends) if ends else 0,
        complete=all(w.complete for w in walks),
        kind=kind,
        notes=notes,
    )


def format_problems(result: VerifyResult, limit: int = 20) -> list[str]:
    """One line per problem, the first ``limit`` of them, then a line counting the rest."""
    lines = [str(p) for p in result.problems[:limit]]
    if result.problem_count > len(lines):
        lines.append(f'... and {result.problem_count - len(lines)} more problems')
    return lines


def format_verify(result: VerifyResult) -> str:
    """The one-line summary of a bag that passed."""
    span = (result.end_ns - result.start_ns) / 1e9
    line = (f'ok: {result.path}: {result.message_count} messages on {result.topic_count} topics in '
            f'{result.chunk_count} chunks, {span:.3f} s; structure, CRCs, schemas, decoding, stamps and counts checked')
    if result.kind != 'run':
        line += f' ({result.kind})'
    return '\n'.join([line, *(f'note: {n}' for n in result.notes)])
