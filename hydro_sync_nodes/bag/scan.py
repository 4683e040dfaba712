"""One linear pass over an MCAP file: schemas, channels, metadata records and raw messages.

The scan reads records front to back (it never needs the summary section, but takes the schemas
and channels repeated there, since a topic without messages has its channel only there), so it
reads files whose writer was killed as far as their last complete chunk. Schema, channel, metadata and
header records are parsed with the ``mcap`` library's record classes; chunk contents are
decompressed and cut into messages here with one ``struct`` call per record, and message index
records are skipped unparsed. Both are what makes it several times faster than iterating
``mcap.reader`` messages (see ``test/bag/bench_bag_io.py``).
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from typing import TYPE_CHECKING

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Header, Metadata, Schema

from .errors import BagFormatError
from .records import CHUNK_HEAD, FOOTER, MAGIC, MESSAGE_HEAD, MESSAGE_HEAD_SIZE, RECORD_HEAD, RECORD_HEAD_SIZE, U64

if TYPE_CHECKING:
    from collections.abc import Container
    from pathlib import Path

__all__ = [
    'MAX_CHUNK_BYTES',
    'MAX_COMPRESSION_RATIO',
    'McapScan',
    'RawMessages',
    'chunk_size_limit',
    'decompress_chunk',
    'scan_mcap',
]


@dataclass
class RawMessages:
    """Messages of one channel in file order: log times [ns] and CDR bytes."""

    log_times: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)


@dataclass
class McapScan:
    """What one pass over an MCAP file found.

    Attributes:
        profile: header profile (``'ros2'`` for ROS 2 bags).
        library: header library string.
        schemas: ``{schema id: Schema}``.
        channels: ``{channel id: Channel}``.
        metadata: metadata records in file order as ``(name, {key: value})``.
        messages: ``{channel id: RawMessages}`` for the channels asked for.
        counts: ``{channel id: messages seen}`` for every channel.
        chunks: complete chunks read.
        complete: the file ends with a footer and the closing magic.
        truncated_at: byte offset of the first incomplete record, or ``None``.
    """

    profile: str = ''
    library: str = ''
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    messages: dict[int, RawMessages] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    chunks: int = 0
    complete: bool = False
    truncated_at: int | None = None
    start_ns: int | None = None
    end_ns: int | None = None


def _stream(buf: bytes | memoryview) -> ReadDataStream:
    return ReadDataStream(BytesIO(buf))


MAX_CHUNK_BYTES = 1 << 30
"""Largest uncompressed chunk accepted [B]; a chunk declaring more is taken as damaged."""

MAX_COMPRESSION_RATIO = 256
"""Largest uncompressed size accepted per byte of file (about lz4's ceiling; zstd bags here
compress 3-10 times), so a damaged size field or a crafted frame cannot make a small file
allocate gigabytes."""

_BLOCK = 1 << 20  # decompression output is produced and checked in blocks of this size [B]


def chunk_size_limit(file_size: int) -> int:
    """Largest uncompressed chunk [B] accepted in a file of ``file_size`` bytes.

    ``MAX_COMPRESSION_RATIO`` times the file size, at least 1 MiB, at most ``MAX_CHUNK_BYTES``.
    """
    return min(MAX_CHUNK_BYTES, max(_BLOCK, MAX_COMPRESSION_RATIO * file_size))


def decompress_chunk(compression: str, payload: bytes | memoryview, size: int, limit: int) -> bytes:
    """Decompress one chunk's records, never producing more than ``size + 1`` bytes.

    The output is read in 1 MiB blocks and stops one byte past the declared size, so memory is
    bounded by ``min(size, limit)`` whatever the length fields or the frame header claim.

    Args:
        compression: the chunk's compression, ``''``, ``'zstd'`` or ``'lz4'``.
        payload: the compressed records.
        size: the chunk's declared uncompressed size [B].
        limit: largest size accepted [B] (:func:`chunk_size_limit`).

    Returns:
        Exactly ``size`` bytes.

    Raises:
        ValueError: the size is over the limit, the compression is unknown, the data does not
            decompress, or it decompresses to another size (the message says which).
    """
    if size > limit:
        msg = f'declares {size} uncompressed bytes, more than the {limit} accepted'
        raise ValueError(msg)
    if compression == '':
        if len(payload) != size:
            msg = f'holds {len(payload)} bytes but declares {size}'
            raise ValueError(msg)
        return bytes(payload)
    parts: list[bytes] = []
    total = 0
    try:
        if compression == 'zstd':
            declared = zstandard.get_frame_parameters(payload).content_size
            if declared not in (size, zstandard.CONTENTSIZE_UNKNOWN):
                msg = f'has a zstd frame of {declared} bytes but declares {size}'
                raise ValueError(msg)
            reader = zstandard.ZstdDecompressor().stream_reader(payload, read_across_frames=True)
            while total <= size:
                block = reader.read(min(_BLOCK, size + 1 - total))
                if not block:
                    break
                parts.append(block)
                total += len(block)
        elif compression == 'lz4':
            dec = lz4.frame.LZ4FrameDecompressor()
            data: bytes | memoryview = payload
            while total <= size and not dec.eof:
                block = dec.decompress(data, max_length=min(_BLOCK, size + 1 - total))
                data = b''
                if not block and dec.needs_input:
                    break
                parts.append(block)
                total += len(block)
        else:
            msg = f'uses unsupported compression {compression!r}'
            raise ValueError(msg)
    except ValueError:
        raise
    except Exception as exc:  # noqa: BLE001 - any codec failure means damaged data
        msg = f'does not decompress as {compression} ({type(exc).__name__})'
        raise ValueError(msg) from None
    if total != size:
        got = 'more than' if total > size else f'{total} bytes, not'
        msg = f'decompresses to {got} the {size} bytes it declares'
        raise ValueError(msg)
    return b''.join(parts)


def _decompress(path: Path, compression: str, payload: memoryview, size: int, limit: int) -> bytes:
    try:
        return decompress_chunk(compression, payload, size, limit)
    except ValueError as exc:
        if compression not in ('', 'zstd', 'lz4'):
            msg = f'{path} uses unsupported chunk compression {compression!r}.'
        else:
            msg = f'{path} has a chunk that {exc}.'
        raise BagFormatError(msg) from None


class _Scanner:
    def __init__(self, path: Path, wanted: Container[str] | None, validate_crcs: bool, file_size: int) -> None:
        self.path = path
        self.limit = chunk_size_limit(file_size)
        self.wanted = wanted
        self.validate_crcs = validate_crcs
        self.scan = McapScan()
        self.keep: dict[int, RawMessages | None] = {}

    def _bucket(self, channel_id: int) -> RawMessages | None:
        bucket = self.keep.get(channel_id, False)
        if bucket is False:
            channel = self.scan.channels.get(channel_id)
            if channel is None or self.wanted is None or channel.topic in self.wanted:
                bucket = self.scan.messages.setdefault(channel_id, RawMessages())
            else:
                bucket = None
            if channel is not None:
                self.keep[channel_id] = bucket
        return bucket  # type: ignore[return-value]

    def record(self, opcode: int, body: memoryview) -> None:
        scan = self.scan
        if opcode == Opcode.SCHEMA:
            schema = Schema.read(_stream(body))
            scan.schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            channel = Channel.read(_stream(body))
            scan.channels[channel.id] = channel
            scan.counts.setdefault(channel.id, 0)
            self.keep.pop(channel.id, None)
        elif opcode == Opcode.METADATA:
            meta = Metadata.read(_stream(body))
            scan.metadata.append((meta.name, meta.metadata))
        elif opcode == Opcode.HEADER:
            header = Header.read(_stream(body))
            scan.profile, scan.library = header.profile, header.library
        elif opcode == Opcode.MESSAGE:
            self.messages(body, 0, len(body), single=True)

    def messages(self, buf: memoryview | bytes, pos: int, end: int, *, single: bool = False) -> None:
        """Cut message records out of ``buf[pos:end]`` (chunk content, or one message body)."""
        scan, counts = self.scan, self.scan.counts
        unpack_record, unpack_message = RECORD_HEAD.unpack_from, MESSAGE_HEAD.unpack_from
        head, message_head = RECORD_HEAD_SIZE, MESSAGE_HEAD_SIZE
        first, last = scan.start_ns, scan.end_ns
        while pos < end:
            if single:
                opcode, length, body = Opcode.MESSAGE, end, 0
            else:
                opcode, length = unpack_record(buf, pos)
                body = pos + head
                if body + length > end:
                    msg = f'{self.path} has a chunk whose records overrun it.'
                    raise BagFormatError(msg)
            if opcode == Opcode.MESSAGE:
                if length < message_head:
                    msg = f'{self.path} has a message record of {length} bytes, shorter than its header.'
                    raise BagFormatError(msg)
                cid, _, log_time, _ = unpack_message(buf, body)
                counts[cid] = counts.get(cid, 0) + 1
                if first is None or log_time < first:
                    first = log_time
                if last is None or log_time > last:
                    last = log_time
                bucket = self._bucket(cid)
                if bucket is not None:
                    bucket.log_times.append(log_time)
                    bucket.data.append(bytes(buf[body + message_head:body + length]))
            else:
                self.record(opcode, memoryview(buf)[body:body + length])
            if single:
                break
            pos = body + length
        scan.start_ns, scan.end_ns = first, last

    def chunk(self, body: memoryview) -> None:
        _, _, size, crc, clen = CHUNK_HEAD.unpack_from(body, 0)
        name_at = CHUNK_HEAD.size
        compression = bytes(body[name_at:name_at + clen]).decode()
        (dlen,) = U64.unpack_from(body, name_at + clen)
        start = name_at + clen + U64.size
        raw = _decompress(self.path, compression, body[start:start + dlen], size, self.limit)
        if self.validate_crcs and crc and zlib.crc32(raw) != crc:
            msg = f'{self.path} has a chunk that fails its CRC check.'
            raise BagFormatError(msg)
        self.messages(raw, 0, len(raw))
        self.scan.chunks += 1


def scan_mcap(
    path: Path,
    *,
    topics: Container[str] | None = None,
    allow_truncated: bool = False,
    validate_crcs: bool = True,
) -> McapScan:
    """Read an MCAP file in one pass (the file is read into memory whole).

    Args:
        path: the ``.mcap`` file.
        topics: topics whose messages to keep (all when ``None``); others are only counted.
        allow_truncated: accept a file that ends before its footer (as a killed writer leaves
            it) and return what its complete records hold; otherwise such a file is an error.
        validate_crcs: check each chunk's CRC of its uncompressed content.

    Raises:
        BagFormatError: the file is missing, is not MCAP, is damaged, or is truncated and
            ``allow_truncated`` is false.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        msg = f'cannot read {path}: {exc.strerror}.'
        raise BagFormatError(msg) from None
    if data[:len(MAGIC)] != MAGIC:
        msg = f'{path} is not an MCAP file (bad magic).'
        raise BagFormatError(msg)
    return _scan(path, memoryview(data), topics, allow_truncated, validate_crcs)


