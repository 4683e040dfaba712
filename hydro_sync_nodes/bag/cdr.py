"""Fast CDR encoders and decoders for the two message types of the topic contract.

``sensor_msgs/msg/JointState`` and ``trajectory_msgs/msg/JointTrajectory`` (with one point) are
encoded straight from numpy arrays, without building message objects. The bytes are identical to
``typestore.serialize_cdr(msg, msgtype)`` of rosbags (little-endian plain CDR as ROS 2 uses it:
the 4-byte encapsulation header ``00 01 00 00`` followed by the body, every primitive aligned to
its size counted from the start of the body, and no alignment before an empty ``float64[]``).
Decoding gives the same values as ``typestore.deserialize_cdr``; both byte orders are read.

Each message shape (frame id, names and array lengths) is compiled once into a :class:`Plan`
(:func:`joint_state_plan`, :func:`trajectory_plan`; the nodes' wire messages use the same plans):
constant byte runs (encapsulation header, strings, counts, padding) alternating with variable
slots (the stamp, each ``float64`` array, ``time_from_start``). The batch functions fill a
``(K, size)`` byte matrix column-wise from ``(K, n)`` value arrays, so encoding a whole run costs
a few numpy copies; the batch decoders check the constant runs of every row and cut the value
columns back out.

Stamps are int nanoseconds: a stamp is split as ``sec, nanosec = divmod(stamp_ns, 10**9)``
(``sec`` must fit int32), and ``time_from_start`` the same way.
"""
from __future__ import annotations

import struct
from functools import lru_cache
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .errors import BagFormatError

if TYPE_CHECKING:
    from collections.abc import Iterator, Sequence

    from numpy.typing import ArrayLike, NDArray

__all__ = [
    'EncodedBatch',
    'JointStateBatch',
    'JointStateMsg',
    'JointTrajectoryBatch',
    'JointTrajectoryMsg',
    'Plan',
    'TrajectoryPoint',
    'decode_joint_state',
    'decode_joint_state_batch',
    'decode_joint_trajectory',
    'decode_joint_trajectory_batch',
    'encode_joint_state',
    'encode_joint_state_batch',
    'encode_joint_trajectory',
    'encode_joint_trajectory_batch',
    'joint_state_plan',
    'trajectory_plan',
]

_ENCAP_LE = b'\x00\x01\x00\x00'
_NS_PER_S = 1_000_000_000
_INT32_MIN = -(2**31)
_INT32_MAX = 2**31 - 1

_U32 = {'<': struct.Struct('<I'), '>': struct.Struct('>I')}
_TIME = {'<': struct.Struct('<iI'), '>': struct.Struct('>iI')}
_F64 = {'<': np.dtype('<f8'), '>': np.dtype('>f8')}
_TIME_DTYPE = np.dtype([('sec', '<i4'), ('nanosec', '<u4')])
_EMPTY = np.empty(0, dtype=np.float64)


# --------------------------------------------------------------------------- message tuples


class TrajectoryPoint(NamedTuple):
    """One ``trajectory_msgs/msg/JointTrajectoryPoint``; arrays are float64 (read-only views)."""

    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]
    effort: NDArray[np.float64]
    time_from_start_ns: int


class JointStateMsg(NamedTuple):
    """One decoded ``sensor_msgs/msg/JointState``; arrays are float64 (read-only views)."""

    stamp_ns: int
    frame_id: str
    names: tuple[str, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]


class JointTrajectoryMsg(NamedTuple):
    """One decoded ``trajectory_msgs/msg/JointTrajectory`` (any number of points)."""

    stamp_ns: int
    frame_id: str
    joint_names: tuple[str, ...]
    points: tuple[TrajectoryPoint, ...]


class JointStateBatch(NamedTuple):
    """K ``JointState`` messages of one shape: stamps (K,) int64 [ns], arrays (K, width) float64."""

    stamps_ns: NDArray[np.int64]
    frame_id: str
    names: tuple[str, ...]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]


