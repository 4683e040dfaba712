"""Rebuild a readable bag from a damaged or truncated one, the library behind ``hydrosync bag recover``.

:func:`recover_bag` keeps every intact chunk of a bag (a recorder killed mid-run, a copy cut
short, flipped bytes) and writes them to a new bag; it raises :class:`RecoverError` (a
:class:`~hydro_sync_nodes.bag.errors.BagFormatError`) when nothing can be saved.
"""
from __future__ import annotations

import json
import shutil
from collections import Counter
from contextlib import suppress
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import yaml
from rosbags.rosbag2.metadata import parse_qos

from hydro_sync_nodes.contract import METADATA_NAME, MSG_JOINT_STATE

from .cdr import decode_joint_state, decode_joint_state_batch, decode_joint_trajectory, decode_joint_trajectory_batch
from .errors import BagFormatError
from .reader import YAML_LOADER, contract_topic_type, contract_type, custom_data_metadata
from .typestore import jazzy_typestore
from .walk import DroppedRange, FileWalk, McapFile, Problems, locate_bag
from .writer import DEFAULT_QOS, BagWriter

if TYPE_CHECKING:
    from rosbags.interfaces import Qos
    from rosbags.typesys.store import Typestore

    from .records import Channel, Message
    from .walk import BagLocation

__all__ = [
    'DroppedRange',
    'RecoverError',
    'RecoverResult',
    'format_recover',
    'recover_bag',
]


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


@lru_cache(maxsize=64)
def _qos_from_text(text: str) -> Qos:
    """The first offered QoS profile of a channel's ``offered_qos_profiles`` YAML, else the default."""
    try:
        profiles = parse_qos(yaml.load(text, Loader=YAML_LOADER) or [])  # noqa: S506 - a safe loader
    except Exception:  # noqa: BLE001 - any unreadable QoS text falls back to the default profile
        return DEFAULT_QOS
    return profiles[0] if profiles else DEFAULT_QOS


def _qos(channel: Channel) -> Qos:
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

    def _type(self, walk: FileWalk, channel: Channel) -> tuple[str | None, str]:
        """Output type of a channel, or ``None`` and why it cannot be written."""
        contract = contract_topic_type(channel.topic)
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

    def channel_id(self, walk: FileWalk, cid: int) -> int | str:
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

    def add_channels(self, walk: FileWalk) -> None:
        """Add the topic of every channel known so far (also those without messages)."""
        for cid in [*walk.channels, *walk.summary_channels]:
            self.channel_id(walk, cid)

    def __call__(self, walk: FileWalk, chunk: int | None, messages: list[Message]) -> None:
        self.add_channels(walk)
        groups: dict[int, list[Message]] = {}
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
            good = self._decodable(topic, group) if contract_type(topic) is not None else group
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

    def _decodable(self, topic: str, group: list[Message]) -> list[Message]:
        """The messages of a contract topic that decode (all of them, unless the file is damaged)."""
        joint_state = contract_type(topic) == MSG_JOINT_STATE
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
    bag = locate_bag(path)
    source = Path(path)
    base = source if source.is_file() and source.name != 'metadata.yaml' else bag.path
    out_path = _default_out(base) if out is None else Path(out)
    if out_path.exists():
        msg = f'{out_path} exists already, not overwriting; choose another --out.'
        raise BagFormatError(msg)
    problems = Problems()
    rebuild = _Rebuild(out_path, store)
    walks: list[FileWalk] = []
    try:
        for file_path in bag.files:
            with McapFile(file_path) as file:
                walk = FileWalk(file, problems, on_messages=rebuild)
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


def _carry_metadata(bag: BagLocation, walks: list[FileWalk], rebuild: _Rebuild) -> dict[str, str]:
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
    return hydro if hydro is not None else custom_data_metadata(bag.info)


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
