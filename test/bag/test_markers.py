"""/viz/arms: marker geometry (engine/viz.py), its CDR bytes (bag/markers.py) and its place in offline bags."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.bag import read_run, write_run
from hydro_sync_nodes.bag.markers import encode_marker_array
from hydro_sync_nodes.bag.scan import scan_mcap
from hydro_sync_nodes.bag.verify import verify_bag
from hydro_sync_nodes.contract import MSG_MARKER_ARRAY, TOPIC_VIZ
from hydro_sync_nodes.engine.scenario import load_scenario
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.engine.viz import CUBE, CYLINDER, LINE_STRIP, SPHERE_LIST, arms_view, viz_every, viz_steps

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'


def _short(name: str, duration: float):
    from hydro_sync_nodes.engine.scenario import scenario_from_dict

    sc = load_scenario(SCENARIOS / name)
    return scenario_from_dict({**sc.resolved(), 'duration': duration}, f'{name} short', SCENARIOS)


def test_markers_come_about_30_times_a_second_of_sim_time():
    assert viz_every(1_000_000) == 33 and viz_every(100_000) == 333 and viz_every(5_000_000) == 7
    assert viz_every(50_000_000) == 1  # slower control than 30 Hz: every step
    assert list(viz_steps(100, 1_000_000)) == [0, 33, 66, 99]


@pytest.mark.filterwarnings('ignore::DeprecationWarning')  # lark, behind rclpy's type support
def test_the_encoder_writes_what_rosbags_and_rclpy_read(typestore):
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    for joints, q in ((('cylinder',), [[0.3], [-1.0]]), (('swing', 'boom', 'stick'), [[0.1, 0.5, -0.6]]),
                      (('primary_swing', 'foot_swing'), [[-1.5, 0.05], [0.2, 0.3]])):
        data = encode_marker_array(1_234_000_000, arms_view(None, len(q), joints).markers(q))
        assert len(data) % 4 == 0  # padded as DDS carries it
        msg = typestore.deserialize_cdr(data, MSG_MARKER_ARRAY)
        typed = deserialize_message(data, MarkerArray)
        again = serialize_message(typed)  # Fast CDR's own bytes: the same layout (padding bytes are arbitrary)
        assert len(again) <= len(data) < len(again) + 4 and not any(data[len(again):])
        assert deserialize_message(again, MarkerArray) == typed
        assert len(bytes(typestore.serialize_cdr(msg, MSG_MARKER_ARRAY))) == len(again)
        first = msg.markers[0]
        assert (first.header.stamp.sec, first.header.stamp.nanosec, first.header.frame_id) == (1, 234_000_000, 'world')
        assert {m.ns for m in msg.markers} == {f'arm_{i + 1}' for i in range(len(q))}
    assert encode_marker_array(0, [])[4:8] == b'\x00\x00\x00\x00'


def test_the_rod_follows_the_stroke_and_the_arm_links_keep_their_lengths():
    view = arms_view(load_scenario(SCENARIOS / 's0_step_disturbances.yaml').resolved_yaml(), 3, ('cylinder',))
    low, high = view.markers([[-0.5]] * 3), view.markers([[0.7]] * 3)
    rod_low, rod_high = (next(m for m in ms if m.ns == 'arm_2' and m.id == 1) for ms in (low, high))
    assert rod_low.type == CYLINDER and rod_high.position[2] - rod_low.position[2] == pytest.approx(1.2)
    assert {m.position[1] for m in low if m.id == 0} == {-2.4000000000000004, 0.0, 2.4000000000000004}
    cube = next(m for m in high if m.id == 2)
    assert cube.type == CUBE and cube.position[2] > rod_high.position[2]
    assert all(math.isfinite(v) for m in view.markers([[float('nan')]] * 3) for v in m.position)  # diverged: drawn
    b0 = load_scenario(SCENARIOS / 'b0_arc_arm.yaml')
    arm = arms_view(b0.resolved_yaml(), 1, ('swing', 'boom', 'stick'))
    links = next(m for m in arm.markers([[0.4, 0.6, -0.9]]) if m.type == LINE_STRIP)
    points = np.array(links.points)
    from hydro_sync_nodes.core.plants import make_params

    lengths = make_params(b0.plant.kind, b0.plant.params).lengths
    assert np.linalg.norm(np.diff(points, axis=0), axis=1) == pytest.approx(list(lengths))
    assert math.atan2(points[-1][1], points[-1][0]) == pytest.approx(0.4)  # swung about z
    two = arms_view(None, 1, ('primary_swing', 'foot_swing')).markers([[math.pi / 2, -math.pi / 2]])
    tip = next(m for m in two if m.type == SPHERE_LIST).points[-1]
    assert tip == pytest.approx((0.8, 0.0, 1.0))  # up 1.0 m, then 0.8 m level


@pytest.mark.parametrize('name', ['s0_step_disturbances.yaml', 'a0_angle_stage.yaml', 'b0_arc_arm.yaml'])
def test_offline_bags_hold_the_markers_of_the_true_positions(tmp_path, name):
    sc = _short(name, 0.2 if name.startswith('b0') else 0.4)
    log = simulate(sc)
    write_run(log, tmp_path / 'bag', compression='lz4')
    scan = scan_mcap(next((tmp_path / 'bag').glob('*.mcap')))
    cid = next(c for c, ch in scan.channels.items() if ch.topic == TOPIC_VIZ)
    steps = list(viz_steps(sc.n_steps, sc.dt_ns))
    assert scan.messages[cid].log_times == [k * sc.dt_ns for k in steps]
    view = arms_view(sc.resolved_yaml(), sc.n_followers, log.followers[0].joint_names)
    for k, data in zip(steps, scan.messages[cid].data, strict=True):
        positions = [f.true_position[k].tolist() for f in log.followers]
        assert bytes(data) == encode_marker_array(k * sc.dt_ns, view.markers(positions))
    assert verify_bag(tmp_path / 'bag').ok


def test_a_bag_under_a_namespace_reads_and_verifies_like_any_other(tmp_path):
    sc = _short('s0_step_disturbances.yaml', 0.1)
    log = simulate(sc)
    write_run(log, tmp_path / 'plain')
    write_run(log, tmp_path / 'ns', namespace='cell_a')
    a, b = read_run(tmp_path / 'plain'), read_run(tmp_path / 'ns')
    assert (a.namespace, b.namespace) == ('', '/cell_a')
    assert b.followers[2].plant_state.topic == '/cell_a/arm_3/plant_state'
    assert b.other_topics == {'/cell_a/viz/arms': MSG_MARKER_ARRAY}
    assert np.array_equal(a.followers[2].plant_state.position, b.followers[2].plant_state.position)
    assert verify_bag(tmp_path / 'ns').ok
    from hydro_sync_nodes.bag.info import bag_report

    assert {t.name for t in bag_report(tmp_path / 'ns').topics} == {f'/cell_a{t.name}' for t in
                                                                    bag_report(tmp_path / 'plain').topics}
    from hydro_sync_nodes.bag import BagFormatError

    with pytest.raises(BagFormatError, match='not a valid ROS namespace'):
        write_run(log, tmp_path / 'bad', namespace='cell a')
