"""Inspect, check and rebuild bags: the library behind ``hydrosync bag info|verify|recover``.

- :func:`bag_report` summarizes a bag (from the MCAP summary when it is intact, else from a
  linear pass) and :func:`format_report` prints it the way ``ros2 bag info`` does.
- :func:`verify_bag` checks structure, CRCs, schemas, decoding, time stamps and counts and
  returns every problem found, each naming what is wrong and where (file and byte offset).
- :func:`recover_bag` rebuilds a readable bag from a damaged or truncated one (a recorder
  killed mid-run, a copy cut short, flipped bytes), keeping every intact chunk.

Reading is fault tolerant and bounded, whatever the input holds:

- the file is memory-mapped read-only, never modified and never read whole into memory;
- every length field is checked against what remains of the file (or of its record) before
  anything is sliced, so a length of 2^60 is a damaged record, not an allocation;
- chunks are decompressed by :func:`~hydro_sync_nodes.bag.scan.decompress_chunk`: the output
  stops one byte past the declared uncompressed size, and that size must stay within
  :func:`~hydro_sync_nodes.bag.scan.chunk_size_limit` (256 times the file size, at least
  1 MiB, at most 1 GiB);
- chunks are handled one at a time (decompressed, checked, then written or discarded), so
  memory is a few chunks whatever the bag's length;
- every loop advances through the file, so no input makes them loop forever.

After a damaged record (a length that overruns the file, an unknown opcode, fields that do not
fit), the walk searches forward for the next record that proves intact: a chunk whose
decompressed records match its CRC, or a schema, channel or metadata record whose fields fill
it exactly. So a flipped byte costs the chunk it hit, not the rest of the file.

Errors: a path that is not a bag at all raises :class:`~hydro_sync_nodes.bag.errors.BagFormatError`
(one sentence); a damaged bag is a :class:`VerifyResult` with problems; :func:`recover_bag`
raises :class:`RecoverError` (a ``BagFormatError``) when nothing can be saved.
"""
from __future__ import annotations

import json
import mmap
import os
import re
import shutil
import struct
import zlib
from collections import Counter
from contextlib import suppress
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import yaml
from mcap.opcode import Opcode
from rosbags.rosbag2.metadata import parse_qos

from hydro_sync_nodes.contract import FOLLOWER_LEAVES, METADATA_NAME, MSG_JOINT_STATE, TOPIC_REFERENCE

from .cdr import decode_joint_state, decode_joint_state_batch, decode_joint_trajectory, decode_joint_trajectory_batch
from .errors import BagFormatError
from .reader import bag_files
from .scan import MAGIC, chunk_size_limit, decompress_chunk
from .typestore import SCHEMA_ENCODING, jazzy_typestore, msgdef_ros2
from .writer import DEFAULT_QOS, BagWriter

if TYPE_CHECKING:
    from collections.abc import Callable

    from rosbags.interfaces import Qos
    from rosbags.typesys.store import Typestore

__all__ = [
    'MAX_PROBLEMS_KEPT',
    'BagReport',
    'DroppedRange',
    'Problem',
    'RecoverError',
    'RecoverResult',
    'TopicReport',
    'VerifyResult',
    'bag_report',
    'format_problems',
    'format_recover',
    'format_report',
    'format_verify',
    'recover_bag',
    'verify_bag',
]

MAX_PROBLEMS_KEPT = 1000
"""Problems kept by :func:`verify_bag` (more are counted, not stored)."""

MAX_METADATA_YAML = 16 << 20
"""A ``metadata.yaml`` larger than this [B] is not parsed (a real one is kilobytes)."""

_RECORD = struct.Struct('<BQ')  # opcode, body length
_MESSAGE = struct.Struct('<HIQQ')  # channel, sequence, log time, publish time
_CHUNK_HEAD = struct.Struct('<QQQII')  # start, end, uncompressed size, uncompressed crc, compression length
_FOOTER = struct.Struct('<BQQQI')  # opcode, length, summary start, summary offset start, summary crc
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_HEAD = _RECORD.size  # 9
_MESSAGE_HEAD = _MESSAGE.size  # 22
_FOOTER_BODY = _FOOTER.size - _HEAD  # 20
_FOOTER_CRC_END = _HEAD + 16  # the summary CRC covers the footer up to its summary_offset_start
_CRC_BLOCK = 1 << 24
_OPCODE_NAMES = {int(op): op.name.lower().replace('_', ' ') for op in Opcode}
_SUMMARY_ONLY = frozenset({Opcode.STATISTICS, Opcode.CHUNK_INDEX, Opcode.METADATA_INDEX, Opcode.SUMMARY_OFFSET,
                           Opcode.ATTACHMENT_INDEX})
# A record that the walk can resynchronize on: opcode, then a length below 2^40 (top 3 bytes 0).
_RESYNC = re.compile(rb'(?=[\x03\x04\x06\x0c\x0f][\x00-\xff]{5}\x00\x00\x00)')
_ARM_TOPIC = re.compile(r'^/arm_(\d+)/([^/]+)$')
_YAML_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def _opname(opcode: int) -> str:
    return _OPCODE_NAMES.get(opcode, f'0x{opcode:02x}')


def _a_record(opcode: int) -> str:
    """``'a chunk record'``, ``'an attachment record'``, ``'a record of unknown opcode 0x16'``."""
    if opcode not in _OPCODE_NAMES:
        return f'a record of unknown opcode 0x{opcode:02x}'
    name = _OPCODE_NAMES[opcode]
    return f'{"an" if name[0] in "aeiou" else "a"} {name} record'


def _contract_type(topic: str) -> str | None:
    """Message type the contract gives ``topic``, ``None`` outside the contract."""
    if topic == TOPIC_REFERENCE:
        return 'trajectory_msgs/msg/JointTrajectory'
    match = _ARM_TOPIC.match(topic)
    if match and match.group(2) in FOLLOWER_LEAVES:
        return FOLLOWER_LEAVES[match.group(2)][0]
    return None


# =========================================================================== results


class Problem(NamedTuple):
    """One thing wrong with a bag.

    Attributes:
        where: file name (``s0_0.mcap``, ``metadata.yaml``) or the bag path.
        offset: byte offset in that file where the problem is, ``None`` if it has no place.
        text: what is wrong, one clause without a final period.
    """

    where: str
    offset: int | None
    text: str

    def __str__(self) -> str:
        at = f' at byte {self.offset}' if self.offset is not None else ''
        return f'{self.where}{at}: {self.text}'


@dataclass
class DroppedRange:
    """A byte range of an input file that :func:`recover_bag` could not use.

    Attributes:
        file: the MCAP file.
        offset, end: the range [offset, end) [B].
        reason: what was wrong there.
        messages: messages lost there when the message indexes tell, else ``None``.
    """

    file: Path
    offset: int
    end: int
    reason: str
    messages: int | None = None

    def __str__(self) -> str:
        lost = f', {self.messages} messages lost' if self.messages is not None else ''
        return f'{self.file.name} bytes {self.offset}-{self.end} ({self.end - self.offset} bytes): {self.reason}{lost}'


@dataclass(frozen=True)
class TopicReport:
    """One topic of a bag: type, message count, rate and serialization format."""

    name: str
    msgtype: str
    message_count: int
    rate_hz: float
    serialization: str