class JointTrajectoryBatch(NamedTuple):
    """K one-point ``JointTrajectory`` messages of one shape, point fields as (K, width) float64."""

    stamps_ns: NDArray[np.int64]
    frame_id: str
    joint_names: tuple[str, ...]
    positions: NDArray[np.float64]
    velocities: NDArray[np.float64]
    accelerations: NDArray[np.float64]
    effort: NDArray[np.float64]
    time_from_start_ns: NDArray[np.int64]


class EncodedBatch:
    """K serialized messages of equal size held in one buffer; ``batch[k]`` is a memoryview.

    Attributes:
        data: the K messages back to back (``K * size`` bytes).
        size: bytes per message.
    """

    __slots__ = ('_view', 'data', 'size')

    def __init__(self, data: bytes, size: int) -> None:
        self.data = data
        self.size = size
        self._view = memoryview(data)

    def __len__(self) -> int:
        return len(self.data) // self.size if self.size else 0

    def __getitem__(self, k: int) -> memoryview:
        if not 0 <= k < len(self):
            raise IndexError(k)
        start = k * self.size
        return self._view[start:start + self.size]

    def __iter__(self) -> Iterator[memoryview]:
        view, size = self._view, self.size
        return (view[i:i + size] for i in range(0, len(self.data), size))


# --------------------------------------------------------------------------- layout plans


class Plan:
    """Layout of one message shape: ``consts[0] slot[0] consts[1] ... slot[n-1] consts[n]``.

    Attributes:
        consts: constant byte runs (little-endian), ``len(slots) + 1`` of them.
        slots: ``(kind, count)`` per variable slot; kind ``'t'`` is an int32/uint32 time pair
            (count 1), ``'d'`` a run of ``count`` float64.
        const_offsets, slot_offsets: byte offset of each run / slot in the message.
        size: message size in bytes, header included.
    """

    __slots__ = ('const_offsets', 'consts', 'size', 'slot_offsets', 'slots')

    def __init__(self, consts: list[bytes], slots: list[tuple[str, int]]) -> None:
        self.consts = tuple(consts)
        self.slots = tuple(slots)
        const_offsets: list[int] = []
        slot_offsets: list[int] = []
        pos = 0
        for i, const in enumerate(consts):
            const_offsets.append(pos)
            pos += len(const)
            if i < len(slots):
                slot_offsets.append(pos)
                pos += 8 * slots[i][1]
        self.const_offsets = tuple(const_offsets)
        self.slot_offsets = tuple(slot_offsets)
        self.size = pos

    def template(self) -> bytearray:
        """A message of this shape with every slot zero (``size`` bytes)."""
        out = bytearray(self.consts[0])
        for (_, count), const in zip(self.slots, self.consts[1:], strict=True):
            out += bytes(8 * count)
            out += const
        return out


class _PlanBuilder:
    """Lays out a little-endian CDR message, tracking alignment from the start of the body."""

    def __init__(self) -> None:
        self._consts: list[bytes] = []
        self._slots: list[tuple[str, int]] = []
        self._run = bytearray(_ENCAP_LE)
        self._pos = 0  # offset in the body (after the encapsulation header)

    def _align(self, size: int) -> None:
        pad = -self._pos % size
        if pad:
            self._run += bytes(pad)
            self._pos += pad

    def _slot(self, kind: str, count: int) -> None:
        self._consts.append(bytes(self._run))
        self._run = bytearray()
        self._slots.append((kind, count))
        self._pos += 8 * count

    def u32(self, value: int) -> None:
        self._align(4)
        self._run += _U32['<'].pack(value)
        self._pos += 4

    def string(self, value: str) -> None:
        raw = value.encode()
        self.u32(len(raw) + 1)
        self._run += raw + b'\x00'
        self._pos += len(raw) + 1

    def strings(self, values: Sequence[str]) -> None:
        self.u32(len(values))
        for value in values:
            self.string(value)

    def time(self) -> None:
        self._align(4)
        self._slot('t', 1)

    def float64s(self, count: int) -> None:
        self.u32(count)
        if count:
            self._align(8)
        self._slot('d', count)

    def build(self) -> Plan:
        return Plan([*self._consts, bytes(self._run)], self._slots)


