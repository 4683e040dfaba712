"""Writer of rosbag2 directories with MCAP storage, readable by ros2 bag, rosbags, Foxglove and PlotJuggler.

A bag is a directory ``<path>/`` holding ``<name>_0.mcap`` and ``metadata.yaml`` (rosbag2 format
version 9, as ``ros2 bag record -s mcap`` writes on Jazzy). The MCAP file has profile ``ros2``,
one ``ros2msg`` schema per message type with every nested definition, ``cdr`` channels carrying
``offered_qos_profiles`` and ``topic_type_hash`` metadata, zstd/lz4/uncompressed chunks each
followed by its message indexes, CRCs, and on close a ``rosbag2`` metadata record
(``serialized_metadata``) and the summary section.

Crash behaviour: with ``flush_each_chunk`` (the default) every record the MCAP writer emits,
in particular each completed chunk with its message indexes, is handed to the OS at once, so a
process killed with SIGKILL loses at most the open chunk; metadata records written with
:meth:`BagWriter.set_metadata` reach the file as soon as they are set. Such a file has no
summary or footer (and the directory no ``metadata.yaml``); a linear scan still reads every
complete chunk.

Default chunk size, 256 KiB: one control step of three followers is 19 messages of about
150 bytes (about 2.9 MB/s at 1 kHz), so a chunk holds about 90 ms of a run. That bounds what a
killed recorder loses to a tenth of a second, keeps seeking in Foxglove chunk-granular and
cheap, and is large enough that zstd compresses nearly as well as on whole files (the MCAP
libraries default to 768 KiB-1 MiB, tuned for camera-sized messages).
"""
from __future__ import annotations

from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import yaml
from mcap.opcode import Opcode
from mcap.records import MessageIndex
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, IndexType, Writer
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

from hydro_sync_nodes import __version__

from .errors import BagFormatError
from .records import MESSAGE_HEAD_SIZE, MESSAGE_INDEX_HEAD, MESSAGE_RECORD_HEAD, RECORD_HEAD_SIZE
from .typestore import SCHEMA_ENCODING, msgdef_ros2, type_hash

if TYPE_CHECKING:
    from types import TracebackType

    from rosbags.typesys.store import Typestore

__all__ = [
    'BAG_VERSION',
    'DEFAULT_CHUNK_SIZE',
    'DEFAULT_QOS',
    'BagSummary',
    'BagWriter',
    'Compression',
]

BAG_VERSION = 9
"""rosbag2 metadata format version written (the Jazzy one)."""

DEFAULT_CHUNK_SIZE = 256 * 1024
"""Uncompressed bytes after which a chunk is closed and written [B] (see module docstring)."""

ROS_DISTRO = 'jazzy'
MESSAGE_ENCODING = 'cdr'
PROFILE = 'ros2'

Compression = Literal['zstd', 'lz4', 'none']
_COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, 'none': CompressionType.NONE}

_INFINITE = QosTime(9223372036, 854775807)
DEFAULT_QOS = Qos(
    QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
    _INFINITE, _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False,
)
"""Offered QoS recorded for a topic when none is given: reliable, volatile, keep-last 10,
no deadline, lifespan or lease (``RMW_DURATION_INFINITE``), automatic liveliness."""


def _qos_dict(qos: Qos) -> dict[str, Any]:
    """One QoS profile as rosbag2 version 9 serializes it (policy names in lower case)."""
    return {
        'history': qos.history.name.lower(),
        'depth': qos.depth,
        'reliability': qos.reliability.name.lower(),
        'durability': qos.durability.name.lower(),
        'deadline': {'sec': qos.deadline.sec, 'nsec': qos.deadline.nsec},
        'lifespan': {'sec': qos.lifespan.sec, 'nsec': qos.lifespan.nsec},
        'liveliness': qos.liveliness.name.lower(),
        'liveliness_lease_duration': {
            'sec': qos.liveliness_lease_duration.sec, 'nsec': qos.liveliness_lease_duration.nsec},
        'avoid_ros_namespace_conventions': qos.avoid_ros_namespace_conventions,
    }


def _dump_yaml(data: object) -> str:
    return str(yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True))


class _DirectSink:
    """Unbuffered file for the MCAP writer: each ``write`` goes to the OS before returning."""

    def __init__(self, path: Path) -> None:
        self._raw = open(path, 'xb', buffering=0)  # noqa: SIM115 (closed by BagWriter.close)
        self._pos = 0

    def write(self, data: bytes | memoryview) -> int:
        view = memoryview(data).cast('B')
        done = 0
        while done < len(view):
            done += self._raw.write(view[done:]) or 0
        self._pos += done
        return done

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._raw.close()