@dataclass(frozen=True)
class BagReport:
    """What :func:`bag_report` found.

    Attributes:
        path: the bag path as given.
        files: ``(path, size [B])`` of each MCAP file.
        storage: storage identifier (``mcap``).
        ros_distro: from ``metadata.yaml``, ``None`` without one.
        profile, library: of the first file's MCAP header.
        complete: every file ends with its footer.
        source: ``'summary'`` when every count came from intact MCAP summaries, ``'scan'``
            when at least one file was read record by record.
        start_ns, end_ns: earliest and latest log time [ns] (0, 0 without messages).
        message_count, chunk_count: messages and chunks.
        topics: per topic, sorted by name.
        metadata: the ``hydro_sync`` metadata (empty if none).
        metadata_names: names of the MCAP metadata records.
        notes: what could not be read (e.g. an unreadable ``metadata.yaml``).
    """

    path: Path
    files: tuple[tuple[Path, int], ...]
    storage: str
    ros_distro: str | None
    profile: str
    library: str
    complete: bool
    source: str
    start_ns: int
    end_ns: int
    message_count: int
    chunk_count: int
    topics: tuple[TopicReport, ...]
    metadata: dict[str, str]
    metadata_names: tuple[str, ...]
    notes: tuple[str, ...] = ()

    @property
    def size_bytes(self) -> int:
        """Total size of the MCAP files [B]."""
        return sum(size for _, size in self.files)

    @property
    def duration_ns(self) -> int:
        """``end_ns - start_ns`` [ns]."""
        return self.end_ns - self.start_ns

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready data (times in seconds and nanoseconds)."""
        return {
            'path': str(self.path),
            'files': [{'path': str(p), 'size_bytes': s} for p, s in self.files],
            'size_bytes': self.size_bytes,
            'storage': self.storage,
            'ros_distro': self.ros_distro,
            'profile': self.profile,
            'library': self.library,
            'complete': self.complete,
            'source': self.source,
            'start_s': self.start_ns / 1e9,
            'end_s': self.end_ns / 1e9,
            'duration_s': self.duration_ns / 1e9,
            'start_ns': self.start_ns,
            'end_ns': self.end_ns,
            'message_count': self.message_count,
            'chunk_count': self.chunk_count,
            'topics': [{'name': t.name, 'type': t.msgtype, 'count': t.message_count, 'rate_hz': t.rate_hz,
                        'serialization': t.serialization} for t in self.topics],
            'hydro_sync': dict(self.metadata),
            'metadata_names': list(self.metadata_names),
            'notes': list(self.notes),
        }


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

    @property
    def ok(self) -> bool:
        """No problem was found."""
        return self.problem_count == 0


@dataclass(frozen=True)
class RecoverResult:
    """What :func:`recover_bag` saved and dropped.

    Attributes:
        source: the damaged bag.
        out: the rebuilt bag directory.
        messages: messages written to ``out``.
        chunks: intact input chunks they came from.
        loose_messages: of ``messages``, those stored outside chunks in the input.
        topics: ``{topic: messages saved}`` (topics without messages included).
        dropped: byte ranges that could not be used, in file order.
        dropped_messages: messages of intact chunks that were not written (unknown channel,
            a type outside the typestore, or a contract message that does not decode).
        damage_offset: byte offset where the first damage starts, ``None`` if there is none.
        metadata: the ``hydro_sync`` metadata written to ``out`` (with ``recovered_from``).
    """

    source: Path
    out: Path
    messages: int
    chunks: int
    loose_messages: int
    topics: dict[str, int]
    dropped: tuple[DroppedRange, ...]
    dropped_messages: tuple[str, ...]
    damage_offset: int | None
    metadata: dict[str, str]


class RecoverError(BagFormatError):
    """:func:`recover_bag` found nothing to save (no intact chunk or message)."""


# =========================================================================== record fields


class _Damaged(Exception):  # noqa: N818 - internal signal, never leaves this module
    """A record whose fields do not fit it; the text says how."""


class _Fields:
    """Reads the fields of one record body, refusing to run past its end."""

    __slots__ = ('buf', 'end', 'pos')

    def __init__(self, buf: bytes, pos: int = 0, end: int | None = None) -> None:
        self.buf = buf
        self.pos = pos
        self.end = len(buf) if end is None else end

    def take(self, n: int) -> int:
        start = self.pos
        if n > self.end - start:
            msg = f'a field of {n} bytes overruns the record ({self.end - start} bytes left)'
            raise _Damaged(msg)
        self.pos = start + n
        return start

    def u8(self) -> int:
        return self.buf[self.take(1)]

    def u16(self) -> int:
        return int(_U16.unpack_from(self.buf, self.take(2))[0])

    def u32(self) -> int:
        return int(_U32.unpack_from(self.buf, self.take(4))[0])

    def u64(self) -> int:
        return int(_U64.unpack_from(self.buf, self.take(8))[0])

    def raw(self) -> bytes:
        n = self.u32()
        start = self.take(n)
        return self.buf[start:start + n]

    def text(self) -> str:
        try:
            return self.raw().decode('utf-8')
        except UnicodeDecodeError:
            msg = 'a string field is not UTF-8'
            raise _Damaged(msg) from None

    def str_map(self) -> dict[str, str]:
        n = self.u32()
        sub = _Fields(self.buf, self.take(n), self.pos)
        out: dict[str, str] = {}
        while sub.pos < sub.end:
            key = sub.text()
            out[key] = sub.text()
        return out

    def id_map(self) -> dict[int, int]:
        """A map of uint16 to uint64 (channel counts, message index offsets)."""
        n = self.u32()
        if n % 10:
            msg = f'a map of {n} bytes is not whole entries of 10 bytes'
            raise _Damaged(msg)
        start = self.take(n)
        return {int(_U16.unpack_from(self.buf, p)[0]): int(_U64.unpack_from(self.buf, p + 2)[0])
                for p in range(start, start + n, 10)}

    def finish(self, exact: bool) -> None:
        if exact and self.pos != self.end:
            msg = f'{self.end - self.pos} bytes are left over after its fields'
            raise _Damaged(msg)


class _Schema(NamedTuple):
    id: int
    name: str
    encoding: str
    data: bytes


class _Channel(NamedTuple):
    id: int
    schema_id: int
    topic: str
    encoding: str
    metadata: dict[str, str]


class _Statistics(NamedTuple):
    message_count: int
    schema_count: int
    channel_count: int
    attachment_count: int
    metadata_count: int
    chunk_count: int
    start_ns: int
    end_ns: int
    channel_counts: dict[int, int]


class _ChunkIndex(NamedTuple):
    start_ns: int
    end_ns: int
    offset: int
    length: int
    index_offsets: dict[int, int]
    index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


class _ChunkHead(NamedTuple):
    start_ns: int
    end_ns: int
    size: int
    crc: int
    compression: str
    data_start: int  # absolute offset of the compressed records
    data_len: int


def _parse_header(body: bytes, exact: bool) -> tuple[str, str]:
    f = _Fields(body)
    profile, library = f.text(), f.text()
    f.finish(exact)
    return profile, library


def _parse_schema(body: bytes, exact: bool) -> _Schema:
    f = _Fields(body)
    schema = _Schema(f.u16(), f.text(), f.text(), f.raw())
    f.finish(exact)
    if schema.id == 0:
        msg = 'schema id 0 is reserved'
        raise _Damaged(msg)
    return schema


def _parse_channel(body: bytes, exact: bool) -> _Channel:
    f = _Fields(body)
    cid, sid = f.u16(), f.u16()
    channel = _Channel(cid, sid, f.text(), f.text(), f.str_map())
    f.finish(exact)
    return channel


def _parse_metadata(body: bytes, exact: bool) -> tuple[str, dict[str, str]]:
    f = _Fields(body)
    name = f.text()
    data = f.str_map()
    f.finish(exact)
    return name, data


def _parse_statistics(body: bytes) -> _Statistics:
    f = _Fields(body)
    stats = _Statistics(f.u64(), f.u16(), f.u32(), f.u32(), f.u32(), f.u32(), f.u64(), f.u64(), f.id_map())
    f.finish(False)
    return stats


def _parse_chunk_index(body: bytes) -> _ChunkIndex:
    f = _Fields(body)
    start, end, offset, length = f.u64(), f.u64(), f.u64(), f.u64()
    offsets = f.id_map()
    index = _ChunkIndex(start, end, offset, length, offsets, f.u64(), f.text(), f.u64(), f.u64())
    f.finish(False)
    return index


def _parse_metadata_index(body: bytes) -> tuple[int, int, str]:
    f = _Fields(body)
    index = (f.u64(), f.u64(), f.text())
    f.finish(False)
    return index


def _parse_summary_offset(body: bytes) -> tuple[int, int, int]:
    f = _Fields(body)
    offset = (f.u8(), f.u64(), f.u64())
    f.finish(False)
    return offset


def _parse_message_index(body: bytes) -> tuple[int, list[tuple[int, int]]]:
    f = _Fields(body)
    cid = f.u16()
    n = f.u32()
    if n % 16:
        msg = f'its {n} bytes of entries are not whole entries of 16 bytes'
        raise _Damaged(msg)
    start = f.take(n)
    f.finish(True)
    entries = [(int(a), int(b)) for a, b in struct.iter_unpack('<QQ', body[start:start + n])]
    return cid, entries


class _Message(NamedTuple):
    channel_id: int
    sequence: int
    log_ns: int
    publish_ns: int
    data: bytes
    offset: int  # of the record in the chunk's records (or in the file, outside chunks)


def _chunk_records(raw: bytes) -> tuple[list[_Message], list[tuple[int, int, bytes]]]:
    """Messages and the other records (schemas, channels) of a chunk's decompressed records."""
    messages: list[_Message] = []
    others: list[tuple[int, int, bytes]] = []
    pos, size = 0, len(raw)
    unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
    while pos < size:
        if size - pos < _HEAD:
            msg = f'ends inside a record header at record byte {pos}'
            raise _Damaged(msg)
        opcode, length = unpack_record(raw, pos)
        body = pos + _HEAD
        if length > size - body:
            msg = f'holds {_a_record(opcode)} at record byte {pos} that overruns it'
            raise _Damaged(msg)
        end = body + length
        if opcode == Opcode.MESSAGE:
            if length < _MESSAGE_HEAD:
                msg = f'holds a message record of {length} bytes at record byte {pos}, shorter than its header'
                raise _Damaged(msg)
            cid, seq, log, pub = unpack_message(raw, body)
            messages.append(_Message(cid, seq, log, pub, raw[body + _MESSAGE_HEAD:end], pos))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            others.append((pos, opcode, raw[body:end]))
        else:
            msg = f'holds {_a_record(opcode)} at record byte {pos}, which chunks do not carry'
            raise _Damaged(msg)
        pos = end
    return messages, others