@lru_cache(maxsize=512)
def joint_state_plan(frame_id: str, names: tuple[str, ...], n_pos: int, n_vel: int, n_eff: int) -> Plan:
    """``sensor_msgs/msg/JointState``: slots stamp, ``position``, ``velocity``, ``effort``."""
    b = _PlanBuilder()
    b.time()
    b.string(frame_id)
    b.strings(names)
    b.float64s(n_pos)
    b.float64s(n_vel)
    b.float64s(n_eff)
    return b.build()


@lru_cache(maxsize=512)
def trajectory_plan(frame_id: str, names: tuple[str, ...], widths: tuple[int, int, int, int]) -> Plan:
    """One-point ``JointTrajectory``: slots stamp, the point's four arrays (``widths``), ``time_from_start``."""
    b = _PlanBuilder()
    b.time()
    b.string(frame_id)
    b.strings(names)
    b.u32(1)  # one point
    for width in widths:
        b.float64s(width)
    b.time()  # time_from_start
    return b.build()


# --------------------------------------------------------------------------- shared pieces


def _split_ns(stamp_ns: int) -> tuple[int, int]:
    sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
    if not _INT32_MIN <= sec <= _INT32_MAX:
        msg = f'time {stamp_ns} ns does not fit a ROS time (int32 seconds).'
        raise BagFormatError(msg)
    return sec, nanosec


def _f64(values: ArrayLike) -> NDArray[np.float64]:
    arr = np.ascontiguousarray(values, dtype='<f8')
    if arr.ndim != 1:
        msg = f'expected a 1-D array of float64, got shape {arr.shape}.'
        raise BagFormatError(msg)
    return arr


def _time_bytes(stamps_ns: NDArray[np.int64]) -> NDArray[np.uint8]:
    sec, nanosec = np.divmod(stamps_ns, _NS_PER_S)
    if sec.size and (sec.min() < _INT32_MIN or sec.max() > _INT32_MAX):
        msg = 'a time does not fit a ROS time (int32 seconds).'
        raise BagFormatError(msg)
    out = np.empty(stamps_ns.shape[0], dtype=_TIME_DTYPE)
    out['sec'] = sec
    out['nanosec'] = nanosec
    return out.view(np.uint8).reshape(-1, 8)


def _fill(plan: Plan, n_rows: int, slot_bytes: Sequence[NDArray[np.uint8]]) -> EncodedBatch:
    out = np.empty((n_rows, plan.size), dtype=np.uint8)
    for const, off in zip(plan.consts, plan.const_offsets, strict=True):
        if const:
            out[:, off:off + len(const)] = np.frombuffer(const, dtype=np.uint8)
    for cols, off in zip(slot_bytes, plan.slot_offsets, strict=True):
        if cols.shape[1]:
            out[:, off:off + cols.shape[1]] = cols
    return EncodedBatch(out.tobytes(), plan.size)


def _matrix(values: ArrayLike | None, n_rows: int, what: str) -> NDArray[np.float64]:
    if values is None:
        return np.empty((n_rows, 0), dtype='<f8')
    arr = np.ascontiguousarray(values, dtype='<f8')
    if arr.ndim != 2 or arr.shape[0] != n_rows:
        msg = f'{what} has shape {arr.shape}, expected ({n_rows}, width).'
        raise BagFormatError(msg)
    return arr


def _stamps(stamps_ns: ArrayLike) -> NDArray[np.int64]:
    arr = np.asarray(stamps_ns)
    if arr.ndim != 1 or (arr.size and arr.dtype.kind not in 'iu'):
        msg = f'stamps must be a 1-D integer array of nanoseconds, got {arr.dtype} {arr.shape}.'
        raise BagFormatError(msg)
    return arr.astype(np.int64, copy=False)