class _PackedMessageIndex(MessageIndex):
    """Message index record written with one pack of all entries (same bytes as the library's)."""

    def write(self, stream: Any) -> None:
        stream.start_record(Opcode.MESSAGE_INDEX)
        stream.write(MESSAGE_INDEX_HEAD.pack(self.channel_id, 16 * len(self.records)))
        stream.write(np.array(self.records, dtype='<u8').tobytes())
        stream.finish_record()


class _McapWriter(Writer):
    """The ``mcap`` Writer with a leaner ``add_message`` that emits the same bytes.

    The library's ``add_message`` builds a record object and makes about a dozen small writes
    per message, and its message index makes two per entry (together about 6 us per message
    here, under 170 k messages/s). This override packs the record head in one ``struct`` call
    into the same chunk builder, updates the same statistics and message index (written with one
    pack per channel), then lets the library close chunks, compress, index and summarize. It
    relies on attributes of mcap 1.6 (pinned in requirements.txt); when they are missing it
    falls back to the library method, and ``test/bag/test_writer.py`` checks that both give
    byte-identical files.
    """

    def __init__(self, output: Any, **kwargs: Any) -> None:
        super().__init__(output, **kwargs)
        names = ('_Writer__chunk_builder', '_Writer__statistics', '_Writer__chunk_size', '_Writer__finalize_chunk')
        self._lean = all(hasattr(self, n) for n in names) and getattr(self, names[0]) is not None
        if self._lean:
            self._chunk = getattr(self, names[0])
            self._stats = getattr(self, names[1])
            self._limit: int = getattr(self, names[2])
            self._finalize = getattr(self, names[3])

    def add_message(
        self, channel_id: int, log_time: int, data: bytes | memoryview, publish_time: int, sequence: int = 0,
    ) -> None:
        """Add one message to the open chunk (same contract as ``mcap.writer.Writer.add_message``)."""
        if not self._lean:
            super().add_message(channel_id, log_time, data, publish_time, sequence)  # type: ignore[arg-type]
            return
        stats = self._stats
        if stats.message_count == 0 or log_time < stats.message_start_time:
            stats.message_start_time = log_time
        if log_time > stats.message_end_time:
            stats.message_end_time = log_time
        stats.channel_message_counts[channel_id] += 1
        stats.message_count += 1

        chunk = self._chunk
        if chunk.num_messages == 0 or log_time < chunk.message_start_time:
            chunk.message_start_time = log_time
        if log_time > chunk.message_end_time:
            chunk.message_end_time = log_time
        records = chunk.record_writer
        offset = records.count
        index = chunk.message_indices.get(channel_id)
        if index is None:
            index = chunk.message_indices[channel_id] = _PackedMessageIndex(channel_id=channel_id, records=[])
        index.records.append((log_time, offset))
        chunk.num_messages += 1
        size = MESSAGE_HEAD_SIZE + len(data)
        head = MESSAGE_RECORD_HEAD.pack(Opcode.MESSAGE, size, channel_id, sequence, log_time, publish_time)
        records.write(head + data)
        if offset + RECORD_HEAD_SIZE + size > self._limit:
            self._finalize()

    def add_messages(self, channel_ids: list[int], log_times: list[int], datas: list[bytes]) -> None:
        """``add_message(c, t, d, t)`` for each ``(c, t, d)`` in order (sequence 0); the same bytes, less work."""
        if not self._lean:
            for cid, t, data in zip(channel_ids, log_times, datas, strict=True):
                super().add_message(cid, t, data, t, 0)  # type: ignore[arg-type]
            return
        if not (len(channel_ids) == len(log_times) == len(datas)):
            raise ValueError('add_messages needs equally long channel, time and data lists')
        if not log_times:
            return
        stats = self._stats
        t_min, t_max = min(log_times), max(log_times)
        if stats.message_count == 0 or t_min < stats.message_start_time:
            stats.message_start_time = t_min
        if t_max > stats.message_end_time:
            stats.message_end_time = t_max
        stats.message_count += len(log_times)
        counts = stats.channel_message_counts
        chunk = self._chunk
        records = chunk.record_writer
        indices = chunk.message_indices
        limit = self._limit
        pack = MESSAGE_RECORD_HEAD.pack
        op, head, message_head = Opcode.MESSAGE, RECORD_HEAD_SIZE, MESSAGE_HEAD_SIZE
        offset = records.count
        n = chunk.num_messages
        lo, hi = chunk.message_start_time, chunk.message_end_time
        parts: list[bytes] = []
        for cid, t, data in zip(channel_ids, log_times, datas):
            if n == 0 or t < lo:
                lo = t
            if t > hi:
                hi = t
            index = indices.get(cid)
            if index is None:
                index = indices[cid] = _PackedMessageIndex(channel_id=cid, records=[])
            index.records.append((t, offset))
            counts[cid] += 1
            n += 1
            size = message_head + len(data)
            parts.append(pack(op, size, cid, 0, t, t))
            parts.append(data)
            offset += head + size
            if offset > limit:
                records.write(b''.join(parts))
                parts.clear()
                chunk.num_messages, chunk.message_start_time, chunk.message_end_time = n, lo, hi
                self._finalize()
                offset, n, lo, hi = records.count, 0, 0, 0
        if parts:
            records.write(b''.join(parts))
        chunk.num_messages, chunk.message_start_time, chunk.message_end_time = n, lo, hi