# =========================================================================== one MCAP file


class _Problems:
    """Problems in the order found; the first :data:`MAX_PROBLEMS_KEPT` are kept."""

    def __init__(self) -> None:
        self.items: list[Problem] = []
        self.count = 0

    def add(self, where: str, offset: int | None, text: str) -> None:
        self.count += 1
        if len(self.items) < MAX_PROBLEMS_KEPT:
            self.items.append(Problem(where, offset, text))


class _McapFile:
    """One MCAP file, memory-mapped read-only. Use as a context manager."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.name = path.name
        try:
            self._fh = path.open('rb')
        except OSError as exc:
            msg = f'cannot read {path}: {exc.strerror}.'
            raise BagFormatError(msg) from None
        try:
            self.size = os.fstat(self._fh.fileno()).st_size
            if self.size == 0:
                msg = f'{path} is empty, not an MCAP file.'
                raise BagFormatError(msg)
            self.mm = mmap.mmap(self._fh.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as exc:
            self._fh.close()
            msg = f'cannot read {path}: {exc.strerror}.'
            raise BagFormatError(msg) from None
        except BaseException:
            self._fh.close()
            raise
        self.chunk_limit = chunk_size_limit(self.size)

    def __enter__(self) -> _McapFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.mm.close()
        self._fh.close()

    def crc(self, start: int, end: int) -> int:
        value = 0
        for pos in range(start, end, _CRC_BLOCK):
            value = zlib.crc32(self.mm[pos:min(end, pos + _CRC_BLOCK)], value)
        return value


class _Footer(NamedTuple):
    offset: int
    summary_start: int
    summary_offset_start: int
    summary_crc: int


@dataclass
class _ChunkContext:
    """The last chunk, while its message index records follow it."""

    offset: int
    table: dict[int, tuple[int, int]]  # record offset -> (channel, log time)
    counts: Counter[int]
    indexed: dict[int, int] = field(default_factory=dict)  # channel -> offset of its index record
    index_bytes: int = 0
    lost: DroppedRange | None = None  # set when the chunk was dropped


@dataclass
class _ChunkSeen:
    offset: int
    length: int
    head: _ChunkHead
    messages: int
    indexed: dict[int, int] = field(default_factory=dict)
    index_bytes: int = 0


class _FileWalk:
    """One linear, fault-tolerant pass over an MCAP file.

    ``run`` reads the footer and summary (if present), then the data section record by record;
    each intact chunk (and each message outside chunks) is handed to ``on_messages`` as it is
    read, and counted. Damage becomes problems and dropped ranges; the walk resynchronizes on the
    next intact record.
    """

    def __init__(
        self,
        file: _McapFile,
        problems: _Problems,
        *,
        check: bool = False,
        on_messages: Callable[[_FileWalk, int | None, list[_Message]], None] | None = None,
    ) -> None:
        self.f = file
        self.problems = problems
        self.check = check
        self.on_messages = on_messages
        self.header: tuple[str, str] | None = None
        self.schemas: dict[int, _Schema] = {}
        self.channels: dict[int, _Channel] = {}
        self.metadata: list[tuple[int, int, str, dict[str, str]]] = []  # offset, record length, name, data
        self.summary_schemas: dict[int, _Schema] = {}
        self.summary_channels: dict[int, _Channel] = {}
        self.statistics: _Statistics | None = None
        self.chunk_indexes: list[_ChunkIndex] = []
        self.metadata_indexes: list[tuple[int, int, str]] = []
        self.summary_offsets: list[tuple[int, int, int]] = []
        self.summary_records: list[tuple[int, int, int]] = []  # offset, end, opcode
        self.summary_ok = False
        self.footer: _Footer | None = None
        self.limit = file.size
        self.data_end: int | None = None
        self.data_crc: int | None = None
        self.chunks: list[_ChunkSeen] = []
        self.dropped: list[DroppedRange] = []
        self.counts: Counter[int] = Counter()
        self.loose_messages = 0
        self.attachments = 0
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self._ctx: _ChunkContext | None = None
        self._walked = len(MAGIC)  # end of the last record the data walk took
        self._resynced: tuple[int, _ChunkHead, bytes] | None = None

    # ------------------------------------------------------------------ lookups

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    @property
    def complete(self) -> bool:
        return self.footer is not None

    def problem(self, offset: int | None, text: str) -> None:
        self.problems.add(self.f.name, offset, text)

    def channel(self, cid: int) -> _Channel | None:
        """The channel ``cid`` from the data section, else from the summary."""
        return self.channels.get(cid) or self.summary_channels.get(cid)

    def schema(self, sid: int) -> _Schema | None:
        return self.schemas.get(sid) or self.summary_schemas.get(sid)

    def _drop(self, offset: int, end: int, reason: str, *, report: bool = True) -> DroppedRange:
        dropped = DroppedRange(self.f.path, offset, end, reason)
        self.dropped.append(dropped)
        if report:
            self.problem(offset, reason)
        return dropped

    # ------------------------------------------------------------------ run

    def run(self, *, summary_only: bool = False) -> None:
        """Walk the file. With ``summary_only``, read only the header, footer and summary."""
        self._magic()
        self._read_footer()
        if self.footer is not None and self.footer.summary_start:
            self._read_summary()
        if summary_only:
            self._read_header_only()
            return
        self._walk_data()
        self._close_context()
        if self.footer is None and (not self.dropped or self.dropped[-1].end < self.f.size):
            # cut at a record boundary (or in the summary): nothing damaged, but the rest is missing
            part = 'summary' if self.data_end is not None else 'data section'
            self._drop(self._walked, self.f.size, f'truncated: the file ends in its {part}, before the footer',
                       report=False)
        if self.check:
            self._check_data_end()

    def _magic(self) -> None:
        mm, size = self.f.mm, self.f.size
        head = mm[:len(MAGIC)]
        if head == MAGIC:
            return
        wrong = sum(a != b for a, b in zip(head, MAGIC, strict=False)) + len(MAGIC) - len(head)
        if size > len(MAGIC) and wrong <= 2 and mm[len(MAGIC)] == Opcode.HEADER:
            self.problem(0, 'the magic bytes are damaged')
            return
        msg = f'{self.f.path} is not an MCAP file (bad magic).'
        raise BagFormatError(msg)

    def _read_footer(self) -> None:
        mm, size = self.f.mm, self.f.size
        offset = size - len(MAGIC) - _FOOTER.size
        if offset < len(MAGIC) or mm[size - len(MAGIC):size] != MAGIC:
            return
        opcode, length, start, offsets_start, crc = _FOOTER.unpack_from(mm, offset)
        if opcode != Opcode.FOOTER or length != _FOOTER_BODY:
            self.problem(offset, 'the file ends with the closing magic but no footer record precedes it')
            return
        self.footer = _Footer(offset, start, offsets_start, crc)
        self.limit = offset
        if start and not len(MAGIC) < start <= offset:
            self.problem(offset, f'the footer puts the summary at byte {start}, outside the file')
            self.footer = self.footer._replace(summary_start=0, summary_offset_start=0)

    def _read_summary(self) -> None:
        """Parse the summary section; after a damaged record, go on at the next intact one."""
        footer = self.footer
        assert footer is not None  # noqa: S101 - run() checks it
        mm, end_all = self.f.mm, footer.offset
        pos = footer.summary_start
        ok = True
        while pos < end_all:
            if end_all - pos < _HEAD:
                self.problem(pos, 'the summary ends inside a record header')
                ok = False
                break
            opcode, length = _RECORD.unpack_from(mm, pos)
            end = pos + _HEAD + length
            try:
                if length > end_all - pos - _HEAD:
                    msg = f'it declares {length} bytes, more than the {end_all - pos - _HEAD} left before the footer'
                    raise _Damaged(msg)
                self._summary_record(pos, opcode, mm[pos + _HEAD:end])
            except _Damaged as exc:
                self.problem(pos, f'summary {_opname(opcode)} record is damaged: {exc}')
                ok = False
                nxt = self._resync(pos + 1)
                if nxt is None:
                    break
                pos = nxt
                continue
            self.summary_records.append((pos, end, opcode))
            pos = end
        if footer.summary_crc:
            computed = self.f.crc(footer.summary_start, footer.offset + _FOOTER_CRC_END)
            if computed != footer.summary_crc:
                self.problem(footer.summary_start, 'the summary section fails its CRC check')
                ok = False
        self.summary_ok = ok

    def _summary_record(self, pos: int, opcode: int, body: bytes) -> None:
        if opcode == Opcode.SCHEMA:
            schema = _parse_schema(body, False)
            self.summary_schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = _parse_channel(body, False)
            self.summary_channels[channel.id] = channel
        elif opcode == Opcode.STATISTICS:
            if self.statistics is not None:
                self.problem(pos, 'the summary holds a second statistics record')
            self.statistics = _parse_statistics(body)
        elif opcode == Opcode.CHUNK_INDEX:
            self.chunk_indexes.append(_parse_chunk_index(body))
        elif opcode == Opcode.METADATA_INDEX:
            self.metadata_indexes.append(_parse_metadata_index(body))
        elif opcode == Opcode.SUMMARY_OFFSET:
            self.summary_offsets.append(_parse_summary_offset(body))
        elif opcode == Opcode.ATTACHMENT_INDEX:
            pass
        else:
            msg = 'this record does not belong in a summary'
            raise _Damaged(msg)

    def _read_header_only(self) -> None:
        mm = self.f.mm
        if self.limit - len(MAGIC) < _HEAD:
            return
        opcode, length = _RECORD.unpack_from(mm, len(MAGIC))
        if opcode == Opcode.HEADER and length <= self.limit - len(MAGIC) - _HEAD:
            try:
                self.header = _parse_header(mm[len(MAGIC) + _HEAD:len(MAGIC) + _HEAD + length], False)
            except _Damaged:
                self.header = None

    def read_metadata_by_index(self) -> list[tuple[str, dict[str, str]]] | None:
        """Metadata records at the offsets the summary gives; ``None`` if one is not where it says."""
        mm, out = self.f.mm, []
        for offset, length, name in self.metadata_indexes:
            if not len(MAGIC) <= offset or length < _HEAD or length > self.f.size - offset:
                return None
            opcode, body_len = _RECORD.unpack_from(mm, offset)
            if opcode != Opcode.METADATA or body_len != length - _HEAD:
                return None
            try:
                got, data = _parse_metadata(mm[offset + _HEAD:offset + length], False)
            except _Damaged:
                return None
            if got != name:
                return None
            out.append((name, data))
        return out

    # ------------------------------------------------------------------ data section

    def _walk_data(self) -> None:
        mm, limit = self.f.mm, self.limit
        pos = len(MAGIC)
        while pos < limit:
            if limit - pos < _HEAD:
                self._damaged(pos, f'the file ends inside a record header ({limit - pos} of {_HEAD} bytes)')
                return
            opcode, length = _RECORD.unpack_from(mm, pos)
            body = pos + _HEAD
            if length > limit - body:
                where = 'footer' if self.footer is not None else 'end of the file'
                nxt = self._damaged(pos, f'{_a_record(opcode)} declares {length} bytes but only '
                                         f'{limit - body} remain before the {where}')
                if nxt is None:
                    return
                pos = nxt
                continue
            end = body + length
            if pos == len(MAGIC) and opcode != Opcode.HEADER:
                self.problem(pos, f'the first record is {_a_record(opcode)}, not a header')
            if opcode != Opcode.MESSAGE_INDEX:
                self._close_context()
            if opcode == Opcode.CHUNK:
                self._chunk(pos, body, end)
            elif opcode == Opcode.MESSAGE_INDEX:
                self._message_index(pos, body, end)
            elif opcode == Opcode.DATA_END:
                if length < 4:
                    nxt = self._damaged(pos, f'the data end record holds {length} bytes, not 4')
                    if nxt is None:
                        return
                    pos = nxt
                    continue
                self.data_end = pos
                self.data_crc = int(_U32.unpack_from(mm, body)[0])
                self._walked = end
                return
            elif opcode in _SUMMARY_ONLY:
                self.problem(pos, f'{_a_record(opcode)} comes before any data end record')
                return
            else:
                error = self._record(pos, opcode, body, end)
                if error is not None:
                    nxt = self._damaged(pos, error)
                    if nxt is None:
                        return
                    pos = nxt
                    continue
            pos = self._walked = end
        if self.check and self.footer is not None:
            self.problem(self.limit, 'the data section has no data end record')

    def _record(self, pos: int, opcode: int, body: int, end: int) -> str | None:
        """Handle a record outside chunks; returns why it is damaged, or ``None``."""
        data = self.f.mm[body:end]
        try:
            if opcode == Opcode.HEADER:
                if pos != len(MAGIC) or self.header is not None:
                    self.problem(pos, 'a second header record')
                self.header = _parse_header(data, False)
            elif opcode == Opcode.SCHEMA:
                self._add_schema(pos, _parse_schema(data, False))
            elif opcode == Opcode.CHANNEL:
                self._add_channel(pos, _parse_channel(data, False))
            elif opcode == Opcode.METADATA:
                name, meta = _parse_metadata(data, False)
                self.metadata.append((pos, end - pos, name, meta))
            elif opcode == Opcode.MESSAGE:
                if len(data) < _MESSAGE_HEAD:
                    return f'a message record of {len(data)} bytes is shorter than its header'
                cid, seq, log, pub = _MESSAGE.unpack_from(data, 0)
                message = _Message(cid, seq, log, pub, data[_MESSAGE_HEAD:], pos)
                self.loose_messages += 1
                self._messages(None, [message])
            elif opcode == Opcode.ATTACHMENT:
                self.attachments += 1
            elif opcode == Opcode.FOOTER:
                return 'a footer record comes before the end of the file'
            else:
                return f'{_a_record(opcode)} is not valid here'
        except _Damaged as exc:
            return f'{_opname(opcode)} record is damaged: {exc}'
        return None

    def _add_schema(self, pos: int, schema: _Schema) -> None:
        old = self.schemas.get(schema.id)
        if old is not None and old != schema:
            self.problem(pos, f'schema {schema.id} is defined twice, differently')
            return
        self.schemas[schema.id] = schema

    def _add_channel(self, pos: int, channel: _Channel) -> None:
        old = self.channels.get(channel.id)
        if old is not None and old != channel:
            self.problem(pos, f'channel {channel.id} is defined twice, differently')
            return
        self.channels[channel.id] = channel
        self.counts.setdefault(channel.id, 0)

    def _damaged(self, pos: int, reason: str) -> int | None:
        """Drop the bytes from ``pos`` to the next intact record; returns that record's offset."""
        self._close_context(missing_indexes=False)  # the damage may have hit them
        nxt = self._resync(pos + 1)
        if nxt is None and self.footer is None:
            reason = f'truncated: {reason}'
        self._drop(pos, self.limit if nxt is None else nxt, reason)
        return nxt

    def _resync(self, start: int) -> int | None:
        """Offset of the next record at or after ``start`` that proves intact, ``None`` if none."""
        mm, limit = self.f.mm, self.limit
        pos = start
        while pos < limit:
            match = _RESYNC.search(mm, pos, limit)
            if match is None:
                return None
            candidate = match.start()
            if self._intact(candidate):
                return candidate
            pos = candidate + 1
        return None

    def _intact(self, pos: int) -> bool:
        mm, limit = self.f.mm, self.limit
        opcode, length = _RECORD.unpack_from(mm, pos)
        body = pos + _HEAD
        if length > limit - body:
            return False
        end = body + length
        try:
            if opcode == Opcode.CHUNK:
                head, raw = self._open_chunk(body, end)
                if not head.crc:
                    _chunk_records(raw)  # without a CRC, the records must at least parse
                self._resynced = (pos, head, raw)
            elif opcode == Opcode.SCHEMA:
                _parse_schema(mm[body:end], True)
            elif opcode == Opcode.CHANNEL:
                _parse_channel(mm[body:end], True)
            elif opcode == Opcode.METADATA:
                _parse_metadata(mm[body:end], True)
            elif opcode == Opcode.DATA_END:
                return length == 4 and self._summary_follows(end)
            else:
                return False
        except _Damaged:
            return False
        return True

    def _summary_follows(self, pos: int) -> bool:
        """A summary record, or the footer, starts at ``pos`` (after a data end record)."""
        if self.footer is not None:
            return pos in (self.footer.summary_start, self.footer.offset)
        if pos == self.f.size:
            return True
        if self.f.size - pos < _HEAD:
            return False
        opcode, length = _RECORD.unpack_from(self.f.mm, pos)
        return (opcode in _SUMMARY_ONLY or opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.FOOTER)) and (
            length <= self.f.size - pos - _HEAD)

    def _open_chunk(self, body: int, end: int) -> tuple[_ChunkHead, bytes]:
        """Header and decompressed, CRC-checked records of the chunk record ``[body, end)``."""
        mm = self.f.mm
        if end - body < _CHUNK_HEAD.size + 8:
            msg = f'its {end - body} bytes cannot hold a chunk header'
            raise _Damaged(msg)
        start, stop, size, crc, clen = _CHUNK_HEAD.unpack_from(mm, body)
        name_at = body + _CHUNK_HEAD.size
        if clen > 16 or clen > end - name_at - 8:
            msg = f'its compression name of {clen} bytes overruns it'
            raise _Damaged(msg)
        try:
            compression = mm[name_at:name_at + clen].decode('ascii')
        except UnicodeDecodeError:
            msg = 'its compression name is not text'
            raise _Damaged(msg) from None
        (dlen,) = _U64.unpack_from(mm, name_at + clen)
        data_start = name_at + clen + 8
        if dlen != end - data_start:
            msg = f'it declares {dlen} bytes of records but holds {end - data_start}'
            raise _Damaged(msg)
        try:
            raw = decompress_chunk(compression, mm[data_start:end], size, self.f.chunk_limit)
        except ValueError as exc:
            raise _Damaged(str(exc)) from None
        if crc and zlib.crc32(raw) != crc:
            msg = 'fails its CRC check'
            raise _Damaged(msg)
        return _ChunkHead(start, stop, size, crc, compression, data_start, dlen), raw

    def _chunk(self, pos: int, body: int, end: int) -> None:
        try:
            if self._resynced is not None and self._resynced[0] == pos:
                _, head, raw = self._resynced
            else:
                head, raw = self._open_chunk(body, end)
            self._resynced = None
            messages, others = _chunk_records(raw)
        except _Damaged as exc:
            self._resynced = None
            dropped = self._drop(pos, end, f'chunk {exc}', report=False)  # reported with its index count
            self._ctx = _ChunkContext(pos, {}, Counter(), lost=dropped)
            return
        del raw
        for offset, opcode, rec in others:
            try:
                if opcode == Opcode.SCHEMA:
                    self._add_schema(pos, _parse_schema(rec, False))
                else:
                    self._add_channel(pos, _parse_channel(rec, False))
            except _Damaged as exc:
                self.problem(pos, f'chunk holds a damaged {_opname(opcode)} record at record byte {offset}: {exc}')
        seen = _ChunkSeen(pos, end - pos, head, len(messages))
        self.chunks.append(seen)
        if self.check:
            self._check_chunk_times(pos, head, messages)
            self._ctx = _ChunkContext(pos, {m.offset: (m.channel_id, m.log_ns) for m in messages},
                                      Counter(m.channel_id for m in messages))
        self._messages(pos, messages)

    def _messages(self, chunk: int | None, messages: list[_Message]) -> None:
        if not messages:
            return
        counts = self.counts
        for m in messages:
            counts[m.channel_id] += 1
        logs = [m.log_ns for m in messages]
        low, high = min(logs), max(logs)
        self.start_ns = low if self.start_ns is None else min(self.start_ns, low)
        self.end_ns = high if self.end_ns is None else max(self.end_ns, high)
        if self.on_messages is not None:
            self.on_messages(self, chunk, messages)

    def _check_chunk_times(self, pos: int, head: _ChunkHead, messages: list[_Message]) -> None:
        if not messages:
            return
        low, high = min(m.log_ns for m in messages), max(m.log_ns for m in messages)
        if (head.start_ns, head.end_ns) != (low, high):
            self.problem(pos, f'chunk declares log times {head.start_ns}-{head.end_ns} ns but its messages '
                              f'span {low}-{high} ns')

    def _message_index(self, pos: int, body: int, end: int) -> None:
        ctx = self._ctx
        try:
            cid, entries = _parse_message_index(self.f.mm[body:end])
        except _Damaged as exc:
            if self.check:
                self.problem(pos, f'message index record is damaged: {exc}')
            return
        if ctx is None:
            if self.check:
                self.problem(pos, 'a message index record follows no chunk')
            return
        if ctx.lost is not None:
            ctx.lost.messages = (ctx.lost.messages or 0) + len(entries)
            return
        ctx.indexed[cid] = pos
        ctx.index_bytes += end - pos
        if not self.check:
            return
        topic = self._topic(cid)
        if len(entries) != ctx.counts.get(cid, 0):
            self.problem(pos, f'message index of {topic} lists {len(entries)} messages, the chunk at byte '
                              f'{ctx.offset} holds {ctx.counts.get(cid, 0)}')
            return
        for log, offset in entries:
            if ctx.table.get(offset) != (cid, log):
                self.problem(pos, f'message index of {topic} points at record byte {offset} of the chunk at '
                                  f'byte {ctx.offset}, which is not its message at {log} ns')
                return

    def _close_context(self, *, missing_indexes: bool = True) -> None:
        ctx, self._ctx = self._ctx, None
        if ctx is None:
            return
        if ctx.lost is not None:
            lost = ctx.lost
            count = f' ({lost.messages} messages per its message index)' if lost.messages is not None else ''
            self.problem(lost.offset, lost.reason + count)
            return
        if self.chunks and self.chunks[-1].offset == ctx.offset:
            self.chunks[-1].indexed = ctx.indexed
            self.chunks[-1].index_bytes = ctx.index_bytes
        missing = sorted(set(ctx.counts) - set(ctx.indexed))
        if self.check and missing and missing_indexes:
            topics = ', '.join(self._topic(c) for c in missing)
            self.problem(ctx.offset, f'chunk has no message index for {topics}')

    def _topic(self, cid: int) -> str:
        channel = self.channel(cid)
        return channel.topic if channel is not None else f'channel {cid}'

    # ------------------------------------------------------------------ whole-file checks

    def _check_data_end(self) -> None:
        if self.data_end is None:
            return
        if self.data_crc:
            computed = self.f.crc(0, self.data_end)
            if computed != self.data_crc:
                self.problem(self.data_end, f'the data section (bytes 0-{self.data_end}) fails its CRC check')
        footer = self.footer
        if footer is None:
            return
        after = self.data_end + _HEAD + 4
        expected = footer.summary_start or footer.offset
        if after != expected:
            self.problem(footer.offset, f'the footer puts the summary at byte {footer.summary_start}, '
                                        f'but the data section ends at byte {after}')