# --------------------------------------------------------------------------- encoders


def encode_joint_state(
    stamp_ns: int,
    names: Sequence[str],
    position: ArrayLike = (),
    velocity: ArrayLike = (),
    effort: ArrayLike = (),
    *,
    frame_id: str = '',
) -> bytes:
    """Serialize one ``sensor_msgs/msg/JointState``.

    Args:
        stamp_ns: ``header.stamp`` [ns].
        names: ``name`` entries (ASCII or UTF-8 strings).
        position, velocity, effort: 1-D float arrays, each of any length (empty allowed).
        frame_id: ``header.frame_id``.

    Returns:
        CDR bytes identical to ``typestore.serialize_cdr`` of the same message.
    """
    sec, nanosec = _split_ns(stamp_ns)
    pos, vel, eff = _f64(position), _f64(velocity), _f64(effort)
    plan = joint_state_plan(frame_id, tuple(names), pos.size, vel.size, eff.size)
    c = plan.consts
    return b''.join((
        c[0], _TIME['<'].pack(sec, nanosec), c[1], pos.tobytes(), c[2], vel.tobytes(), c[3],
        eff.tobytes(), c[4],
    ))


def encode_joint_trajectory(
    stamp_ns: int,
    joint_names: Sequence[str],
    positions: ArrayLike = (),
    velocities: ArrayLike = (),
    accelerations: ArrayLike = (),
    effort: ArrayLike = (),
    *,
    time_from_start_ns: int = 0,
    frame_id: str = '',
) -> bytes:
    """Serialize one ``trajectory_msgs/msg/JointTrajectory`` holding exactly one point.

    Args:
        stamp_ns: ``header.stamp`` [ns].
        joint_names: ``joint_names`` entries.
        positions, velocities, accelerations, effort: 1-D float arrays of the point.
        time_from_start_ns: the point's ``time_from_start`` [ns].
        frame_id: ``header.frame_id``.

    Returns:
        CDR bytes identical to ``typestore.serialize_cdr`` of the same message.
    """
    sec, nanosec = _split_ns(stamp_ns)
    arrs = (_f64(positions), _f64(velocities), _f64(accelerations), _f64(effort))
    plan = trajectory_plan(frame_id, tuple(joint_names), (arrs[0].size, arrs[1].size, arrs[2].size, arrs[3].size))
    c = plan.consts
    return b''.join((
        c[0], _TIME['<'].pack(sec, nanosec), c[1], arrs[0].tobytes(), c[2], arrs[1].tobytes(),
        c[3], arrs[2].tobytes(), c[4], arrs[3].tobytes(), c[5],
        _TIME['<'].pack(*_split_ns(time_from_start_ns)), c[6],
    ))


def encode_joint_state_batch(
    stamps_ns: ArrayLike,
    names: Sequence[str],
    position: ArrayLike | None = None,
    velocity: ArrayLike | None = None,
    effort: ArrayLike | None = None,
    *,
    frame_id: str = '',
) -> EncodedBatch:
    """Serialize K ``JointState`` messages sharing names and array widths.

    Args:
        stamps_ns: (K,) integer ``header.stamp`` of each message [ns].
        names: ``name`` entries, the same in every message.
        position, velocity, effort: (K, width) float arrays; ``None`` means width 0.
        frame_id: ``header.frame_id``.

    Returns:
        The K messages; ``batch[k]`` equals ``encode_joint_state`` of row k.
    """
    stamps = _stamps(stamps_ns)
    n = stamps.shape[0]
    mats = [_matrix(v, n, w) for v, w in ((position, 'position'), (velocity, 'velocity'), (effort, 'effort'))]
    plan = joint_state_plan(frame_id, tuple(names), *(m.shape[1] for m in mats))
    slots = [_time_bytes(stamps), *(m.view(np.uint8) for m in mats)]
    return _fill(plan, n, slots)


