"""The fast CDR codecs give the bytes and values of rosbags' generic serializer."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.bag import (
    BagFormatError,
    decode_joint_state,
    decode_joint_state_batch,
    decode_joint_trajectory,
    decode_joint_trajectory_batch,
    encode_joint_state,
    encode_joint_state_batch,
    encode_joint_trajectory,
    encode_joint_trajectory_batch,
)

JS = 'sensor_msgs/msg/JointState'
JT = 'trajectory_msgs/msg/JointTrajectory'
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

ascii_names = st.text(alphabet=st.characters(min_codepoint=0x20, max_codepoint=0x7E), max_size=13)
name_lists = st.lists(ascii_names, max_size=6)
# Any float64 bit pattern, so NaN payloads, signed zeros and infinities all occur.
float64s = st.integers(min_value=0, max_value=2**64 - 1).map(
    lambda bits: float(np.array([bits], dtype=np.uint64).view(np.float64)[0]))
float_lists = st.lists(st.one_of(float64s, st.floats(allow_nan=True)), max_size=7)
stamps = st.integers(min_value=-(2**31) * 10**9, max_value=(2**31 - 1) * 10**9 + 999_999_999)


def f64(values) -> np.ndarray:
    return np.array(values, dtype=np.float64).reshape(-1)


def same(a, b) -> bool:
    """Equal bit for bit (NaN payloads included)."""
    return np.asarray(a, dtype=np.float64).tobytes() == np.asarray(b, dtype=np.float64).tobytes()


def ros_time(ts, stamp_ns: int):
    sec, nanosec = divmod(stamp_ns, 10**9)
    return ts.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)


def joint_state(ts, stamp_ns, frame_id, names, pos, vel, eff):
    header = ts.types['std_msgs/msg/Header'](stamp=ros_time(ts, stamp_ns), frame_id=frame_id)
    return ts.types[JS](header=header, name=list(names), position=f64(pos), velocity=f64(vel), effort=f64(eff))


def trajectory(ts, stamp_ns, frame_id, names, points):
    header = ts.types['std_msgs/msg/Header'](stamp=ros_time(ts, stamp_ns), frame_id=frame_id)
    pts = [
        ts.types['trajectory_msgs/msg/JointTrajectoryPoint'](
            positions=f64(p), velocities=f64(v), accelerations=f64(a), effort=f64(e),
            time_from_start=ts.types['builtin_interfaces/msg/Duration'](*divmod(tfs, 10**9)))
        for p, v, a, e, tfs in points
    ]
    return ts.types[JT](header=header, joint_names=list(names), points=pts)


points = st.tuples(float_lists, float_lists, float_lists, float_lists,
                   st.integers(min_value=0, max_value=(2**31 - 1) * 10**9))


@SETTINGS
@given(stamp=stamps, frame_id=ascii_names, names=name_lists, pos=float_lists, vel=float_lists, eff=float_lists)
def test_joint_state_encoding_matches_serialize_cdr(typestore, stamp, frame_id, names, pos, vel, eff):
    expected = bytes(typestore.serialize_cdr(joint_state(typestore, stamp, frame_id, names, pos, vel, eff), JS))
    assert encode_joint_state(stamp, names, pos, vel, eff, frame_id=frame_id) == expected


@SETTINGS
@given(stamp=stamps, frame_id=ascii_names, names=name_lists, pos=float_lists, vel=float_lists, eff=float_lists,
       little_endian=st.booleans())
def test_joint_state_decoding_matches_deserialize_cdr(typestore, stamp, frame_id, names, pos, vel, eff, little_endian):
    raw = typestore.serialize_cdr(joint_state(typestore, stamp, frame_id, names, pos, vel, eff), JS,
                                  little_endian=little_endian)
    ref = typestore.deserialize_cdr(raw, JS)
    got = decode_joint_state(bytes(raw))
    assert got.stamp_ns == ref.header.stamp.sec * 10**9 + ref.header.stamp.nanosec == stamp
    assert got.frame_id == ref.header.frame_id
    assert list(got.names) == ref.name
    for mine, theirs in ((got.position, ref.position), (got.velocity, ref.velocity), (got.effort, ref.effort)):
        assert same(mine, theirs)


@SETTINGS
@given(stamp=stamps, frame_id=ascii_names, names=name_lists, point=points)
def test_trajectory_encoding_matches_serialize_cdr(typestore, stamp, frame_id, names, point):
    expected = bytes(typestore.serialize_cdr(trajectory(typestore, stamp, frame_id, names, [point]), JT))
    pos, vel, acc, eff, tfs = point
    got = encode_joint_trajectory(stamp, names, pos, vel, acc, eff, time_from_start_ns=tfs, frame_id=frame_id)
    assert got == expected


@SETTINGS
@given(stamp=stamps, frame_id=ascii_names, names=name_lists, pts=st.lists(points, max_size=3),
       little_endian=st.booleans())
def test_trajectory_decoding_matches_deserialize_cdr(typestore, stamp, frame_id, names, pts, little_endian):
    raw = typestore.serialize_cdr(trajectory(typestore, stamp, frame_id, names, pts), JT, little_endian=little_endian)
    ref = typestore.deserialize_cdr(raw, JT)
    got = decode_joint_trajectory(bytes(raw))
    assert got.stamp_ns == stamp
    assert got.frame_id == ref.header.frame_id
    assert list(got.joint_names) == ref.joint_names
    assert len(got.points) == len(ref.points)
    for mine, theirs in zip(got.points, ref.points, strict=True):
        assert same(mine.positions, theirs.positions)
        assert same(mine.velocities, theirs.velocities)
        assert same(mine.accelerations, theirs.accelerations)
        assert same(mine.effort, theirs.effort)
        assert mine.time_from_start_ns == theirs.time_from_start.sec * 10**9 + theirs.time_from_start.nanosec


@st.composite
def batches(draw):
    rows = draw(st.integers(min_value=1, max_value=6))
    widths = draw(st.lists(st.integers(min_value=0, max_value=5), min_size=4, max_size=4))
    values = [
        np.array(draw(st.lists(float64s, min_size=rows * w, max_size=rows * w)), dtype=np.float64).reshape(rows, w)
        for w in widths
    ]
    times = draw(st.lists(st.integers(min_value=0, max_value=(2**31 - 1) * 10**9), min_size=rows, max_size=rows))
    return draw(name_lists), np.array(times, dtype=np.int64), values


@SETTINGS
@given(data=batches(), frame_id=ascii_names)
def test_joint_state_batch_rows_equal_single_messages(data, frame_id):
    names, times, (pos, vel, eff, _) = data
    batch = encode_joint_state_batch(times, names, pos, vel, eff, frame_id=frame_id)
    assert len(batch) == len(times)
    for k, stamp in enumerate(times.tolist()):
        assert bytes(batch[k]) == encode_joint_state(stamp, names, pos[k], vel[k], eff[k], frame_id=frame_id)
    back = decode_joint_state_batch(list(batch))
    assert back.names == tuple(names)
    assert back.frame_id == frame_id
    assert np.array_equal(back.stamps_ns, times)
    assert same(back.position, pos) and same(back.velocity, vel) and same(back.effort, eff)


@SETTINGS
@given(data=batches())
def test_trajectory_batch_rows_equal_single_messages(data):
    names, times, (pos, vel, acc, eff) = data
    tfs = times[::-1].copy()
    batch = encode_joint_trajectory_batch(times, names, pos, vel, acc, eff, time_from_start_ns=tfs)
    for k, stamp in enumerate(times.tolist()):
        single = encode_joint_trajectory(stamp, names, pos[k], vel[k], acc[k], eff[k], time_from_start_ns=int(tfs[k]))
        assert bytes(batch[k]) == single
    back = decode_joint_trajectory_batch(list(batch))
    assert back.joint_names == tuple(names)
    assert np.array_equal(back.stamps_ns, times) and np.array_equal(back.time_from_start_ns, tfs)
    for mine, theirs in zip((back.positions, back.velocities, back.accelerations, back.effort), (pos, vel, acc, eff),
                            strict=True):
        assert same(mine, theirs)


def test_batch_decoder_falls_back_for_big_endian_messages(typestore):
    msgs = [bytes(typestore.serialize_cdr(joint_state(typestore, k, '', ['a/b'], [k, 1.5], [], [2.0]), JS,
                                          little_endian=False)) for k in range(4)]
    back = decode_joint_state_batch(msgs)
    assert back.stamps_ns.tolist() == [0, 1, 2, 3]
    assert back.position.tolist() == [[0, 1.5], [1, 1.5], [2, 1.5], [3, 1.5]]
    assert back.effort.tolist() == [[2.0]] * 4
    assert back.velocity.shape == (4, 0)


def test_batch_decoder_refuses_messages_that_change_shape():
    msgs = [encode_joint_state(0, ['a'], [1.0]), encode_joint_state(1, ['b'], [1.0])]
    with pytest.raises(BagFormatError, match='/x change their frame id, names or array lengths at message 1'):
        decode_joint_state_batch(msgs, what='/x')
    msgs = [encode_joint_state(0, ['a'], [1.0]), encode_joint_state(1, ['a'], [1.0, 2.0])]
    with pytest.raises(BagFormatError, match='at message 1'):
        decode_joint_state_batch(msgs)


def test_trajectory_batch_refuses_other_than_one_point(typestore):
    raw = bytes(typestore.serialize_cdr(trajectory(typestore, 0, '', ['j'], []), JT))
    with pytest.raises(BagFormatError, match='exactly one trajectory point, message 0 holds 0'):
        decode_joint_trajectory_batch([raw], what='/leader/reference')


def test_decoders_refuse_truncated_or_foreign_data():
    raw = encode_joint_state(5, ['arm_1/boom'], [1.0, 2.0], [3.0], [])
    for cut in (len(raw) - 1, 20, 9):
        with pytest.raises(BagFormatError, match=r'truncated|past the end'):
            decode_joint_state(raw[:cut])
    with pytest.raises(BagFormatError, match='not plain CDR'):
        decode_joint_state(b'\x00\x03\x00\x00' + raw[4:])


def test_encoders_refuse_stamps_outside_ros_time():
    with pytest.raises(BagFormatError, match='int32 seconds'):
        encode_joint_state(2**31 * 10**9, ['a'])
    with pytest.raises(BagFormatError, match='int32 seconds'):
        encode_joint_state_batch(np.array([0, 2**31 * 10**9]), ['a'])


def test_batch_encoder_checks_shapes():
    with pytest.raises(BagFormatError, match=r'position has shape \(2,\), expected \(3, width\)'):
        encode_joint_state_batch(np.arange(3), ['a'], position=np.zeros(2))