# =========================================================================== locating a bag


@dataclass
class _Bag:
    path: Path
    files: list[Path]
    info: dict[str, Any] | None  # rosbag2_bagfile_information
    meta_path: Path | None
    meta_error: str | None


def _locate(path: Path | str) -> _Bag:
    """MCAP files and ``metadata.yaml`` of a bag; an unreadable ``metadata.yaml`` is reported, not fatal.

    Raises:
        BagFormatError: the path is missing, is not an MCAP file, or is a directory without one.
    """
    path = Path(path)
    if not path.exists():
        msg = f'{path} does not exist.'
        raise BagFormatError(msg)
    if path.is_file() and path.name != 'metadata.yaml':
        return _Bag(path, [path], None, None, None)  # a bare MCAP file: the walk checks its magic
    directory = path.parent if path.is_file() else path
    meta_path = directory / 'metadata.yaml' if directory.is_dir() else None
    if meta_path is not None and not meta_path.is_file():
        meta_path = None
    try:
        if meta_path is not None and meta_path.stat().st_size > MAX_METADATA_YAML:
            msg = f'{meta_path} is larger than {MAX_METADATA_YAML >> 20} MiB, not a rosbag2 metadata file.'
            raise BagFormatError(msg)
        files, info = bag_files(directory)
        return _Bag(directory, files, info, meta_path, None)
    except BagFormatError as exc:
        if not directory.is_dir():
            raise
        files = sorted(p for p in directory.glob('*.mcap') if p.is_file())
        if not files or meta_path is None:
            raise
        text = str(exc).rstrip('.')
        if text.startswith(str(meta_path)):
            text = 'metadata.yaml' + text[len(str(meta_path)):]
        return _Bag(directory, files, None, meta_path, f'{text}; it was ignored')