def encode_joint_trajectory_batch(
    stamps_ns: ArrayLike,
    joint_names: Sequence[str],
    positions: ArrayLike | None = None,
    velocities: ArrayLike | None = None,
    accelerations: ArrayLike | None = None,
    effort: ArrayLike | None = None,
    *,
    time_from_start_ns: ArrayLike | None = None,
    frame_id: str = '',
) -> EncodedBatch:
    """Serialize K one-point ``JointTrajectory`` messages sharing joint names and widths.

    Args:
        stamps_ns: (K,) integer ``header.stamp`` [ns].
        joint_names: ``joint_names`` entries, the same in every message.
        positions, velocities, accelerations, effort: (K, width) float arrays of the point;
            ``None`` means width 0.
        time_from_start_ns: (K,) integers [ns]; ``None`` means 0 everywhere.
        frame_id: ``header.frame_id``.

    Returns:
        The K messages; ``batch[k]`` equals ``encode_joint_trajectory`` of row k.
    """
    stamps = _stamps(stamps_ns)
    n = stamps.shape[0]
    fields = ((positions, 'positions'), (velocities, 'velocities'), (accelerations, 'accelerations'),
              (effort, 'effort'))
    mats = [_matrix(v, n, w) for v, w in fields]
    tfs = np.zeros(n, dtype=np.int64) if time_from_start_ns is None else _stamps(time_from_start_ns)
    if tfs.shape[0] != n:
        msg = f'time_from_start_ns has {tfs.shape[0]} entries, expected {n}.'
        raise BagFormatError(msg)
    widths = (mats[0].shape[1], mats[1].shape[1], mats[2].shape[1], mats[3].shape[1])
    plan = trajectory_plan(frame_id, tuple(joint_names), widths)
    slots = [_time_bytes(stamps), *(m.view(np.uint8) for m in mats), _time_bytes(tfs)]
    return _fill(plan, n, slots)


# --------------------------------------------------------------------------- scalar decoders


class _Cursor:
    """Reads one CDR message of either byte order."""

    __slots__ = ('buf', 'e', 'pos', 'u32')

    def __init__(self, data: bytes | memoryview) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            msg = 'data is not plain CDR (unknown encapsulation header).'
            raise BagFormatError(msg)
        self.buf = data
        self.e = '<' if data[1] == 1 else '>'
        self.u32 = _U32[self.e]
        self.pos = 4

    def align(self, size: int) -> None:
        self.pos += -(self.pos - 4) % size

    def uint32(self) -> int:
        self.align(4)
        (value,) = self.u32.unpack_from(self.buf, self.pos)
        self.pos += 4
        return int(value)

    def time_ns(self) -> int:
        self.align(4)
        sec, nanosec = _TIME[self.e].unpack_from(self.buf, self.pos)
        self.pos += 8
        return int(sec) * _NS_PER_S + int(nanosec)

    def string(self) -> str:
        length = self.uint32()
        if length == 0 or self.pos + length > len(self.buf):
            msg = 'CDR string runs past the end of the message.'
            raise BagFormatError(msg)
        value = bytes(self.buf[self.pos:self.pos + length - 1]).decode()
        self.pos += length
        return value

    def strings(self) -> tuple[str, ...]:
        return tuple(self.string() for _ in range(self.uint32()))

    def float64s(self) -> NDArray[np.float64]:
        count = self.uint32()
        if not count:
            return _EMPTY
        self.align(8)
        end = self.pos + 8 * count
        if end > len(self.buf):
            msg = 'CDR float64 sequence runs past the end of the message.'
            raise BagFormatError(msg)
        arr = np.frombuffer(self.buf, dtype=_F64[self.e], count=count, offset=self.pos)
        self.pos = end
        return arr if self.e == '<' else arr.astype('<f8')