@dataclass(frozen=True)
class BagSummary:
    """What a closed bag holds.

    Attributes:
        path: the bag directory.
        mcap_path: the MCAP file inside it.
        message_count: messages written.
        topic_message_counts: ``{topic: messages}`` in the order topics were added.
        start_ns, end_ns: earliest and latest log time [ns] (0 and 0 for an empty bag).
        size_bytes: size of the MCAP file [B].
        compression: chunk compression used.
    """

    path: Path
    mcap_path: Path
    message_count: int
    topic_message_counts: dict[str, int]
    start_ns: int
    end_ns: int
    size_bytes: int
    compression: str
    metadata_names: tuple[str, ...] = field(default=())

    @property
    def duration_ns(self) -> int:
        """``end_ns - start_ns`` [ns]."""
        return self.end_ns - self.start_ns


@dataclass
class _Topic:
    name: str
    msgtype: str
    digest: str
    qos: Qos
    count: int = 0


class BagWriter:
    """Write one rosbag2 directory with MCAP storage. Use as a context manager; not thread-safe.

    Example::

        with BagWriter(path, typestore=jazzy_typestore()) as bag:
            cid = bag.add_topic('/arm_1/command', 'sensor_msgs/msg/JointState')
            bag.write(cid, stamp_ns, cdr_bytes)

    Leaving the ``with`` block closes the bag, also when an exception is propagating: the MCAP
    summary and ``metadata.yaml`` are then written for whatever was recorded.

    Args:
        path: bag directory to create; it must not exist.
        typestore: typestore giving schema text and type hashes (:func:`jazzy_typestore`).
        chunk_size: uncompressed chunk size after which a chunk is written [B].
        compression: chunk compression, ``'zstd'``, ``'lz4'`` or ``'none'``.
        flush_each_chunk: hand every completed chunk to the OS at once (crash safety); when
            false, writes go through a userspace buffer.

    Raises:
        BagFormatError: ``path`` exists, or an option is invalid.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        typestore: Typestore,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: Compression = 'zstd',
        flush_each_chunk: bool = True,
    ) -> None:
        path = Path(path)
        if path.exists():
            msg = f'{path} exists already, not overwriting.'
            raise BagFormatError(msg)
        if compression not in _COMPRESSION:
            msg = f'unknown compression {compression!r}; expected zstd, lz4 or none.'
            raise BagFormatError(msg)
        if not isinstance(chunk_size, int) or chunk_size <= 0:
            msg = f'chunk_size must be a positive number of bytes, got {chunk_size!r}.'
            raise BagFormatError(msg)
        self.path = path
        self.mcap_path = path / f'{path.name}_0.mcap'
        self.metadata_path = path / 'metadata.yaml'
        self.compression: Compression = compression
        self.chunk_size = chunk_size
        self.flush_each_chunk = flush_each_chunk
        self.summary: BagSummary | None = None
        self._typestore = typestore
        self._mcap: _McapWriter | None = None
        self._sink: Any = None
        self._topics: dict[int, _Topic] = {}
        self._ids: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._counts: dict[int, int] = {}
        self._custom_data: dict[str, str] = {}
        self._metadata_names: list[str] = []
        self._start = 2**64
        self._end = -1

    # ----------------------------------------------------------------- lifecycle

    def open(self) -> None:
        """Create the bag directory and start the MCAP file.

        Raises:
            BagFormatError: the path exists (or appeared since construction) or cannot be created.
        """
        if self._mcap is not None or self.summary is not None:
            msg = f'bag {self.path} was opened already.'
            raise BagFormatError(msg)
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except FileExistsError:
            msg = f'{self.path} exists already, not overwriting.'
            raise BagFormatError(msg) from None
        except OSError as exc:
            msg = f'cannot create bag directory {self.path}: {exc.strerror}.'
            raise BagFormatError(msg) from None
        sink: Any = _DirectSink(self.mcap_path) if self.flush_each_chunk else open(self.mcap_path, 'xb')  # noqa: SIM115
        self._sink = sink
        self._mcap = _McapWriter(
            sink,
            chunk_size=self.chunk_size,
            compression=_COMPRESSION[self.compression],
            index_types=IndexType.ALL,
            use_chunking=True,
            use_statistics=True,
            use_summary_offsets=True,
            enable_crcs=True,
            enable_data_crcs=True,
        )
        self._mcap.start(profile=PROFILE, library=f'hydro_sync_nodes-{__version__}; {LIBRARY_IDENTIFIER}')

    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc_val: BaseException | None,
        exc_tb: TracebackType | None,
    ) -> Literal[False]:
        if exc_type is None:
            self.close()
        else:
            with suppress(Exception):
                self.close()
        return False

    def close(self) -> BagSummary:
        """Write the last chunk, the ``rosbag2`` metadata record, the summary and ``metadata.yaml``.

        Returns:
            What the bag holds (also kept as :attr:`summary`). Closing twice returns it again.
        """
        if self.summary is not None:
            return self.summary
        mcap = self._require_open()
        info = self._bag_info()
        try:
            mcap.flush()  # close the open chunk so the rosbag2 record follows every chunk
            mcap.add_metadata('rosbag2', {'serialized_metadata': _dump_yaml(info)})
            mcap.finish()
        finally:
            self._mcap = None
            self._sink.close()
        tmp = self.metadata_path.with_suffix('.yaml.tmp')
        tmp.write_text(_dump_yaml({'rosbag2_bagfile_information': info}), encoding='utf-8')
        tmp.replace(self.metadata_path)
        start, end = (self._start, self._end) if self._end >= 0 else (0, 0)
        self.summary = BagSummary(
            path=self.path,
            mcap_path=self.mcap_path,
            message_count=sum(self._counts.values()),
            topic_message_counts={t.name: self._counts[cid] for cid, t in self._topics.items()},
            start_ns=start,
            end_ns=end,
            size_bytes=self.mcap_path.stat().st_size,
            compression=self.compression,
            metadata_names=tuple(self._metadata_names),
        )
        return self.summary

    def _require_open(self) -> _McapWriter:
        if self._mcap is None:
            msg = f'bag {self.path} is not open.'
            raise BagFormatError(msg)
        return self._mcap

    # ----------------------------------------------------------------- content

    def add_topic(self, topic: str, msgtype: str, qos: Qos | None = None) -> int:
        """Register a topic; returns its id for :meth:`write`.

        Args:
            topic: topic name, e.g. ``'/arm_1/command'``.
            msgtype: full message type, e.g. ``'sensor_msgs/msg/JointState'``.
            qos: offered QoS to record; :data:`DEFAULT_QOS` when ``None``.

        Raises:
            BagFormatError: the bag is not open, the topic is registered already, or the type
                is unknown to the typestore.
        """
        mcap = self._require_open()
        if topic in self._ids:
            msg = f'topic {topic} is registered already.'
            raise BagFormatError(msg)
        qos = DEFAULT_QOS if qos is None else qos
        digest = type_hash(self._typestore, msgtype)
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            text = msgdef_ros2(self._typestore, msgtype)
            schema_id = mcap.register_schema(msgtype, SCHEMA_ENCODING, text.encode())
            self._schemas[msgtype] = schema_id
        channel_id = mcap.register_channel(
            topic, MESSAGE_ENCODING, schema_id,
            {'offered_qos_profiles': _dump_yaml([_qos_dict(qos)]), 'topic_type_hash': digest},
        )
        self._topics[channel_id] = _Topic(topic, msgtype, digest, qos)
        self._ids[topic] = channel_id
        self._counts[channel_id] = 0
        return channel_id

    def topic_id(self, topic: str) -> int:
        """Id of a registered topic.

        Raises:
            BagFormatError: the topic was not added.
        """
        try:
            return self._ids[topic]
        except KeyError:
            msg = f'topic {topic} was not added to bag {self.path}.'
            raise BagFormatError(msg) from None

    def write(self, topic_or_id: str | int, stamp_ns: int, data: bytes | memoryview, *, sequence: int = 0) -> None:
        """Write one serialized message; its log time and publish time are both ``stamp_ns``.

        Args:
            topic_or_id: topic name or the id :meth:`add_topic` returned.
            stamp_ns: message time [ns], >= 0 (the header stamp for contract topics).
            data: CDR bytes of the message.
            sequence: publisher sequence number, 0 if unknown.

        Raises:
            BagFormatError: the bag is not open, the topic is unknown, or the time is negative.
        """
        mcap = self._mcap
        if mcap is None:
            self._require_open()
        cid = topic_or_id if type(topic_or_id) is int else self._ids.get(topic_or_id)  # type: ignore[arg-type]
        try:
            self._counts[cid] += 1  # type: ignore[index]
        except KeyError:
            msg = f'topic {topic_or_id!r} was not added to bag {self.path}.'
            raise BagFormatError(msg) from None
        if stamp_ns < self._start:
            if stamp_ns < 0:
                self._counts[cid] -= 1  # type: ignore[index]
                msg = f'message time {stamp_ns} ns is negative.'
                raise BagFormatError(msg)
            self._start = stamp_ns
        if stamp_ns > self._end:
            self._end = stamp_ns
        mcap.add_message(cid, stamp_ns, data, stamp_ns, sequence)  # type: ignore[union-attr,arg-type]

    def write_many(self, topic_ids: list[int], stamps_ns: list[int], datas: list[bytes]) -> None:
        """:meth:`write` of each ``(topic id, stamp, data)`` in order (sequence 0), in one call.

        Writes the same bytes as the loop of :meth:`write` at a fraction of its cost.

        Raises:
            BagFormatError: the bag is not open, an id is unknown, a time is negative, or the
                lists differ in length (nothing is written then).
        """
        mcap = self._mcap
        if mcap is None:
            self._require_open()
        if not (len(topic_ids) == len(stamps_ns) == len(datas)):
            msg = (f'write_many needs equally long lists, got {len(topic_ids)} ids, {len(stamps_ns)} stamps '
                   f'and {len(datas)} messages.')
            raise BagFormatError(msg)
        if not stamps_ns:
            return
        per_topic: dict[int, int] = {}
        for cid in topic_ids:
            per_topic[cid] = per_topic.get(cid, 0) + 1
        unknown = next((c for c in per_topic if c not in self._counts), None)
        if unknown is not None:
            msg = f'topic {unknown!r} was not added to bag {self.path}.'
            raise BagFormatError(msg)
        lo, hi = min(stamps_ns), max(stamps_ns)
        if lo < 0:
            msg = f'message time {lo} ns is negative.'
            raise BagFormatError(msg)
        for cid, n in per_topic.items():
            self._counts[cid] += n
        self._start = min(self._start, lo)
        self._end = max(self._end, hi)
        mcap.add_messages(topic_ids, stamps_ns, datas)  # type: ignore[union-attr]

    def set_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write an MCAP metadata record now (it survives a later crash).

        Args:
            name: record name, e.g. :data:`hydro_sync_nodes.contract.METADATA_NAME`.
            data: string keys and string values.

        Raises:
            BagFormatError: the bag is not open, the name is reserved, or a key/value is not a str.
        """
        mcap = self._require_open()
        if name == 'rosbag2':
            msg = "metadata name 'rosbag2' is reserved for the bag information."
            raise BagFormatError(msg)
        bad = next((k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)), None)
        if bad is not None:
            msg = f'metadata {name!r} entry {bad!r} is not a string key with a string value.'
            raise BagFormatError(msg)
        mcap.add_metadata(name, dict(data))
        self._metadata_names.append(name)

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one ``custom_data`` entry of ``metadata.yaml`` (written on close).

        Raises:
            BagFormatError: key or value is not a str.
        """
        if not isinstance(key, str) or not isinstance(value, str):
            msg = f'custom_data entry {key!r} must be a string key with a string value.'
            raise BagFormatError(msg)
        self._custom_data[key] = value

    def flush(self) -> None:
        """Close the open chunk now and hand everything to the OS (bounds loss by time).

        Each call ends a chunk, so calling it far more often than chunks fill costs compression.
        """
        mcap = self._require_open()
        mcap.flush()
        self._sink.flush()

    # ----------------------------------------------------------------- metadata

    def _bag_info(self) -> dict[str, Any]:
        count = sum(self._counts.values())
        start, end = (self._start, self._end) if self._end >= 0 else (0, 0)
        duration = end - start
        name = self.mcap_path.name
        return {
            'version': BAG_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': t.name,
                        'type': t.msgtype,
                        'serialization_format': MESSAGE_ENCODING,
                        'offered_qos_profiles': [_qos_dict(t.qos)],
                        'type_description_hash': t.digest,
                    },
                    'message_count': self._counts[cid],
                }
                for cid, t in self._topics.items()
            ],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [name],
            'files': [{
                'path': name,
                'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': duration},
                'message_count': count,
            }],
            'custom_data': dict(self._custom_data),
            'ros_distro': ROS_DISTRO,
        }

