"""Read a run back from a rosbag2/MCAP bag as numpy arrays, and locate the files of any bag.

:func:`read_run` makes one linear pass over the MCAP file(s) (:func:`~hydro_sync_nodes.bag.scan.scan_mcap`:
no seeking, no message objects), then decodes each contract topic at once with the batch CDR
decoders: every topic becomes int64 stamps [ns] and (K, width) float64 matrices. The pass needs
no summary section, so bags of a killed recorder read with ``allow_truncated=True``.

Why not ``mcap.reader`` or ``rosbags``: both build an object (and with rosbags' typestore a
message) per message and merge chunks in time order; on a 380 k message run they are several
times slower than the scan plus batch decoding (figures in ``test/bag/bench_bag_io.py``).

A path is a bag directory (``metadata.yaml`` naming MCAP files, or without ``metadata.yaml``
the ``*.mcap`` files in it, as a killed recorder leaves them) or one ``.mcap`` file.

A run recorded under a ROS namespace (``hydrosync run --namespace /cell_a``) has its contract
topics under it (``/cell_a/arm_1/command``); :func:`read_run` strips that one namespace and keeps it
in :attr:`RunData.namespace`, so the scorer reads such bags unchanged.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from hydro_sync_nodes.contract import (
    FOLLOWER_LEAVES,
    LEADER_ESTIMATE,
    METADATA_NAME,
    MSG_JOINT_TRAJECTORY,
    MSG_MARKER_ARRAY,
    TOPIC_REFERENCE,
    TOPIC_VIZ,
    arm_topic,
    bag_namespace,
    ns_to_seconds,
    parse_arm_topic,
    seconds_to_ns,
    split_topic,
)
from hydro_sync_nodes.engine.runlog import FollowerLog, RunLog

from .cdr import decode_joint_state_batch, decode_joint_trajectory_batch
from .errors import BagFormatError
from .records import MAGIC
from .scan import McapScan, scan_mcap

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

__all__ = [
    'YAML_LOADER',
    'FollowerData',
    'JointStateSeries',
    'RunData',
    'TrajectorySeries',
    'bag_files',
    'contract_topic_type',
    'contract_type',
    'custom_data_metadata',
    'read_run',
]


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class JointStateSeries:
    """One ``JointState`` topic: K messages of one shape, sorted by stamp.

    Attributes:
        topic: topic name.
        stamps_ns: (K,) header stamps [ns].
        log_times_ns: (K,) MCAP log times [ns] (equal to the stamps in bags written here).
        names: ``name`` entries as recorded (with their ``arm_<i>/`` prefix where the contract has one).
        position, velocity, effort: (K, width) float64; width 0 for an empty field.
    """

    topic: str
    stamps_ns: NDArray[np.int64]
    log_times_ns: NDArray[np.int64]
    names: tuple[str, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]


@dataclass(frozen=True)
class TrajectorySeries:
    """One one-point ``JointTrajectory`` topic: K messages of one shape, sorted by stamp.

    Attributes:
        topic: topic name.
        stamps_ns, log_times_ns: (K,) header stamps and MCAP log times [ns].
        joint_names: ``joint_names`` as recorded.
        positions, velocities, accelerations, effort: (K, width) float64 fields of the point.
        time_from_start_ns: (K,) the point's ``time_from_start`` [ns].
    """

    topic: str
    stamps_ns: NDArray[np.int64]
    log_times_ns: NDArray[np.int64]
    joint_names: tuple[str, ...]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]
    effort: NDArray[np.float64]
    time_from_start_ns: NDArray[np.int64]


@dataclass(frozen=True)
class FollowerData:
    """The topics of follower ``index`` (0-based; topics ``/arm_<index + 1>/...``).

    ``actuator_states`` is empty where the plant has no measured actuator states, and in bags of contract
    3 and earlier (their ``joint_states`` carry those states after the joints): use :meth:`extras`.
    """

    index: int
    joint_states: JointStateSeries
    shared_state: TrajectorySeries
    command: JointStateSeries
    controller_state: JointStateSeries
    plant_state: JointStateSeries
    plant_internals: JointStateSeries
    actuator_states: JointStateSeries | None = None

    def extras(self, n_joints: int) -> tuple[tuple[str, ...], NDArray[np.float64]]:
        """Names (as recorded) and (K, n) values of the measured actuator states: from ``actuator_states``, or
        (contract <= 3) from ``joint_states`` after its first ``n_joints`` names."""
        a = self.actuator_states
        if a is not None and a.stamps_ns.size:
            return a.names, a.position
        js = self.joint_states
        return js.names[n_joints:], js.position[:, n_joints:]


@dataclass(frozen=True)
class RunData:
    """A run read from a bag.

    Attributes:
        path: the bag path as given.
        reference: ``/leader/reference``.
        followers: one :class:`FollowerData` per follower, index 0 = ``/arm_1``.
        metadata: the ``hydro_sync`` metadata (empty if the bag has none).
        other_topics: ``{topic: msgtype}`` of recorded topics not decoded here (``/viz/arms``,
            ``/diagnostics``, anything else), with the names as recorded.
        complete: every file ended with its footer (false for a read of a killed recording).
        namespace: the ROS namespace the contract topics were recorded under (``''`` for none,
            e.g. ``'/cell_a'``); series keep the names as recorded in ``topic``.
    """

    path: Path
    reference: TrajectorySeries
    followers: tuple[FollowerData, ...]
    metadata: dict[str, str]
    other_topics: dict[str, str]
    complete: bool
    namespace: str = ''

    def to_runlog(self) -> RunLog:
        """The run as a :class:`RunLog` (inverse of :func:`~hydro_sync_nodes.bag.export.write_run`).

        Prefixes ``leader/`` and ``arm_<i>/`` are stripped from names; ``t`` is
        ``ns_to_seconds`` of the stamps and ``dt`` that of the first stamp step (with fewer than
        two steps, the metadata's ``dt``, else 0).

        Raises:
            BagFormatError: the topics do not share one list of stamps (a live recording that
                lost messages), or ``joint_states`` does not start with the joints.
        """
        stamps = self.reference.stamps_ns
        series: list[Any] = [self.reference]
        for f in self.followers:
            series += [f.joint_states, f.shared_state, f.command, f.controller_state, f.plant_state,
                       f.plant_internals]
            if f.actuator_states is not None and f.actuator_states.stamps_ns.size:
                series.append(f.actuator_states)
        for s in series:
            if not np.array_equal(s.stamps_ns, stamps):
                msg = f'{s.topic} does not have the stamps of {TOPIC_REFERENCE}; the topics share no time base.'
                raise BagFormatError(msg)
        t = np.array([ns_to_seconds(int(ns)) for ns in stamps], dtype=np.float64)
        dt = ns_to_seconds(int(stamps[1] - stamps[0])) if stamps.size > 1 else _metadata_dt(self.metadata)
        ref = self.reference
        dt_ns = int(stamps[1] - stamps[0]) if stamps.size > 1 else seconds_to_ns(dt)
        followers = [_follower_log(f, dt_ns) for f in self.followers]
        return RunLog(
            t=t,
            dt=dt,
            leader_joint_names=tuple(_strip('leader/', n) for n in ref.joint_names),
            reference_position=ref.positions,
            reference_velocity=ref.velocities,
            reference_acceleration=ref.accelerations,
            followers=followers,
            metadata=dict(self.metadata),
        )


def _metadata_dt(metadata: dict[str, str]) -> float:
    try:
        return float(metadata.get('dt', '0'))
    except ValueError:
        return 0.0


def _strip(prefix: str, name: str) -> str:
    return name[len(prefix):] if name.startswith(prefix) else name


def _follower_log(f: FollowerData, dt_ns: int) -> FollowerLog:
    prefix = f'arm_{f.index + 1}/'
    estimate = f'{prefix}{LEADER_ESTIMATE}/'
    shared = f.shared_state.joint_names
    joints = tuple(_strip(prefix, n) for n in shared if not n.startswith(estimate))
    nj = len(joints)
    has_estimate = len(shared) == 2 * nj and all(n == f'{estimate}{j}' for n, j in zip(shared[nj:], joints))
    js = f.joint_states
    if tuple(_strip(prefix, n) for n in js.names[:nj]) != joints:
        msg = f'{js.topic} names do not start with the joints of {f.shared_state.topic}.'
        raise BagFormatError(msg)
    extra_names, extra = f.extras(nj)
    return FollowerLog(
        joint_names=joints,
        input_names=tuple(_strip(prefix, n) for n in f.command.names),
        diagnostic_names=f.controller_state.names,
        internal_names=f.plant_internals.names,
        extra_names=tuple(_strip(prefix, n) for n in extra_names),
        measured_position=js.position[:, :nj],
        measured_velocity=js.velocity[:, :nj],
        measured_extra=extra,
        command=f.command.effort,
        diagnostics=f.controller_state.position,
        true_position=f.plant_state.position,
        true_velocity=f.plant_state.velocity,
        applied_input=f.plant_state.effort,
        internals=f.plant_internals.position,
        leader_estimate_position=f.shared_state.positions[:, nj:] if has_estimate else None,
        leader_estimate_velocity=f.shared_state.velocities[:, nj:] if has_estimate else None,
        leader_estimate_age=(f.shared_state.time_from_start_ns // dt_ns) if has_estimate and dt_ns > 0 else None,
    )


# --------------------------------------------------------------------------- locating files


YAML_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
"""libyaml's safe loader where PyYAML has it: it refuses nesting deeper than 1000 levels at once,
where the pure-Python scanner takes quadratic time on deeply nested garbage (1.7 s for 3000
``[``, hours for a megabyte of them)."""


def _load_metadata_yaml(path: Path) -> dict[str, Any]:
    try:
        doc = yaml.load(path.read_text(encoding='utf-8'), Loader=YAML_LOADER)  # noqa: S506 - a safe loader
    except (OSError, yaml.YAMLError, ValueError, RecursionError):  # ValueError: bad UTF-8 or a bad date
        doc = None
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        msg = f'{path} is not a rosbag2 metadata file.'
        raise BagFormatError(msg)
    return info


def bag_files(path: Path | str) -> tuple[list[Path], dict[str, Any] | None]:
    """The MCAP files of a bag and its parsed ``rosbag2_bagfile_information`` (``None`` if absent).

    Raises:
        BagFormatError: the path is missing, is not a bag, or uses a storage other than MCAP.
    """
    path = Path(path)
    if not path.exists():
        msg = f'{path} does not exist.'
        raise BagFormatError(msg)
    if path.is_file():
        if path.name == 'metadata.yaml':
            return bag_files(path.parent)
        with path.open('rb') as fh:
            if fh.read(len(MAGIC)) != MAGIC:
                msg = f'{path} is not an MCAP file or a bag directory.'
                raise BagFormatError(msg)
        return [path], None
    meta_path = path / 'metadata.yaml'
    if not meta_path.exists():
        files = sorted(path.glob('*.mcap'))
        if not files:
            msg = f'{path} is not a bag (no metadata.yaml and no .mcap file).'
            raise BagFormatError(msg)
        return files, None
    info = _load_metadata_yaml(meta_path)
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        msg = f'{path} uses storage {storage!r}; only mcap bags are read.'
        raise BagFormatError(msg)
    if info.get('compression_mode') == 'file':
        msg = f'{path} is compressed per file; decompress it first.'
        raise BagFormatError(msg)
    listed = info.get('relative_file_paths') or []
    files = [path / PurePath(str(p)).name for p in listed] if isinstance(listed, list) else []
    missing = [f.name for f in files if not f.is_file()]
    if missing or not files:
        msg = f'{path} lacks the bag file(s) its metadata.yaml lists: {", ".join(missing) or "none listed"}.'
        raise BagFormatError(msg)
    return files, info


def custom_data_metadata(info: dict[str, Any] | None) -> dict[str, str]:
    """The ``hydro_sync`` record kept in ``custom_data`` of a parsed ``metadata.yaml`` (``{}`` if none)."""
    custom = (info or {}).get('custom_data')
    text = custom.get(METADATA_NAME) if isinstance(custom, dict) else None
    if not isinstance(text, str):
        return {}
    try:
        parsed = json.loads(text)
    except (ValueError, RecursionError):  # RecursionError: nested deeper than the decoder allows
        return {}
    if isinstance(parsed, dict) and all(isinstance(k, str) and isinstance(v, str) for k, v in parsed.items()):
        return parsed
    return {}


# --------------------------------------------------------------------------- read_run


def contract_type(topic: str) -> str | None:
    """Message type the contract gives a step topic (``/leader/reference``, ``/arm_<i>/<leaf>``, under
    any namespace), the topics the fast decoders read; ``None`` for any other topic."""
    parts = split_topic(topic)
    base = parts[1] if parts is not None else ''
    if base == TOPIC_REFERENCE:
        return MSG_JOINT_TRAJECTORY
    parsed = parse_arm_topic(base)
    if parsed is not None and parsed[1] in FOLLOWER_LEAVES:
        return FOLLOWER_LEAVES[parsed[1]][0]
    return None


def contract_topic_type(topic: str) -> str | None:
    """Message type the contract gives ``topic`` (the step topics and ``/viz/arms``, any namespace), else ``None``."""
    parts = split_topic(topic)
    if parts is not None and parts[1] == TOPIC_VIZ:
        return MSG_MARKER_ARRAY
    return contract_type(topic)


def _required_topics(channels: dict[str, str], path: Path, namespace: str) -> tuple[int, dict[str, str]]:
    """Follower count and ``{recorded name: type}`` of the step topics a run needs."""
    bases = {parts[1] for t in channels if (parts := split_topic(t)) is not None and parts[0] == namespace}
    arms = sorted({parsed[0] for t in bases if (parsed := parse_arm_topic(t))})
    n = arms[-1] + 1 if arms else 0
    required = {namespace + TOPIC_REFERENCE: MSG_JOINT_TRAJECTORY}
    for i in range(n):
        for leaf, (msgtype, _) in FOLLOWER_LEAVES.items():
            required[namespace + arm_topic(i, leaf)] = msgtype
    missing = [t for t in required if t not in channels and t.rsplit('/', 1)[-1] not in OPTIONAL_LEAVES]
    if not arms:
        missing.append(f'{namespace}/arm_1/...')
    if missing:
        msg = f'{path} lacks required topics: {", ".join(missing)}.'
        raise BagFormatError(msg)
    for topic, msgtype in required.items():
        if topic in channels and channels[topic] != msgtype:
            msg = f'{path} records {topic} as {channels[topic]}, expected {msgtype}.'
            raise BagFormatError(msg)
    return n, required


OPTIONAL_LEAVES = ('plant_state', 'plant_internals', 'controller_state', 'actuator_states')
"""Follower topics a bag may lack: a recording of real arms has no plant (its states are the measured
``joint_states``), a live recording without ``--live-streams`` no ``controller_state``, and a run whose
plant has no actuator states to measure (or a bag of contract 3 and earlier) no ``actuator_states``; read
as empty."""


class _ContractTopics:
    """Container test for the step topics of the contract (any follower number, any namespace)."""

    def __contains__(self, topic: object) -> bool:
        return isinstance(topic, str) and contract_type(topic) is not None


def _hydro_metadata(scans: list[McapScan], info: dict[str, Any] | None) -> dict[str, str]:
    # the last record wins: a recorder writes a provisional one at start and the final one at close
    records = [data for scan in scans for name, data in scan.metadata if name == METADATA_NAME]
    if records:
        return dict(records[-1])
    return custom_data_metadata(info)


def _sorted(stamps: NDArray[np.int64]) -> Callable[[NDArray[Any]], NDArray[Any]]:
    """Row selection putting messages in stamp order (stable; identity when already sorted)."""
    if stamps.size > 1 and np.any(stamps[1:] < stamps[:-1]):
        order = np.argsort(stamps, kind='stable')
        return lambda a: a[order]
    return lambda a: a


def _joint_state_series(topic: str, log_times: list[int], data: list[bytes]) -> JointStateSeries:
    b = decode_joint_state_batch(data, what=topic)
    take = _sorted(b.stamps_ns)
    return JointStateSeries(topic, take(b.stamps_ns), take(np.array(log_times, dtype=np.int64)), b.names,
                            take(b.position), take(b.velocity), take(b.effort))


def _trajectory_series(topic: str, log_times: list[int], data: list[bytes]) -> TrajectorySeries:
    b = decode_joint_trajectory_batch(data, what=topic)
    take = _sorted(b.stamps_ns)
    return TrajectorySeries(topic, take(b.stamps_ns), take(np.array(log_times, dtype=np.int64)), b.joint_names,
                            take(b.positions), take(b.velocities), take(b.accelerations), take(b.effort),
                            take(b.time_from_start_ns))


def _channel_types(scans: list[McapScan], path: Path) -> dict[str, str]:
    types: dict[str, str] = {}
    for scan in scans:
        for channel in scan.channels.values():
            schema = scan.schemas.get(channel.schema_id)
            msgtype = schema.name if schema is not None else ''
            if channel.message_encoding != 'cdr':
                msgtype = f'{msgtype} ({channel.message_encoding} encoded)'
            if types.setdefault(channel.topic, msgtype) != msgtype:
                msg = f'{path} records {channel.topic} with two types, {types[channel.topic]} and {msgtype}.'
                raise BagFormatError(msg)
    return types


def read_run(path: Path | str, *, allow_truncated: bool = False) -> RunData:
    """Read the contract topics of a bag into arrays, in one pass over its file(s).

    Args:
        path: bag directory or ``.mcap`` file.
        allow_truncated: read a file that ends before its footer (a killed recording) as far
            as its last complete chunk instead of refusing it.

    Returns:
        Stamps, names and value matrices of ``/leader/reference`` and of every follower's six
        topics (followers are found from the ``/arm_<i>/`` topics present), and the
        ``hydro_sync`` metadata (the MCAP record, else ``custom_data`` of ``metadata.yaml``).
        Names travel in messages, so a topic without messages has no names and width 0.

    Raises:
        BagFormatError: the path is missing or not an MCAP bag; a required topic is missing or
            has another type or encoding; a message cannot be decoded or a topic changes shape;
            the contract topics sit under several namespaces.
    """
    path = Path(path)
    files, info = bag_files(path)
    scans = [scan_mcap(file, topics=_ContractTopics(), allow_truncated=allow_truncated) for file in files]
    types = _channel_types(scans, path)
    try:
        namespace = bag_namespace(types)
    except ValueError as exc:
        raise BagFormatError(f'{path} {exc}.') from None
    n, required = _required_topics(types, path, namespace)

    raw: dict[str, tuple[list[int], list[bytes]]] = {t: ([], []) for t in required}
    for scan in scans:
        for cid, msgs in scan.messages.items():
            channel = scan.channels.get(cid)
            if channel is not None and channel.topic in raw:
                logs, data = raw[channel.topic]
                logs.extend(msgs.log_times)
                data.extend(msgs.data)

    def js(topic: str) -> JointStateSeries:
        return _joint_state_series(namespace + topic, *raw.pop(namespace + topic))

    def traj(topic: str) -> TrajectorySeries:
        return _trajectory_series(namespace + topic, *raw.pop(namespace + topic))

    reference = traj(TOPIC_REFERENCE)
    followers = tuple(
        FollowerData(
            index=i,
            joint_states=js(arm_topic(i, 'joint_states')),
            shared_state=traj(arm_topic(i, 'shared_state')),
            command=js(arm_topic(i, 'command')),
            controller_state=js(arm_topic(i, 'controller_state')),
            plant_state=js(arm_topic(i, 'plant_state')),
            plant_internals=js(arm_topic(i, 'plant_internals')),
            actuator_states=js(arm_topic(i, 'actuator_states')),
        )
        for i in range(n)
    )
    return RunData(
        path=path,
        reference=reference,
        followers=followers,
        metadata=_hydro_metadata(scans, info),
        other_topics={t: m for t, m in types.items() if t not in required},
        complete=all(s.complete for s in scans),
        namespace=namespace,
    )