def decode_joint_state(data: bytes | memoryview) -> JointStateMsg:
    """Deserialize one ``sensor_msgs/msg/JointState`` (either byte order).

    Raises:
        BagFormatError: the data is not plain CDR or is truncated.
    """
    try:
        return _decode_joint_state(_Cursor(data))
    except struct.error:
        msg = 'CDR message is truncated.'
        raise BagFormatError(msg) from None


def _decode_joint_state(cur: _Cursor) -> JointStateMsg:
    stamp = cur.time_ns()
    frame_id = cur.string()
    names = cur.strings()
    return JointStateMsg(stamp, frame_id, names, cur.float64s(), cur.float64s(), cur.float64s())


def decode_joint_trajectory(data: bytes | memoryview) -> JointTrajectoryMsg:
    """Deserialize one ``trajectory_msgs/msg/JointTrajectory`` (any number of points).

    Raises:
        BagFormatError: the data is not plain CDR or is truncated.
    """
    try:
        return _decode_joint_trajectory(_Cursor(data))
    except struct.error:
        msg = 'CDR message is truncated.'
        raise BagFormatError(msg) from None


def _decode_joint_trajectory(cur: _Cursor) -> JointTrajectoryMsg:
    stamp = cur.time_ns()
    frame_id = cur.string()
    names = cur.strings()
    points = []
    for _ in range(cur.uint32()):
        pos, vel, acc, eff = cur.float64s(), cur.float64s(), cur.float64s(), cur.float64s()
        points.append(TrajectoryPoint(pos, vel, acc, eff, cur.time_ns()))
    return JointTrajectoryMsg(stamp, frame_id, names, tuple(points))


# --------------------------------------------------------------------------- batch decoders


def _rows(messages: Sequence[bytes | memoryview], plan: Plan) -> NDArray[np.uint8] | None:
    """Messages as a (K, size) byte matrix if every one matches ``plan``, else ``None``."""
    size = plan.size
    if any(len(m) != size for m in messages):
        return None
    rows = np.frombuffer(b''.join(messages), dtype=np.uint8).reshape(len(messages), size)
    for const, off in zip(plan.consts, plan.const_offsets, strict=True):
        if const and not (rows[:, off:off + len(const)] == np.frombuffer(const, dtype=np.uint8)).all():
            return None
    return rows


def _cut_floats(rows: NDArray[np.uint8], off: int, count: int) -> NDArray[np.float64]:
    if not count:
        return np.empty((rows.shape[0], 0), dtype=np.float64)
    return np.ascontiguousarray(rows[:, off:off + 8 * count]).view('<f8').astype(np.float64, copy=False)


def _cut_time(rows: NDArray[np.uint8], off: int) -> NDArray[np.int64]:
    pairs = np.ascontiguousarray(rows[:, off:off + 8]).view(_TIME_DTYPE)[:, 0]
    return pairs['sec'].astype(np.int64) * _NS_PER_S + pairs['nanosec'].astype(np.int64)


def _stack(arrays: list[NDArray[np.float64]], width: int) -> NDArray[np.float64]:
    if not arrays:
        return np.empty((0, width), dtype=np.float64)
    return np.array(arrays, dtype=np.float64).reshape(len(arrays), width)


