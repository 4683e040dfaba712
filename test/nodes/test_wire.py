"""The fixed-layout CDR messages of the nodes are byte for byte those of the bag encoders."""
from __future__ import annotations

import numpy as np
import pytest

from hydro_sync_nodes.bag.cdr import decode_joint_state, encode_joint_state, encode_joint_trajectory
from hydro_sync_nodes.nodes.wire import clock_bytes, joint_state_wire, stamp_ns, trajectory_wire

SHAPES = [
    (['arm_1/cylinder'], 1, 1, 0),
    (['arm_2/cylinder', 'arm_2/p1/cylinder', 'arm_2/p2/cylinder'], 3, 3, 0),
    (['arm_1/valve'], 0, 0, 1),
    (['s', 'K1_hat', 'e_p/cylinder'], 3, 0, 0),
    ([], 0, 0, 0),
    (['a', 'bb', 'ccc'], 3, 2, 1),
]


@pytest.mark.parametrize('names, n_pos, n_vel, n_eff', SHAPES)
def test_joint_state_wire_equals_the_bag_encoder(names, n_pos, n_vel, n_eff):
    rng = np.random.default_rng(len(names))
    w = joint_state_wire(names, n_pos, n_vel, n_eff)
    values = {k: rng.standard_normal(v.size) for k, v in w.fields.items()}
    if n_vel:
        values['velocity'][-1] = np.nan
    for k, v in values.items():
        w.fields[k][:] = v
    stamp = 12 * 10**9 + 345_678_901
    w.set_stamp(stamp)
    data = w.pack()
    assert data == encode_joint_state(stamp, names, values['position'], values['velocity'], values['effort'])
    assert w.matches(data) and stamp_ns(data) == stamp
    for k, v in values.items():
        assert np.array_equal(w.read(data, k), v, equal_nan=True)
    msg = decode_joint_state(data)
    assert msg.names == tuple(names) and msg.stamp_ns == stamp


@pytest.mark.parametrize('names, n_pos, n_vel, n_acc', [(s[0], s[1], s[1], s[1]) for s in SHAPES])
def test_trajectory_wire_equals_the_bag_encoder(names, n_pos, n_vel, n_acc):
    rng = np.random.default_rng(7)
    w = trajectory_wire(names, n_pos, n_vel, n_acc)
    values = {k: rng.standard_normal(v.size) for k, v in w.fields.items()}
    for k, v in values.items():
        w.fields[k][:] = v
    w.set_stamp(999)
    data = w.pack()
    assert data == encode_joint_trajectory(999, names, values['positions'], values['velocities'],
                                           values['accelerations'])
    assert w.matches(data)


def test_a_message_of_another_shape_does_not_match():
    w = joint_state_wire(['arm_1/cylinder'], 1, 1, 0)
    assert not w.matches(encode_joint_state(0, ['arm_2/cylinder'], [1.0], [2.0]))
    assert not w.matches(encode_joint_state(0, ['arm_1/cylinder'], [1.0, 2.0], [2.0]))
    assert not w.matches(encode_joint_state(0, ['arm_1/cylinder'], [1.0], [2.0])[:-1])


def test_clock_bytes_carry_the_stamp():
    data = clock_bytes(3 * 10**9 + 7)
    assert len(data) == 12 and data[:4] == b'\x00\x01\x00\x00' and stamp_ns(data) == 3 * 10**9 + 7


def test_rclpy_deserializes_what_the_nodes_publish():
    """Typed subscribers (a C++ or rclpy node, ros2 topic echo) read the same values."""
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    w = joint_state_wire(['arm_1/cylinder', 'arm_1/p1/cylinder'], 2, 2, 0)
    w.fields['position'][:] = [0.1, 2.5e6]
    w.fields['velocity'][:] = [-0.3, np.nan]
    w.set_stamp(1_500_000_000)
    msg = deserialize_message(w.pack(), JointState)
    assert list(msg.name) == ['arm_1/cylinder', 'arm_1/p1/cylinder']
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 500_000_000)
    assert np.array_equal(np.array(msg.position), [0.1, 2.5e6])
    assert np.array_equal(np.array(msg.velocity), [-0.3, np.nan], equal_nan=True) and len(msg.effort) == 0
    t = trajectory_wire(['leader/cylinder'], 1, 1, 1)
    t.fields['accelerations'][:] = [np.nan]
    t.set_stamp(42)
    traj = deserialize_message(t.pack(), JointTrajectory)
    assert len(traj.points) == 1 and np.isnan(traj.points[0].accelerations[0])
    assert traj.points[0].time_from_start.sec == 0 and traj.header.stamp.nanosec == 42
    clock = deserialize_message(clock_bytes(7 * 10**9 + 5), Clock)
    assert (clock.clock.sec, clock.clock.nanosec) == (7, 5)

