"""Bags as Foxglove reads them: @mcap/core with @mcap/support's zstd/lz4 handlers, @foxglove/rosmsg2-serialization.

Every message of every topic decodes from the schemas embedded in the bag, and the /viz/arms
markers carry the geometry of engine/viz.py; a picture of the decoded markers is drawn.
"""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from hydro_sync_nodes.bag import write_run
from hydro_sync_nodes.bag.info import bag_report
from hydro_sync_nodes.contract import TOPIC_VIZ
from hydro_sync_nodes.engine.scenario import load_scenario, scenario_from_dict
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.engine.viz import arms_view, viz_steps

REPO = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location('_foxglove_tools', Path(__file__).parent / 'foxglove' / 'tools.py')
foxglove = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(foxglove)


@pytest.fixture(scope='module')
def decoder():
    reason = foxglove.unavailable()
    if reason:
        pytest.skip(reason)


def _run(name: str, duration: float):
    folder = REPO / 'config' / 'scenarios'
    sc = scenario_from_dict({**load_scenario(folder / name).resolved(), 'duration': duration}, name, folder)
    return sc, simulate(sc)


@pytest.mark.parametrize(('name', 'duration', 'compression'), [
    ('s0_step_disturbances.yaml', 1.0, 'zstd'), ('b0_arc_arm.yaml', 0.2, 'lz4'), ('a0_angle_stage.yaml', 0.5, 'none')])
def test_foxglove_decodes_every_message_and_the_markers(decoder, tmp_path, name, duration, compression):
    sc, log = _run(name, duration)
    write_run(log, tmp_path / 'bag', compression=compression)
    got = foxglove.decode(tmp_path / 'bag', [TOPIC_VIZ])
    assert got['profile'] == 'ros2' and got['compression'] == ([''] if compression == 'none' else [compression])
    assert {t: (v['type'], v['count']) for t, v in got['topics'].items()} == {
        t.name: (t.msgtype, t.message_count) for t in bag_report(tmp_path / 'bag').topics}
    view = arms_view(sc.resolved_yaml(), sc.n_followers, log.followers[0].joint_names)
    steps = list(viz_steps(sc.n_steps, sc.dt_ns))
    messages = got['messages'][TOPIC_VIZ]
    assert [m['logTime'] for m in messages] == [k * sc.dt_ns for k in steps]
    for k, m in zip(steps, messages, strict=True):
        expected = view.markers([f.true_position[k].tolist() for f in log.followers])
        decoded = m['message']['markers']
        assert len(decoded) == len(expected)
        for d, e in zip(decoded, expected, strict=True):
            assert (d['ns'], d['id'], d['type'], d['action'], d['text']) == (e.ns, e.id, e.type, 0, e.text)
            assert d['header']['frame_id'] == 'world' and d['header']['stamp'] == {'sec': (k * sc.dt_ns) // 10**9,
                                                                                   'nanosec': (k * sc.dt_ns) % 10**9}
            pose = d['pose']['position']
            assert (pose['x'], pose['y'], pose['z']) == e.position  # float64: exact
            assert [(p['x'], p['y'], p['z']) for p in d['points']] == list(e.points)
            assert [d['color'][c] for c in 'rgba'] == pytest.approx(e.color, abs=1e-6)  # float32


def test_a_picture_of_the_decoded_markers(decoder, tmp_path):
    panels = []
    for name, duration, title in (('s0_step_disturbances.yaml', 3.0, 'S0'), ('a0_angle_stage.yaml', 2.5, 'A0'),
                                  ('b0_arc_arm.yaml', 0.15, 'B0')):
        _, log = _run(name, duration)
        write_run(log, tmp_path / title)
        decoded = foxglove.decode(tmp_path / title, [TOPIC_VIZ], only=True)
        (tmp_path / f'{title}.json').write_text(json.dumps(decoded))
        count = len(decoded['messages'][TOPIC_VIZ])
        frames = ','.join(str(k) for k in sorted({0, count // 3, 2 * count // 3, count - 1}))
        panels.append(f'{title}={tmp_path / f"{title}.json"}@{frames}')
    foxglove.render(tmp_path / 'viz_arms.png', panels)
    assert (tmp_path / 'viz_arms.png').stat().st_size > 20_000