# =========================================================================== bag_report


def _rate(count: int, duration_ns: int) -> float:
    """Messages per second: ``(count - 1) / duration`` (a 1 kHz topic over 2.999 s is 1000 Hz)."""
    if count < 2 or duration_ns <= 0:
        return 0.0
    return (count - 1) / (duration_ns / 1e9)


def _hydro_from_yaml(info: dict[str, Any] | None) -> dict[str, str]:
    custom = (info or {}).get('custom_data')
    text = custom.get(METADATA_NAME) if isinstance(custom, dict) else None
    if not isinstance(text, str):
        return {}
    try:
        parsed = json.loads(text)
    except (ValueError, RecursionError):
        return {}
    if isinstance(parsed, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in parsed.items()):
        return parsed
    return {}


def bag_report(path: Path | str) -> BagReport:
    """Summarize a bag: files, size, time range, counts, topics and the ``hydro_sync`` metadata.

    An intact summary (parsed cleanly, CRC matching, with statistics) is used as is; a file
    without one (a killed recording, a damaged summary) is read record by record, and its
    counts are those of its intact chunks.

    Args:
        path: bag directory, its ``metadata.yaml``, or one ``.mcap`` file.

    Raises:
        BagFormatError: the path is missing, is not an MCAP file, or holds no MCAP file.
    """
    bag = _locate(path)
    problems = _Problems()
    topics: dict[str, list[Any]] = {}
    notes: list[str] = []
    if bag.meta_error:
        notes.append(bag.meta_error)
    first = last = None
    total = chunks = 0
    complete, source = True, 'summary'
    profile = library = ''
    metadata: dict[str, str] = {}
    names: list[str] = []
    sizes = []
    for path_ in bag.files:
        with _McapFile(path_) as file:
            sizes.append((path_, file.size))
            walk = _FileWalk(file, problems)
            walk.run(summary_only=True)
            records = walk.read_metadata_by_index() if walk.summary_ok and walk.statistics else None
            if records is None:
                walk = _FileWalk(file, problems)
                walk.run()
                source = 'scan'
                records = [(name, data) for _, _, name, data in walk.metadata]
                count, start, end, n_chunks = walk.message_count, walk.start_ns, walk.end_ns, len(walk.chunks)
                channels, schemas, per_channel = walk.channels, walk.schemas, dict(walk.counts)
                for cid, channel in walk.summary_channels.items():
                    channels.setdefault(cid, channel)
            else:
                stats = walk.statistics
                assert stats is not None  # noqa: S101 - checked above
                count, n_chunks = stats.message_count, stats.chunk_count
                start, end = (stats.start_ns, stats.end_ns) if count else (None, None)
                channels, schemas, per_channel = walk.summary_channels, walk.summary_schemas, stats.channel_counts
            complete = complete and walk.complete
            if walk.header is not None and not profile:
                profile, library = walk.header
            for cid, channel in channels.items():
                schema = schemas.get(channel.schema_id)
                entry = topics.setdefault(channel.topic, [schema.name if schema else '', channel.encoding, 0])
                entry[2] += per_channel.get(cid, 0)
            total += count
            chunks += n_chunks
            if count and start is not None and end is not None:
                first = start if first is None else min(first, start)
                last = end if last is None else max(last, end)
            for name, data in records:
                if name == METADATA_NAME:  # the last record wins (provisional one at start, final at close)
                    metadata = dict(data)
                if name not in names:
                    names.append(name)
    if not metadata:
        metadata = _hydro_from_yaml(bag.info)
    if problems.count and source == 'scan':
        notes.append(f'skipped damage at {problems.count} place(s); `hydrosync bag verify` lists them')
    start_ns, end_ns = int(first or 0), int(last or 0)
    info = bag.info or {}
    distro = info.get('ros_distro')
    return BagReport(
        path=Path(path),
        files=tuple(sizes),
        storage=str(info.get('storage_identifier') or 'mcap'),
        ros_distro=distro if isinstance(distro, str) else None,
        profile=profile,
        library=library,
        complete=complete,
        source=source,
        start_ns=start_ns,
        end_ns=end_ns,
        message_count=total,
        chunk_count=chunks,
        topics=tuple(TopicReport(t, e[0], e[2], _rate(e[2], end_ns - start_ns), e[1]) for t, e in sorted(topics.items())),
        metadata=metadata,
        metadata_names=tuple(names),
        notes=tuple(notes),
    )


