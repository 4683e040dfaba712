"""A bag without plant_state (a run of real arms) scores from its measured joint_states, and says so."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from hydro_sync_nodes.bag import read_run, write_run
from hydro_sync_nodes.bag.errors import BagFormatError
from hydro_sync_nodes.bag.typestore import jazzy_typestore
from hydro_sync_nodes.bag.writer import BagWriter
from hydro_sync_nodes.engine.overrides import apply_overrides
from hydro_sync_nodes.engine.scenario import load_scenario
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag
from hydro_sync_nodes.evaluation.scoring.score import MEASURED_NOTE, score_trace
from hydro_sync_nodes.evaluation.scoring.score_tables import score_bags

SCENARIOS = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'


def _bag(tmp_path: Path, name: str, duration: float) -> Path:
    sc = apply_overrides(load_scenario(SCENARIOS / name), duration=duration)
    out = tmp_path / Path(name).stem
    write_run(simulate(sc), out)
    return out


def _without(src: Path, dst: Path, leaves: tuple[str, ...]) -> Path:
    """A copy of bag ``src`` without the topics ending in ``leaves``, as a recording of real arms lacks them."""
    with next(src.glob('*.mcap')).open('rb') as fh:
        reader = make_reader(fh)
        record = next(dict(m.metadata) for m in reader.iter_metadata() if m.name == 'hydro_sync')
        with BagWriter(dst, typestore=jazzy_typestore()) as bag:
            bag.set_metadata('hydro_sync', record)
            ids: dict[str, int] = {}
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.topic.endswith(leaves):
                    continue
                if channel.topic not in ids:
                    ids[channel.topic] = bag.add_topic(channel.topic, schema.name)
                bag.write(ids[channel.topic], message.log_time, message.data)
    return dst


PLANT = ('/plant_state', '/plant_internals')


def test_without_plant_state_the_measured_states_are_scored_and_it_says_so(tmp_path):
    sim = _bag(tmp_path, 's3_nonideal.yaml', 1.0)  # sensor noise: the measured states differ from the true ones
    hw = _without(sim, tmp_path / 'hw', PLANT)
    trace, true = trace_from_bag(hw), trace_from_bag(sim)
    assert trace.measured and not true.measured
    run = read_run(sim)
    for f, data in zip(trace.followers, run.followers):
        js = data.joint_states
        rows = np.searchsorted(js.stamps_ns, (trace.t * 1e9).round().astype(np.int64))
        nj = trace.reference.shape[1]
        assert np.array_equal(f.position, js.position[rows, :nj]) and np.array_equal(f.applied_input, f.command)
    measured, exact = score_trace(trace), score_trace(true)
    assert measured.measured and measured.mean['rmse'] != exact.mean['rmse']
    assert measured.mean['rmse'] == pytest.approx(exact.mean['rmse'], rel=0.2)  # the same run, seen by its sensors
    tables = score_bags([hw, sim])
    text = tables.text()
    assert MEASURED_NOTE in text and text.count(MEASURED_NOTE) == 1
    assert text.rstrip().splitlines()[-1] == ('measured (no plant_state: states from joint_states, input = '
                                             f'command): {hw}')
    runs = json.loads(tables.json())['runs']
    assert [r.get('state_source') for r in runs] == ['measured', None]
    assert 'measured (no plant_state' in tables.markdown()


def test_ideal_sensors_give_the_true_scores_and_extras_are_left_out(tmp_path):
    sim = _bag(tmp_path, 's0_step_disturbances.yaml', 4.0)
    measured = score_trace(trace_from_bag(_without(sim, tmp_path / 'hw', PLANT))).mean
    assert json.dumps(measured, sort_keys=True) == json.dumps(score_trace(trace_from_bag(sim)).mean, sort_keys=True)
    arm = _without(_bag(tmp_path, 'b0_arc_arm.yaml', 0.02), tmp_path / 'arm', PLANT)  # chamber pressures as extras
    f = trace_from_bag(arm).followers[0]
    assert f.joint_names == ('swing', 'boom', 'stick') and f.position.shape[1] == 3 and f.internals.size == 0


def test_a_bag_lacking_plant_state_for_some_followers_only_is_one_line(tmp_path):
    sim = _bag(tmp_path, 's0_step_disturbances.yaml', 0.2)
    partial = _without(sim, tmp_path / 'partial', ('/arm_2/plant_state',))
    proc = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'score', str(partial)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr.strip() == (
        f"hydrosync: error: {partial}: /arm_2/plant_state has no messages while other followers' plant_state has; "
        'nothing to score')
    with pytest.raises(BagFormatError, match='arm_2/plant_state'):
        trace_from_bag(partial)
