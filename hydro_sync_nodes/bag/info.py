"""What a bag holds, the library behind ``hydrosync bag info``.

:func:`bag_report` summarizes a bag (from the MCAP summary when it is intact, else from a
linear pass of :class:`~hydro_sync_nodes.bag.walk.FileWalk`) and :func:`format_report` prints
it the way ``ros2 bag info`` does. ``bag_info``, ``BagInfo`` and ``TopicInfo`` are other names
of ``bag_report``, ``BagReport`` and ``TopicReport``.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hydro_sync_nodes.contract import METADATA_NAME

from .reader import custom_data_metadata
from .walk import FileWalk, McapFile, Problems, locate_bag

__all__ = [
    'BagInfo',
    'BagReport',
    'TopicInfo',
    'TopicReport',
    'bag_info',
    'bag_report',
    'format_report',
]


@dataclass(frozen=True)
class TopicReport:
    """One topic of a bag: type, message count, rate and serialization format."""

    name: str
    msgtype: str
    message_count: int
    rate_hz: float
    serialization: str

    @property
    def message_encoding(self) -> str:
        """The channel's message encoding, i.e. ``serialization``."""
        return self.serialization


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


def _rate(count: int, duration_ns: int) -> float:
    """Messages per second: ``(count - 1) / duration`` (a 1 kHz topic over 2.999 s is 1000 Hz)."""
    if count < 2 or duration_ns <= 0:
        return 0.0
    return (count - 1) / (duration_ns / 1e9)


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
    bag = locate_bag(path)
    problems = Problems()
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
        with McapFile(path_) as file:
            sizes.append((path_, file.size))
            walk = FileWalk(file, problems)
            walk.run(summary_only=True)
            records = walk.read_metadata_by_index() if walk.summary_ok and walk.statistics else None
            if records is None:
                walk = FileWalk(file, problems)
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
        metadata = custom_data_metadata(bag.info)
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


bag_info = bag_report
BagInfo = BagReport
TopicInfo = TopicReport