def _size_text(n: int) -> str:
    value = float(n)
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if value < 1024 or unit == 'GiB':
            return f'{value:.0f} {unit}' if unit == 'B' else f'{value:.1f} {unit}'
        value /= 1024
    return f'{n} B'  # pragma: no cover


def _versions_text(raw: str) -> str:
    try:
        versions = json.loads(raw)
    except (ValueError, RecursionError):
        return raw
    if isinstance(versions, dict):
        return ', '.join(f'{k} {v}' for k, v in versions.items())
    return raw


def format_report(report: BagReport) -> str:
    """The report as ``ros2 bag info`` prints one, plus the run's ``hydro_sync`` metadata."""
    label = 19
    lines = []

    def row(name: str, value: object) -> None:
        lines.append(f'{name + ":":<{label}}{value}')

    row('Files', ', '.join(p.name for p, _ in report.files))
    row('Bag size', _size_text(report.size_bytes))
    row('Storage id', report.storage)
    row('ROS Distro', report.ros_distro or 'unknown (no readable metadata.yaml)')
    row('Duration', f'{report.duration_ns / 1e9:.9f}s')
    row('Start', f'{report.start_ns / 1e9:.9f} s (sim time)')
    row('End', f'{report.end_ns / 1e9:.9f} s (sim time)')
    row('Messages', report.message_count)
    row('Chunks', report.chunk_count)
    row('Complete', 'yes (summary and footer present)' if report.complete else
        'no (no footer: the writer did not finish; counts are those of intact chunks)')
    if not report.topics:
        row('Topic information', '')
    for i, t in enumerate(report.topics):
        text = (f'Topic: {t.name} | Type: {t.msgtype} | Count: {t.message_count} | Rate: {t.rate_hz:.1f} Hz | '
                f'Serialization Format: {t.serialization}')
        lines.append(f'{"Topic information:" if i == 0 else "":<{label}}{text}')
    meta = report.metadata
    if meta:
        keys = (('scenario', 'scenario'), ('controller', 'controller'), ('engine', 'engine'), ('seed', 'seed'),
                ('n_followers', 'followers'), ('dt', 'dt'), ('status', 'status'))
        parts = [f'{label_} {meta[k]}' + (' s' if k == 'dt' else '') for k, label_ in keys if k in meta]
        row('Run (hydro_sync)', ' | '.join(parts) if parts else '(no run fields)')
        if 'versions' in meta:
            row('Versions', _versions_text(meta['versions']))
        if 'recovered_from' in meta:
            row('Recovered from', meta['recovered_from'])
    else:
        row('Run (hydro_sync)', 'none (no hydro_sync metadata record)')
    for note in report.notes:
        row('Note', note)
    return '\n'.join(lines)


# =========================================================================== verify_bag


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


