"""MCAP records at the byte level: struct layouts, opcode names and bounded parsers of record bodies.

The one place that knows how MCAP lays out its records. The writer packs with these layouts,
the scan (:mod:`~hydro_sync_nodes.bag.scan`) cuts messages out with them, and the fault-tolerant
walk (:mod:`~hydro_sync_nodes.bag.walk`) parses every record body with :class:`Fields`, which
refuses to read past the end of its record: a field that does not fit raises :class:`Damaged`.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

from mcap.opcode import Opcode

__all__ = [
    'CHUNK_HEAD',
    'FOOTER',
    'FOOTER_BODY_SIZE',
    'MAGIC',
    'MESSAGE_HEAD',
    'MESSAGE_HEAD_SIZE',
    'MESSAGE_INDEX_ENTRY',
    'MESSAGE_INDEX_HEAD',
    'MESSAGE_RECORD_HEAD',
    'RECORD_HEAD',
    'RECORD_HEAD_SIZE',
    'SUMMARY_ONLY',
    'U16',
    'U32',
    'U64',
    'Channel',
    'ChunkHead',
    'ChunkIndex',
    'Damaged',
    'Fields',
    'Message',
    'Schema',
    'Statistics',
    'a_record',
    'chunk_records',
    'opname',
    'parse_channel',
    'parse_chunk_index',
    'parse_header',
    'parse_message_index',
    'parse_metadata',
    'parse_metadata_index',
    'parse_schema',
    'parse_statistics',
    'parse_summary_offset',
]

MAGIC = b'\x89MCAP0\r\n'
RECORD_HEAD = struct.Struct('<BQ')  # opcode, body length
MESSAGE_HEAD = struct.Struct('<HIQQ')  # channel, sequence, log time, publish time
MESSAGE_RECORD_HEAD = struct.Struct('<BQHIQQ')  # RECORD_HEAD then MESSAGE_HEAD, packed at once
MESSAGE_INDEX_HEAD = struct.Struct('<HI')  # channel, byte length of the entries
MESSAGE_INDEX_ENTRY = struct.Struct('<QQ')  # log time, offset in the chunk's records
CHUNK_HEAD = struct.Struct('<QQQII')  # start, end, uncompressed size, uncompressed crc, compression length
FOOTER = struct.Struct('<BQQQI')  # opcode, length, summary start, summary offset start, summary crc
U16 = struct.Struct('<H')
U32 = struct.Struct('<I')
U64 = struct.Struct('<Q')
RECORD_HEAD_SIZE = RECORD_HEAD.size  # 9
MESSAGE_HEAD_SIZE = MESSAGE_HEAD.size  # 22
FOOTER_BODY_SIZE = FOOTER.size - RECORD_HEAD_SIZE  # 20
SUMMARY_ONLY = frozenset({Opcode.STATISTICS, Opcode.CHUNK_INDEX, Opcode.METADATA_INDEX, Opcode.SUMMARY_OFFSET,
                          Opcode.ATTACHMENT_INDEX})
"""Opcodes of records that belong in the summary section only."""

_OPCODE_NAMES = {int(op): op.name.lower().replace('_', ' ') for op in Opcode}


def opname(opcode: int) -> str:
    return _OPCODE_NAMES.get(opcode, f'0x{opcode:02x}')


def a_record(opcode: int) -> str:
    """``'a chunk record'``, ``'an attachment record'``, ``'a record of unknown opcode 0x16'``."""
    if opcode not in _OPCODE_NAMES:
        return f'a record of unknown opcode 0x{opcode:02x}'
    name = _OPCODE_NAMES[opcode]
    return f'{"an" if name[0] in "aeiou" else "a"} {name} record'


class Damaged(Exception):  # noqa: N818 - a signal inside the bag tools, never raised to their callers
    """A record whose fields do not fit it; the text says how."""


class Fields:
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
            raise Damaged(msg)
        self.pos = start + n
        return start

    def u8(self) -> int:
        return self.buf[self.take(1)]

    def u16(self) -> int:
        return int(U16.unpack_from(self.buf, self.take(2))[0])

    def u32(self) -> int:
        return int(U32.unpack_from(self.buf, self.take(4))[0])

    def u64(self) -> int:
        return int(U64.unpack_from(self.buf, self.take(8))[0])

    def raw(self) -> bytes:
        n = self.u32()
        start = self.take(n)
        return self.buf[start:start + n]

    def text(self) -> str:
        try:
            return self.raw().decode('utf-8')
        except UnicodeDecodeError:
            msg = 'a string field is not UTF-8'
            raise Damaged(msg) from None

    def str_map(self) -> dict[str, str]:
        n = self.u32()
        sub = Fields(self.buf, self.take(n), self.pos)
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
            raise Damaged(msg)
        start = self.take(n)
        return {int(U16.unpack_from(self.buf, p)[0]): int(U64.unpack_from(self.buf, p + 2)[0])
                for p in range(start, start + n, 10)}

    def finish(self, exact: bool) -> None:
        if exact and self.pos != self.end:
            msg = f'{self.end - self.pos} bytes are left over after its fields'
            raise Damaged(msg)


class Schema(NamedTuple):
    id: int
    name: str
    encoding: str
    data: bytes


class Channel(NamedTuple):
    id: int
    schema_id: int
    topic: str
    encoding: str
    metadata: dict[str, str]


class Statistics(NamedTuple):
    message_count: int
    schema_count: int
    channel_count: int
    attachment_count: int
    metadata_count: int
    chunk_count: int
    start_ns: int
    end_ns: int
    channel_counts: dict[int, int]


class ChunkIndex(NamedTuple):
    start_ns: int
    end_ns: int
    offset: int
    length: int
    index_offsets: dict[int, int]
    index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


class ChunkHead(NamedTuple):
    start_ns: int
    end_ns: int
    size: int
    crc: int
    compression: str
    data_start: int  # absolute offset of the compressed records
    data_len: int


def parse_header(body: bytes, exact: bool) -> tuple[str, str]:
    f = Fields(body)
    profile, library = f.text(), f.text()
    f.finish(exact)
    return profile, library


def parse_schema(body: bytes, exact: bool) -> Schema:
    f = Fields(body)
    schema = Schema(f.u16(), f.text(), f.text(), f.raw())
    f.finish(exact)
    if schema.id == 0:
        msg = 'schema id 0 is reserved'
        raise Damaged(msg)
    return schema


def parse_channel(body: bytes, exact: bool) -> Channel:
    f = Fields(body)
    cid, sid = f.u16(), f.u16()
    channel = Channel(cid, sid, f.text(), f.text(), f.str_map())
    f.finish(exact)
    return channel


def parse_metadata(body: bytes, exact: bool) -> tuple[str, dict[str, str]]:
    f = Fields(body)
    name = f.text()
    data = f.str_map()
    f.finish(exact)
    return name, data


def parse_statistics(body: bytes) -> Statistics:
    f = Fields(body)
    stats = Statistics(f.u64(), f.u16(), f.u32(), f.u32(), f.u32(), f.u32(), f.u64(), f.u64(), f.id_map())
    f.finish(False)
    return stats


def parse_chunk_index(body: bytes) -> ChunkIndex:
    f = Fields(body)
    start, end, offset, length = f.u64(), f.u64(), f.u64(), f.u64()
    offsets = f.id_map()
    index = ChunkIndex(start, end, offset, length, offsets, f.u64(), f.text(), f.u64(), f.u64())
    f.finish(False)
    return index


def parse_metadata_index(body: bytes) -> tuple[int, int, str]:
    f = Fields(body)
    index = (f.u64(), f.u64(), f.text())
    f.finish(False)
    return index


def parse_summary_offset(body: bytes) -> tuple[int, int, int]:
    f = Fields(body)
    offset = (f.u8(), f.u64(), f.u64())
    f.finish(False)
    return offset


def parse_message_index(body: bytes) -> tuple[int, list[tuple[int, int]]]:
    f = Fields(body)
    cid = f.u16()
    n = f.u32()
    if n % 16:
        msg = f'its {n} bytes of entries are not whole entries of 16 bytes'
        raise Damaged(msg)
    start = f.take(n)
    f.finish(True)
    entries = [(int(a), int(b)) for a, b in MESSAGE_INDEX_ENTRY.iter_unpack(body[start:start + n])]
    return cid, entries


class Message(NamedTuple):
    channel_id: int
    sequence: int
    log_ns: int
    publish_ns: int
    data: bytes
    offset: int  # of the record in the chunk's records (or in the file, outside chunks)


def chunk_records(raw: bytes) -> tuple[list[Message], list[tuple[int, int, bytes]]]:
    """Messages and the other records (schemas, channels) of a chunk's decompressed records."""
    messages: list[Message] = []
    others: list[tuple[int, int, bytes]] = []
    pos, size = 0, len(raw)
    unpack_record, unpack_message = RECORD_HEAD.unpack_from, MESSAGE_HEAD.unpack_from
    while pos < size:
        if size - pos < RECORD_HEAD_SIZE:
            msg = f'ends inside a record header at record byte {pos}'
            raise Damaged(msg)
        opcode, length = unpack_record(raw, pos)
        body = pos + RECORD_HEAD_SIZE
        if length > size - body:
            msg = f'holds {a_record(opcode)} at record byte {pos} that overruns it'
            raise Damaged(msg)
        end = body + length
        if opcode == Opcode.MESSAGE:
            if length < MESSAGE_HEAD_SIZE:
                msg = f'holds a message record of {length} bytes at record byte {pos}, shorter than its header'
                raise Damaged(msg)
            cid, seq, log, pub = unpack_message(raw, body)
            messages.append(Message(cid, seq, log, pub, raw[body + MESSAGE_HEAD_SIZE:end], pos))
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            others.append((pos, opcode, raw[body:end]))
        else:
            msg = f'holds {a_record(opcode)} at record byte {pos}, which chunks do not carry'
            raise Damaged(msg)
        pos = end
    return messages, others