def _scan(
    path: Path, buf: memoryview, topics: Container[str] | None, allow_truncated: bool, validate_crcs: bool,
) -> McapScan:
    scanner = _Scanner(path, topics, validate_crcs, len(buf))
    scan = scanner.scan
    size = len(buf)
    pos = len(MAGIC)
    summary = False  # past the data section: only schemas and channels are taken
    try:
        while True:
            if pos + RECORD_HEAD_SIZE > size:
                scan.truncated_at = pos
                break
            opcode, length = RECORD_HEAD.unpack_from(buf, pos)
            body = pos + RECORD_HEAD_SIZE
            if body + length > size:
                scan.truncated_at = pos
                break
            if opcode == Opcode.CHUNK:
                scanner.chunk(buf[body:body + length])
            elif opcode == Opcode.FOOTER:
                if pos != size - len(MAGIC) - FOOTER.size:
                    msg = f'{path} has a footer record at byte {pos}, before the end of the file.'
                    raise BagFormatError(msg)
                break
            elif opcode == Opcode.DATA_END:
                summary = True
            elif summary and opcode not in (Opcode.SCHEMA, Opcode.CHANNEL):
                pass  # indexes and statistics: the scan has counted for itself
            else:
                scanner.record(opcode, buf[body:body + length])
            pos = body + length
    except (struct.error, ValueError, McapError) as exc:  # McapError: a string or map overruns its record
        msg = f'{path} has a damaged record at byte {pos} ({type(exc).__name__}).'
        raise BagFormatError(msg) from None
    if scan.truncated_at is None:
        scan.complete = _has_footer(buf)
    if not scan.complete and not allow_truncated:
        msg = f'{path} ends before its footer (the writer did not finish); recover it first.'
        raise BagFormatError(msg)
    return scan


def _has_footer(buf: memoryview) -> bool:
    if len(buf) < 2 * len(MAGIC) + FOOTER.size:
        return False
    return bytes(buf[-len(MAGIC):]) == MAGIC and buf[-len(MAGIC) - FOOTER.size] == Opcode.FOOTER