def _schema_problems(schema: _Schema, typestore: Typestore) -> list[str]:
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

    def __init__(self, problems: _Problems, typestore: Typestore) -> None:
        self.problems = problems
        self.typestore = typestore
        self.last_log: dict[str, int] = {}
        self.shapes: dict[str, tuple[Any, ...]] = {}
        self.early: set[tuple[str, int]] = set()

    def __call__(self, walk: _FileWalk, chunk: int | None, messages: list[_Message]) -> None:
        where = walk.f.name
        place = 'outside chunks' if chunk is None else f'in the chunk at byte {chunk}'
        groups: dict[int, list[_Message]] = {}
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
            contract = _contract_type(channel.topic)
            if contract is not None:
                self._contract(where, chunk, place, channel.topic, contract, group)
            else:
                schema = walk.schema(channel.schema_id)
                if schema is not None and schema.name in self.typestore.types and channel.encoding == 'cdr':
                    self._generic(where, chunk, place, channel.topic, schema.name, group)

    def _times(self, where: str, chunk: int | None, place: str, topic: str, group: list[_Message]) -> None:
        prev = self.last_log.get(topic)
        for m in group:
            if prev is not None and m.log_ns < prev:
                self.problems.add(where, chunk, f'log time of {topic} goes back from {prev} to {m.log_ns} ns '
                                                f'{place}')
                break
            prev = m.log_ns
        self.last_log[topic] = group[-1].log_ns if prev is None else max(prev, group[-1].log_ns)

    def _contract(self, where: str, chunk: int | None, place: str, topic: str, msgtype: str,
                  group: list[_Message]) -> None:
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
            self.problems.add(where, chunk, f'{bad.size} messages of {topic} {place} have a header stamp other '
                                            f'than their log time (first: {int(stamps[k])} != {group[k].log_ns} ns)')
        late = next((m for m in group if m.publish_ns != m.log_ns), None)
        if late is not None:
            self.problems.add(where, chunk, f'messages of {topic} {place} have a publish time other than their '
                                            f'log time (first: {late.publish_ns} != {late.log_ns} ns)')

    @staticmethod
    def _decode_failure(topic: str, place: str, group: list[_Message], joint_state: bool, exc: Exception) -> str:
        decode = decode_joint_state if joint_state else decode_joint_trajectory
        for k, m in enumerate(group):
            try:
                decode(m.data)
            except Exception as one:  # noqa: BLE001 - the first message that fails is the one to name
                return f'message {k} of {topic} {place} does not decode ({str(one).rstrip(".") or type(one).__name__})'
        return f'messages of {topic} {place} do not decode as one series ({str(exc).rstrip(".")})'

    def _generic(self, where: str, chunk: int | None, place: str, topic: str, msgtype: str,
                 group: list[_Message]) -> None:
        for k, m in enumerate(group):
            try:
                self.typestore.deserialize_cdr(m.data, msgtype)
            except Exception as exc:  # noqa: BLE001 - any deserializer failure is a problem to report
                self.problems.add(where, chunk, f'message {k} of {topic} {place} does not deserialize as '
                                                f'{msgtype} ({type(exc).__name__})')
                return


def _check_file(walk: _FileWalk, typestore: Typestore) -> None:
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
        contract = _contract_type(channel.topic)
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


