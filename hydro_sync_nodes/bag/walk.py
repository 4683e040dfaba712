"""One linear, fault-tolerant pass over an MCAP file (:class:`FileWalk`), and locating a bag's files.

The reading behind :mod:`~hydro_sync_nodes.bag.info`, :mod:`~hydro_sync_nodes.bag.verify` and
:mod:`~hydro_sync_nodes.bag.recover`. It is fault tolerant and bounded, whatever the input holds:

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
"""
from __future__ import annotations

import mmap
import os
import re
import zlib
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from mcap.opcode import Opcode

from .errors import BagFormatError
from .reader import bag_files
from .records import (
    CHUNK_HEAD,
    FOOTER,
    FOOTER_BODY_SIZE,
    MAGIC,
    MESSAGE_HEAD,
    MESSAGE_HEAD_SIZE,
    RECORD_HEAD,
    RECORD_HEAD_SIZE,
    SUMMARY_ONLY,
    U32,
    U64,
    ChunkHead,
    Damaged,
    Message,
    a_record,
    chunk_records,
    opname,
    parse_channel,
    parse_chunk_index,
    parse_header,
    parse_message_index,
    parse_metadata,
    parse_metadata_index,
    parse_schema,
    parse_statistics,
    parse_summary_offset,
)
from .scan import chunk_size_limit, decompress_chunk

if TYPE_CHECKING:
    from collections.abc import Callable

    from .records import Channel, ChunkIndex, Schema, Statistics

__all__ = [
    'MAX_METADATA_YAML',
    'MAX_PROBLEMS_KEPT',
    'BagLocation',
    'DroppedRange',
    'FileWalk',
    'McapFile',
    'Problem',
    'Problems',
    'locate_bag',
]

MAX_PROBLEMS_KEPT = 1000
"""Problems kept by :func:`~hydro_sync_nodes.bag.verify.verify_bag` (more are counted, not stored)."""

MAX_METADATA_YAML = 16 << 20
"""A ``metadata.yaml`` larger than this [B] is not parsed (a real one is kilobytes)."""