def decode_joint_state_batch(messages: Sequence[bytes | memoryview], *, what: str = 'messages') -> JointStateBatch:
    """Deserialize K ``JointState`` messages that share names and array widths into matrices.

    The fast path checks every constant byte run of every message against the first one and
    cuts the value columns out of one (K, size) byte matrix; messages in another byte order or
    layout go through :func:`decode_joint_state` one by one.

    Args:
        messages: CDR bytes of each message, in order.
        what: name of the message source used in error messages (e.g. a topic).

    Raises:
        BagFormatError: a message cannot be decoded, or messages differ in frame id, names
            or array widths.
    """
    if not messages:
        empty = np.empty((0, 0), dtype=np.float64)
        return JointStateBatch(np.empty(0, dtype=np.int64), '', (), empty, empty.copy(), empty.copy())
    first = decode_joint_state(messages[0])
    widths = (first.position.size, first.velocity.size, first.effort.size)
    plan = joint_state_plan(first.frame_id, first.names, *widths)
    rows = _rows(messages, plan)
    if rows is not None:
        o = plan.slot_offsets
        return JointStateBatch(
            _cut_time(rows, o[0]), first.frame_id, first.names, _cut_floats(rows, o[1], widths[0]),
            _cut_floats(rows, o[2], widths[1]), _cut_floats(rows, o[3], widths[2]),
        )
    stamps, cols = [], ([], [], [])  # type: ignore[var-annotated]
    for k, data in enumerate(messages):
        msg = decode_joint_state(data)
        if (msg.frame_id, msg.names) != (first.frame_id, first.names) or (
            msg.position.size, msg.velocity.size, msg.effort.size) != widths:
            text = f'{what} change their frame id, names or array lengths at message {k}.'
            raise BagFormatError(text)
        stamps.append(msg.stamp_ns)
        for col, arr in zip(cols, (msg.position, msg.velocity, msg.effort), strict=True):
            col.append(arr)
    return JointStateBatch(
        np.array(stamps, dtype=np.int64), first.frame_id, first.names,
        *(_stack(col, w) for col, w in zip(cols, widths, strict=True)),
    )


def decode_joint_trajectory_batch(
    messages: Sequence[bytes | memoryview], *, what: str = 'messages',
) -> JointTrajectoryBatch:
    """Deserialize K one-point ``JointTrajectory`` messages of one shape into matrices.

    Args:
        messages: CDR bytes of each message, in order.
        what: name of the message source used in error messages (e.g. a topic).

    Raises:
        BagFormatError: a message cannot be decoded, does not hold exactly one point, or
            messages differ in frame id, joint names or array widths.
    """
    if not messages:
        empty = np.empty((0, 0), dtype=np.float64)
        return JointTrajectoryBatch(np.empty(0, dtype=np.int64), '', (), empty, empty.copy(),
                                    empty.copy(), empty.copy(), np.empty(0, dtype=np.int64))
    first = decode_joint_trajectory(messages[0])
    if len(first.points) != 1:
        text = f'{what} must hold exactly one trajectory point, message 0 holds {len(first.points)}.'
        raise BagFormatError(text)
    point = first.points[0]
    widths = (point.positions.size, point.velocities.size, point.accelerations.size, point.effort.size)
    plan = trajectory_plan(first.frame_id, first.joint_names, widths)
    rows = _rows(messages, plan)
    if rows is not None:
        o = plan.slot_offsets
        pos, vel, acc, eff = (_cut_floats(rows, o[i + 1], w) for i, w in enumerate(widths))
        return JointTrajectoryBatch(
            _cut_time(rows, o[0]), first.frame_id, first.joint_names, pos, vel, acc, eff, _cut_time(rows, o[5]))
    stamps, tfs, cols = [], [], ([], [], [], [])  # type: ignore[var-annotated]
    for k, data in enumerate(messages):
        msg = decode_joint_trajectory(data)
        if len(msg.points) != 1:
            text = f'{what} must hold exactly one trajectory point, message {k} holds {len(msg.points)}.'
            raise BagFormatError(text)
        p = msg.points[0]
        arrs = (p.positions, p.velocities, p.accelerations, p.effort)
        if (msg.frame_id, msg.joint_names) != (first.frame_id, first.joint_names) or tuple(
                a.size for a in arrs) != widths:
            text = f'{what} change their frame id, joint names or array lengths at message {k}.'
            raise BagFormatError(text)
        stamps.append(msg.stamp_ns)
        tfs.append(p.time_from_start_ns)
        for col, arr in zip(cols, arrs, strict=True):
            col.append(arr)
    pos, vel, acc, eff = (_stack(col, w) for col, w in zip(cols, widths, strict=True))
    return JointTrajectoryBatch(np.array(stamps, dtype=np.int64), first.frame_id, first.joint_names,
                                pos, vel, acc, eff, np.array(tfs, dtype=np.int64))