def _check_summary(walk: _FileWalk) -> None:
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
                p(footer.summary_start, f'the statistics record counts {want} messages on {walk._topic(cid)}, '  # noqa: SLF001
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
            p(start, f'the summary offset of the {_opname(opcode)} group does not match the records there')
    if footer.summary_offset_start:
        first = next((r[0] for r in records if r[2] == Opcode.SUMMARY_OFFSET), None)
        if first != footer.summary_offset_start:
            p(footer.offset, f'the footer puts the summary offsets at byte {footer.summary_offset_start}, '
                             f'they start at {first}')


def _check_metadata_yaml(bag: _Bag, walks: list[_FileWalk], problems: _Problems) -> None:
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


def _check_run(bag: _Bag, walks: list[_FileWalk], problems: _Problems) -> None:
    """The ``hydro_sync`` record and, for a run, the full set of contract topics."""
    where = walks[0].f.name if len(walks) == 1 else str(bag.path)
    records = [data for w in walks for _, _, name, data in w.metadata if name == METADATA_NAME]
    record = records[-1] if records else None
    if record is None:
        problems.add(where, None, f'the bag has no {METADATA_NAME!r} metadata record')
    else:
        copy = _hydro_from_yaml(bag.info)
        if copy and copy != record:
            problems.add('metadata.yaml', None, f'custom_data {METADATA_NAME} differs from the MCAP metadata record')
    topics = {c.topic for w in walks for c in {**w.summary_channels, **w.channels}.values()}
    arms = sorted({int(m.group(1)) for t in topics if (m := _ARM_TOPIC.match(t))})
    if arms or TOPIC_REFERENCE in topics:
        required = [TOPIC_REFERENCE] + [f'/arm_{i}/{leaf}' for i in range(1, (arms[-1] if arms else 1) + 1)
                                        for leaf in FOLLOWER_LEAVES]
        missing = [t for t in required if t not in topics]
        if missing:
            problems.add(where, None, f'the run lacks contract topic(s) {", ".join(missing)}')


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
    bag = _locate(path)
    problems = _Problems()
    checks = _MessageChecks(problems, store)
    walks = []
    for file_path in bag.files:
        with _McapFile(file_path) as file:
            walk = _FileWalk(file, problems, check=True, on_messages=checks)
            walk.run()
            _check_file(walk, store)
            walk.on_messages = None
            walks.append(walk)
    _check_metadata_yaml(bag, walks, problems)
    _check_run(bag, walks, problems)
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
    return (f'ok: {result.path}: {result.message_count} messages on {result.topic_count} topics in '
            f'{result.chunk_count} chunks, {span:.3f} s; structure, CRCs, schemas, decoding, stamps and counts checked')


# =========================================================================== recover_bag


@lru_cache(maxsize=64)
def _qos_from_text(text: str) -> Qos:
    """The first offered QoS profile of a channel's ``offered_qos_profiles`` YAML, else the default."""
    try:
        profiles = parse_qos(yaml.load(text, Loader=_YAML_LOADER) or [])  # noqa: S506 - a safe loader
    except Exception:  # noqa: BLE001 - any unreadable QoS text falls back to the default profile
        return DEFAULT_QOS
    return profiles[0] if profiles else DEFAULT_QOS


def _qos(channel: _Channel) -> Qos:
    return _qos_from_text(channel.metadata.get('offered_qos_profiles', ''))


class _Rebuild:
    """Writes the messages of a walk into a new bag, adding topics as their channels appear."""

    def __init__(self, out: Path, typestore: Typestore) -> None:
        self.out = out
        self.typestore = typestore
        self.writer: BagWriter | None = None
        self.topics: dict[str, int] = {}  # topic -> output id
        self.types: dict[str, str] = {}  # topic -> output type
        self.saved: Counter[str] = Counter()  # topic -> messages written
        self.ids: dict[tuple[str, int], int | str] = {}  # (file, channel) -> output id, or why it is dropped
        self.dropped: Counter[str] = Counter()  # why -> messages dropped
        self.loose = 0

    def open(self) -> BagWriter:
        if self.writer is None:
            self.writer = BagWriter(self.out, typestore=self.typestore)
            self.writer.open()
        return self.writer

    def _type(self, walk: _FileWalk, channel: _Channel) -> tuple[str | None, str]:
        """Output type of a channel, or ``None`` and why it cannot be written."""
        contract = _contract_type(channel.topic)
        if contract is not None:
            return contract, ''  # the contract fixes the type, even when the schema is lost or damaged
        schema = walk.schema(channel.schema_id)
        if channel.encoding != 'cdr':
            return None, f'message encoding {channel.encoding!r} is not cdr'
        if schema is None:
            return None, 'its schema record was lost'
        if schema.name not in self.typestore.types:
            return None, f'type {schema.name} is not in the ROS 2 Jazzy typestore'
        return schema.name, ''

    def channel_id(self, walk: _FileWalk, cid: int) -> int | str:
        """Output topic id of channel ``cid`` of a walk's file, or why its messages are dropped."""
        key = (str(walk.f.path), cid)
        known = self.ids.get(key)
        if known is not None:
            return known
        channel = walk.channel(cid)
        result: int | str
        if channel is None:
            result = f'channel {cid} of {walk.f.name}: its channel record was lost'
        else:
            msgtype, reason = self._type(walk, channel)
            if msgtype is not None and self.types.get(channel.topic, msgtype) != msgtype:
                msgtype, reason = None, f'recorded as {msgtype} after {self.types[channel.topic]}'
            if msgtype is None:
                result = f'{channel.topic}: {reason}'
            elif channel.topic in self.topics:
                result = self.topics[channel.topic]
            else:
                result = self.open().add_topic(channel.topic, msgtype, _qos(channel))
                self.topics[channel.topic] = result
                self.types[channel.topic] = msgtype
                self.saved[channel.topic] += 0
        self.ids[key] = result
        return result

    def add_channels(self, walk: _FileWalk) -> None:
        """Add the topic of every channel known so far (also those without messages)."""
        for cid in [*walk.channels, *walk.summary_channels]:
            self.channel_id(walk, cid)

    def __call__(self, walk: _FileWalk, chunk: int | None, messages: list[_Message]) -> None:
        self.add_channels(walk)
        groups: dict[int, list[_Message]] = {}
        for m in messages:
            groups.setdefault(m.channel_id, []).append(m)
        keep: dict[int, int] = {}  # record offset of a kept message -> output id
        for cid, group in groups.items():
            out = self.channel_id(walk, cid)
            if isinstance(out, str):
                self.dropped[out] += len(group)
                continue
            channel = walk.channel(cid)
            topic = channel.topic if channel is not None else ''
            good = self._decodable(topic, group) if _contract_type(topic) is not None else group
            keep.update((m.offset, out) for m in good)
        if not keep:
            return
        writer = self.open()
        names = {v: k for k, v in self.topics.items()}
        for m in messages:  # file order
            out = keep.get(m.offset)
            if out is not None:
                writer.write(out, m.log_ns, m.data, sequence=m.sequence)
                self.saved[names[out]] += 1
        if chunk is None:
            self.loose += len(keep)

    def _decodable(self, topic: str, group: list[_Message]) -> list[_Message]:
        """The messages of a contract topic that decode (all of them, unless the file is damaged)."""
        joint_state = _contract_type(topic) == MSG_JOINT_STATE
        batch = decode_joint_state_batch if joint_state else decode_joint_trajectory_batch
        try:
            batch([m.data for m in group], what=topic)
        except Exception:  # noqa: BLE001 - fall back to one message at a time to find the bad ones
            pass
        else:
            return group
        decode = decode_joint_state if joint_state else decode_joint_trajectory
        good = []
        for m in group:
            try:
                decode(m.data)
            except Exception:  # noqa: BLE001 - a message that does not decode is dropped and counted
                self.dropped[f'{topic}: the message does not decode'] += 1
                continue
            good.append(m)
        return good


def _default_out(path: Path) -> Path:
    return path.with_name(path.name + '.recovered')


def recover_bag(path: Path | str, out: Path | str | None = None, *, typestore: Typestore | None = None) -> RecoverResult:
    """Rebuild a readable bag from a damaged or truncated one; the input is only read.

    Keeps every intact chunk (decompresses to its declared size, matches its CRC, records that
    fit) and every message outside chunks, in file order, from every MCAP file of the bag, and
    writes them with :class:`~hydro_sync_nodes.bag.writer.BagWriter`: a new MCAP file (fresh
    schemas from the typestore, channels with their recorded QoS, chunk and message indexes,
    statistics, summary) and ``metadata.yaml``. Channels come from the data section, else from
    an intact summary; a contract topic keeps its contract type even if its schema was lost.
    Dropped: damaged chunks and records (up to the next intact record), a truncated tail, and
    messages whose channel or type is unknown or that, on a contract topic, do not decode.
    Publish times are written equal to log times (as every bag of this project records them).

    The ``hydro_sync`` metadata record (else ``custom_data`` of ``metadata.yaml``) is carried
    over with one more key, ``recovered_from``: JSON with the source path, the byte offset where
    the damage starts (``null`` if none), and the messages and chunks saved and dropped. Other
    metadata records are carried over as they are.

    Args:
        path: the damaged bag (directory, its ``metadata.yaml``, or one ``.mcap`` file).
        out: bag directory to create; ``<path>.recovered`` next to the input when ``None``.
        typestore: typestore for schemas; :func:`jazzy_typestore` when ``None``.

    Raises:
        BagFormatError: the path is not a bag at all, or ``out`` exists.
        RecoverError: nothing could be saved (no ``out`` is left behind then).
    """
    store = jazzy_typestore() if typestore is None else typestore
    bag = _locate(path)
    source = Path(path)
    base = source if source.is_file() and source.name != 'metadata.yaml' else bag.path
    out_path = _default_out(base) if out is None else Path(out)
    if out_path.exists():
        msg = f'{out_path} exists already, not overwriting; choose another --out.'
        raise BagFormatError(msg)
    problems = _Problems()
    rebuild = _Rebuild(out_path, store)
    walks: list[_FileWalk] = []
    try:
        for file_path in bag.files:
            with _McapFile(file_path) as file:
                walk = _FileWalk(file, problems, on_messages=rebuild)
                walk.run()
                walk.on_messages = None
                walks.append(walk)
        dropped = tuple(d for w in walks for d in w.dropped)
        saved = sum(rebuild.saved.values())
        if not saved:
            why = f'; the damage starts at byte {dropped[0].offset} of {dropped[0].file.name}' if dropped else ''
            msg = f'{source} holds no intact message to recover{why}.'
            raise RecoverError(msg)
        for walk in walks:
            rebuild.add_channels(walk)
        chunks = sum(len(w.chunks) for w in walks)
        damage = dropped[0].offset if dropped else None
        metadata = _carry_metadata(bag, walks, rebuild)
        metadata['recovered_from'] = json.dumps({
            'source': str(source),
            'damage_file': dropped[0].file.name if dropped else None,
            'damage_offset': damage,
            'messages': saved,
            'chunks': chunks,
            'dropped_chunks': sum(1 for d in dropped if d.reason.startswith('chunk ')),
            'dropped_bytes': sum(d.end - d.offset for d in dropped),
            'dropped_messages_known': sum(d.messages or 0 for d in dropped) + sum(rebuild.dropped.values()),
        }, sort_keys=True)
        writer = rebuild.open()
        writer.set_metadata(METADATA_NAME, metadata)
        writer.set_custom_data(METADATA_NAME, json.dumps(metadata, sort_keys=True))
        writer.close()
    except BaseException:
        if rebuild.writer is not None:
            with suppress(Exception):
                rebuild.writer.close()
            shutil.rmtree(out_path, ignore_errors=True)
        raise
    return RecoverResult(
        source=source,
        out=out_path,
        messages=saved,
        chunks=chunks,
        loose_messages=rebuild.loose,
        topics=dict(rebuild.saved),
        dropped=dropped,
        dropped_messages=tuple(f'{n} messages: {why}' for why, n in rebuild.dropped.items() if n),
        damage_offset=damage,
        metadata=metadata,
    )


def _carry_metadata(bag: _Bag, walks: list[_FileWalk], rebuild: _Rebuild) -> dict[str, str]:
    """The ``hydro_sync`` record to write; other metadata records are written here as they were."""
    hydro: dict[str, str] | None = None
    writer = rebuild.open()
    written: set[tuple[str, str]] = set()
    for walk in walks:
        for _, _, name, data in walk.metadata:
            if name == METADATA_NAME:
                hydro = dict(data)  # the last record wins
            elif name != 'rosbag2':
                key = (name, json.dumps(data, sort_keys=True))
                if key not in written:
                    written.add(key)
                    writer.set_metadata(name, data)
    return hydro if hydro is not None else _hydro_from_yaml(bag.info)


def format_recover(result: RecoverResult) -> list[str]:
    """Lines describing what :func:`recover_bag` saved and dropped."""
    topics = len(result.topics)
    lines = [
        f'recovered {result.source} -> {result.out}',
        f'  saved {result.messages} messages from {result.chunks} intact chunks'
        + (f' and {result.loose_messages} outside chunks' if result.loose_messages else '')
        + f' on {topics} topics',
    ]
    if result.damage_offset is None:
        lines.append('  nothing was dropped (indexes, summary and metadata.yaml are rebuilt anyway)')
    else:
        first = result.dropped[0]
        lines.append(f'  damage starts at byte {first.offset} of {first.file.name}')
    for dropped in result.dropped[:20]:
        lines.append(f'  dropped {dropped}')
    if len(result.dropped) > 20:
        lines.append(f'  ... and {len(result.dropped) - 20} more dropped ranges')
    for text in result.dropped_messages:
        lines.append(f'  dropped {text}')
    if any(k != 'recovered_from' for k in result.metadata):
        lines.append(f'  {METADATA_NAME} metadata carried over, marked with recovered_from')
    else:
        lines.append(f'  {METADATA_NAME} metadata was lost; wrote a record holding only recovered_from')
    return lines