_FOOTER_CRC_END = RECORD_HEAD_SIZE + 16  # the summary CRC covers the footer up to its summary_offset_start
_CRC_BLOCK = 1 << 24
# A record that the walk can resynchronize on: opcode, then a length below 2^40 (top 3 bytes 0).
_RESYNC = re.compile(rb'(?=[\x03\x04\x06\x0c\x0f][\x00-\xff]{5}\x00\x00\x00)')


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
    """A byte range of an input file that could not be used (recover drops and reports it).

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


class Problems:
    """Problems in the order found; the first :data:`MAX_PROBLEMS_KEPT` are kept."""

    def __init__(self) -> None:
        self.items: list[Problem] = []
        self.count = 0

    def add(self, where: str, offset: int | None, text: str) -> None:
        self.count += 1
        if len(self.items) < MAX_PROBLEMS_KEPT:
            self.items.append(Problem(where, offset, text))


class McapFile:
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

    def __enter__(self) -> McapFile:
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
    head: ChunkHead
    messages: int
    indexed: dict[int, int] = field(default_factory=dict)
    index_bytes: int = 0


class FileWalk:
    """One linear, fault-tolerant pass over an MCAP file.

    ``run`` reads the footer and summary (if present), then the data section record by record;
    each intact chunk (and each message outside chunks) is handed to ``on_messages`` as it is
    read, and counted. Damage becomes problems and dropped ranges; the walk resynchronizes on the
    next intact record.
    """

    def __init__(
        self,
        file: McapFile,
        problems: Problems,
        *,
        check: bool = False,
        on_messages: Callable[[FileWalk, int | None, list[Message]], None] | None = None,
    ) -> None:
        self.f = file
        self.problems = problems
        self.check = check
        self.on_messages = on_messages
        self.header: tuple[str, str] | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.metadata: list[tuple[int, int, str, dict[str, str]]] = []  # offset, record length, name, data
        self.summary_schemas: dict[int, Schema] = {}
        self.summary_channels: dict[int, Channel] = {}
        self.statistics: Statistics | None = None
        self.chunk_indexes: list[ChunkIndex] = []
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
        self._resynced: tuple[int, ChunkHead, bytes] | None = None

    # ------------------------------------------------------------------ lookups

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    @property
    def complete(self) -> bool:
        return self.footer is not None

    def problem(self, offset: int | None, text: str) -> None:
        self.problems.add(self.f.name, offset, text)

    def channel(self, cid: int) -> Channel | None:
        """The channel ``cid`` from the data section, else from the summary."""
        return self.channels.get(cid) or self.summary_channels.get(cid)

    def schema(self, sid: int) -> Schema | None:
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
        offset = size - len(MAGIC) - FOOTER.size
        if offset < len(MAGIC) or mm[size - len(MAGIC):size] != MAGIC:
            return
        opcode, length, start, offsets_start, crc = FOOTER.unpack_from(mm, offset)
        if opcode != Opcode.FOOTER or length != FOOTER_BODY_SIZE:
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
            if end_all - pos < RECORD_HEAD_SIZE:
                self.problem(pos, 'the summary ends inside a record header')
                ok = False
                break
            opcode, length = RECORD_HEAD.unpack_from(mm, pos)
            end = pos + RECORD_HEAD_SIZE + length
            try:
                left = end_all - pos - RECORD_HEAD_SIZE
                if length > left:
                    msg = f'it declares {length} bytes, more than the {left} left before the footer'
                    raise Damaged(msg)
                self._summary_record(pos, opcode, mm[pos + RECORD_HEAD_SIZE:end])
            except Damaged as exc:
                self.problem(pos, f'summary {opname(opcode)} record is damaged: {exc}')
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
            schema = parse_schema(body, False)
            self.summary_schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = parse_channel(body, False)
            self.summary_channels[channel.id] = channel
        elif opcode == Opcode.STATISTICS:
            if self.statistics is not None:
                self.problem(pos, 'the summary holds a second statistics record')
            self.statistics = parse_statistics(body)
        elif opcode == Opcode.CHUNK_INDEX:
            self.chunk_indexes.append(parse_chunk_index(body))
        elif opcode == Opcode.METADATA_INDEX:
            self.metadata_indexes.append(parse_metadata_index(body))
        elif opcode == Opcode.SUMMARY_OFFSET:
            self.summary_offsets.append(parse_summary_offset(body))
        elif opcode == Opcode.ATTACHMENT_INDEX:
            pass
        else:
            msg = 'this record does not belong in a summary'
            raise Damaged(msg)

    def _read_header_only(self) -> None:
        mm = self.f.mm
        if self.limit - len(MAGIC) < RECORD_HEAD_SIZE:
            return
        opcode, length = RECORD_HEAD.unpack_from(mm, len(MAGIC))
        body = len(MAGIC) + RECORD_HEAD_SIZE
        if opcode == Opcode.HEADER and length <= self.limit - body:
            try:
                self.header = parse_header(mm[body:body + length], False)
            except Damaged:
                self.header = None

    def read_metadata_by_index(self) -> list[tuple[str, dict[str, str]]] | None:
        """Metadata records at the offsets the summary gives; ``None`` if one is not where it says."""
        mm, out = self.f.mm, []
        for offset, length, name in self.metadata_indexes:
            if not len(MAGIC) <= offset or length < RECORD_HEAD_SIZE or length > self.f.size - offset:
                return None
            opcode, body_len = RECORD_HEAD.unpack_from(mm, offset)
            if opcode != Opcode.METADATA or body_len != length - RECORD_HEAD_SIZE:
                return None
            try:
                got, data = parse_metadata(mm[offset + RECORD_HEAD_SIZE:offset + length], False)
            except Damaged:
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
            if limit - pos < RECORD_HEAD_SIZE:
                self._damaged(pos, f'the file ends inside a record header ({limit - pos} of {RECORD_HEAD_SIZE} bytes)')
                return
            opcode, length = RECORD_HEAD.unpack_from(mm, pos)
            body = pos + RECORD_HEAD_SIZE
            if length > limit - body:
                where = 'footer' if self.footer is not None else 'end of the file'
                nxt = self._damaged(pos, f'{a_record(opcode)} declares {length} bytes but only '
                                         f'{limit - body} remain before the {where}')
                if nxt is None:
                    return
                pos = nxt
                continue
            end = body + length
            if pos == len(MAGIC) and opcode != Opcode.HEADER:
                self.problem(pos, f'the first record is {a_record(opcode)}, not a header')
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
                self.data_crc = int(U32.unpack_from(mm, body)[0])
                self._walked = end
                return
            elif opcode in SUMMARY_ONLY:
                self.problem(pos, f'{a_record(opcode)} comes before any data end record')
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
                self.header = parse_header(data, False)
            elif opcode == Opcode.SCHEMA:
                self._add_schema(pos, parse_schema(data, False))
            elif opcode == Opcode.CHANNEL:
                self._add_channel(pos, parse_channel(data, False))
            elif opcode == Opcode.METADATA:
                name, meta = parse_metadata(data, False)
                self.metadata.append((pos, end - pos, name, meta))
            elif opcode == Opcode.MESSAGE:
                if len(data) < MESSAGE_HEAD_SIZE:
                    return f'a message record of {len(data)} bytes is shorter than its header'
                cid, seq, log, pub = MESSAGE_HEAD.unpack_from(data, 0)
                message = Message(cid, seq, log, pub, data[MESSAGE_HEAD_SIZE:], pos)
                self.loose_messages += 1
                self._messages(None, [message])
            elif opcode == Opcode.ATTACHMENT:
                self.attachments += 1
            elif opcode == Opcode.FOOTER:
                return 'a footer record comes before the end of the file'
            else:
                return f'{a_record(opcode)} is not valid here'
        except Damaged as exc:
            return f'{opname(opcode)} record is damaged: {exc}'
        return None

    def _add_schema(self, pos: int, schema: Schema) -> None:
        old = self.schemas.get(schema.id)
        if old is not None and old != schema:
            self.problem(pos, f'schema {schema.id} is defined twice, differently')
            return
        self.schemas[schema.id] = schema

    def _add_channel(self, pos: int, channel: Channel) -> None:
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
        opcode, length = RECORD_HEAD.unpack_from(mm, pos)
        body = pos + RECORD_HEAD_SIZE
        if length > limit - body:
            return False
        end = body + length
        try:
            if opcode == Opcode.CHUNK:
                head, raw = self._open_chunk(body, end)
                if not head.crc:
                    chunk_records(raw)  # without a CRC, the records must at least parse
                self._resynced = (pos, head, raw)
            elif opcode == Opcode.SCHEMA:
                parse_schema(mm[body:end], True)
            elif opcode == Opcode.CHANNEL:
                parse_channel(mm[body:end], True)
            elif opcode == Opcode.METADATA:
                parse_metadata(mm[body:end], True)
            elif opcode == Opcode.DATA_END:
                return length == 4 and self._summary_follows(end)
            else:
                return False
        except Damaged:
            return False
        return True

    def _summary_follows(self, pos: int) -> bool:
        """A summary record, or the footer, starts at ``pos`` (after a data end record)."""
        if self.footer is not None:
            return pos in (self.footer.summary_start, self.footer.offset)
        if pos == self.f.size:
            return True
        if self.f.size - pos < RECORD_HEAD_SIZE:
            return False
        opcode, length = RECORD_HEAD.unpack_from(self.f.mm, pos)
        return (opcode in SUMMARY_ONLY or opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.FOOTER)) and (
            length <= self.f.size - pos - RECORD_HEAD_SIZE)

    def _open_chunk(self, body: int, end: int) -> tuple[ChunkHead, bytes]:
        """Header and decompressed, CRC-checked records of the chunk record ``[body, end)``."""
        mm = self.f.mm
        if end - body < CHUNK_HEAD.size + 8:
            msg = f'its {end - body} bytes cannot hold a chunk header'
            raise Damaged(msg)
        start, stop, size, crc, clen = CHUNK_HEAD.unpack_from(mm, body)
        name_at = body + CHUNK_HEAD.size
        if clen > 16 or clen > end - name_at - 8:
            msg = f'its compression name of {clen} bytes overruns it'
            raise Damaged(msg)
        try:
            compression = mm[name_at:name_at + clen].decode('ascii')
        except UnicodeDecodeError:
            msg = 'its compression name is not text'
            raise Damaged(msg) from None
        (dlen,) = U64.unpack_from(mm, name_at + clen)
        data_start = name_at + clen + 8
        if dlen != end - data_start:
            msg = f'it declares {dlen} bytes of records but holds {end - data_start}'
            raise Damaged(msg)
        try:
            raw = decompress_chunk(compression, mm[data_start:end], size, self.f.chunk_limit)
        except ValueError as exc:
            raise Damaged(str(exc)) from None
        if crc and zlib.crc32(raw) != crc:
            msg = 'fails its CRC check'
            raise Damaged(msg)
        return ChunkHead(start, stop, size, crc, compression, data_start, dlen), raw

    def _chunk(self, pos: int, body: int, end: int) -> None:
        try:
            if self._resynced is not None and self._resynced[0] == pos:
                _, head, raw = self._resynced
            else:
                head, raw = self._open_chunk(body, end)
            self._resynced = None
            messages, others = chunk_records(raw)
        except Damaged as exc:
            self._resynced = None
            dropped = self._drop(pos, end, f'chunk {exc}', report=False)  # reported with its index count
            self._ctx = _ChunkContext(pos, {}, Counter(), lost=dropped)
            return
        del raw
        for offset, opcode, rec in others:
            try:
                if opcode == Opcode.SCHEMA:
                    self._add_schema(pos, parse_schema(rec, False))
                else:
                    self._add_channel(pos, parse_channel(rec, False))
            except Damaged as exc:
                self.problem(pos, f'chunk holds a damaged {opname(opcode)} record at record byte {offset}: {exc}')
        seen = _ChunkSeen(pos, end - pos, head, len(messages))
        self.chunks.append(seen)
        if self.check:
            self._check_chunk_times(pos, head, messages)
            self._ctx = _ChunkContext(pos, {m.offset: (m.channel_id, m.log_ns) for m in messages},
                                      Counter(m.channel_id for m in messages))
        self._messages(pos, messages)

    def _messages(self, chunk: int | None, messages: list[Message]) -> None:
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

    def _check_chunk_times(self, pos: int, head: ChunkHead, messages: list[Message]) -> None:
        if not messages:
            return
        low, high = min(m.log_ns for m in messages), max(m.log_ns for m in messages)
        if (head.start_ns, head.end_ns) != (low, high):
            self.problem(pos, f'chunk declares log times {head.start_ns}-{head.end_ns} ns but its messages '
                              f'span {low}-{high} ns')

    def _message_index(self, pos: int, body: int, end: int) -> None:
        ctx = self._ctx
        try:
            cid, entries = parse_message_index(self.f.mm[body:end])
        except Damaged as exc:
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
        topic = self.topic(cid)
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
            topics = ', '.join(self.topic(c) for c in missing)
            self.problem(ctx.offset, f'chunk has no message index for {topics}')

    def topic(self, cid: int) -> str:
        """Topic of channel ``cid``, ``'channel <cid>'`` when its channel record is lost."""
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
        after = self.data_end + RECORD_HEAD_SIZE + 4
        expected = footer.summary_start or footer.offset
        if after != expected:
            self.problem(footer.offset, f'the footer puts the summary at byte {footer.summary_start}, '
                                        f'but the data section ends at byte {after}')


# =========================================================================== locating a bag


@dataclass
class BagLocation:
    """What :func:`locate_bag` found: the bag directory (or file), its MCAP files and ``metadata.yaml``."""

    path: Path
    files: list[Path]
    info: dict[str, Any] | None  # rosbag2_bagfile_information
    meta_path: Path | None
    meta_error: str | None


def locate_bag(path: Path | str) -> BagLocation:
    """MCAP files and ``metadata.yaml`` of a bag; an unreadable ``metadata.yaml`` is reported, not fatal.

    Raises:
        BagFormatError: the path is missing, is not an MCAP file, or is a directory without one.
    """
    path = Path(path)
    if not path.exists():
        msg = f'{path} does not exist.'
        raise BagFormatError(msg)
    if path.is_file() and path.name != 'metadata.yaml':
        return BagLocation(path, [path], None, None, None)  # a bare MCAP file: the walk checks its magic
    directory = path.parent if path.is_file() else path
    meta_path = directory / 'metadata.yaml' if directory.is_dir() else None
    if meta_path is not None and not meta_path.is_file():
        meta_path = None
    try:
        if meta_path is not None and meta_path.stat().st_size > MAX_METADATA_YAML:
            msg = f'{meta_path} is larger than {MAX_METADATA_YAML >> 20} MiB, not a rosbag2 metadata file.'
            raise BagFormatError(msg)
        files, info = bag_files(directory)
        return BagLocation(directory, files, info, meta_path, None)
    except BagFormatError as exc:
        if not directory.is_dir():
            raise
        files = sorted(p for p in directory.glob('*.mcap') if p.is_file())
        if not files or meta_path is None:
            raise
        text = str(exc).rstrip('.')
        if text.startswith(str(meta_path)):
            text = 'metadata.yaml' + text[len(str(meta_path)):]
        return BagLocation(directory, files, None, meta_path, f'{text}; it was ignored')
