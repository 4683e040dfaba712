"""Realtime mode: the plant steps on a wall-clock timer, counts late commands and reports latencies.

Assertions hold whatever the machine's load: how many commands are late depends on it, the
bookkeeping of them does not.
"""
from __future__ import annotations

import json
import sys

import pytest

from hydro_sync_nodes.bag import read_run
from hydro_sync_nodes.engine.step import realtime_shortfalls
from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag


@pytest.mark.parametrize('layout', ['per_node', 'control'])
def test_realtime_run_follows_wall_time_and_reports_its_counts(kit, tmp_path, layout):
    # 100 Hz control, plant integrating at 1 kHz inside (integrator sub-steps)
    sc = kit.scenario('s0_step_disturbances.yaml', duration=2.0, dt=0.01, integrator__substeps=10)
    result = kit.distributed(sc, tmp_path / 'dist', mode='realtime', layout=layout)
    assert all(code == 0 for code in result.exit_codes.values()), kit.log_tail(result)
    # completed only where the run kept its periods; how many it kept depends on the machine's load
    plant = json.loads(result.metadata['run_stats'])['plant']
    shortfalls = realtime_shortfalls(plant, plant['steps'], sc.realtime)
    expected = 'degraded: ' + '; '.join(shortfalls) if shortfalls else 'completed'
    assert result.status == expected, f'{result.status}\n{kit.log_tail(result)}'
    assert set(result.exit_codes) == ({'recorder', 'control'} if layout == 'control' else
                                      {'recorder', 'plant', 'leader', 'follower_1', 'follower_2', 'follower_3'})
    md = result.metadata
    assert md['mode'] == 'realtime' and md['engine'] == 'distributed'
    stats = json.loads(md['run_stats'])
    plant = stats['plant']
    assert plant['steps'] == sc.n_steps
    # a wall-clock timer never runs ahead of wall time; steps it gave up on are counted as slipped
    assert plant['rtf'] < 1.1
    covered = (plant['steps'] + plant['slipped_steps']) * sc.dt
    assert covered <= plant['wall_time'] * 1.1
    assert 0.0 <= plant['late_period_share'] <= 1.0
    assert plant['late_periods'] >= max(plant['late'])
    assert plant['late_periods'] <= plant['steps']
    assert 0 < plant['latency_ms']['n'] <= sc.n_steps * sc.n_followers
    assert plant['latency_ms']['p50'] <= plant['latency_ms']['p99']
    assert set(stats['followers']) == {'follower_1', 'follower_2', 'follower_3'}
    assert stats['recorded']['/arm_1/plant_state'] == sc.n_steps
    run = read_run(result.bag)
    assert run.followers[0].plant_state.stamps_ns.shape[0] == sc.n_steps
    # a step a follower skipped has no command of its own; the trace holds the previous one, as the plant did
    trace = trace_from_bag(result.bag)
    assert trace.t.shape[0] == sc.n_steps
    held = json.loads(trace.metadata['held_commands'])
    for f, n_held in zip(run.followers, held):
        assert n_held == sc.n_steps - f.command.stamps_ns.shape[0]
    for i in range(sc.n_followers):
        skipped = stats['followers'][f'follower_{i + 1}']['steps_skipped']
        assert run.followers[i].command.stamps_ns.shape[0] == sc.n_steps - skipped


SLOW_FOLLOWER = r"""
import runpy, sys, time
from hydro_sync_nodes.engine.agents import FollowerAgent  # the node module runs anew as __main__; this one is shared

control = FollowerAgent.control

def slow_control(self, *args, **kwargs):
    time.sleep(0.03)  # three control periods: every command of this follower comes late
    return control(self, *args, **kwargs)

FollowerAgent.control = slow_control
python, flag, module, *args = sys.argv[1:]
sys.argv = [module, *args]
runpy.run_module(module, run_name='__main__', alter_sys=True)
"""


def test_a_realtime_run_that_misses_its_periods_ends_degraded_and_says_how_much(kit, tmp_path):
    hook = tmp_path / 'slow_follower.py'
    hook.write_text(SLOW_FOLLOWER)
    sc = kit.scenario('s0_step_disturbances.yaml', duration=2.0, dt=0.01, integrator__substeps=10)
    result = kit.distributed(sc, tmp_path / 'dist', mode='realtime',
                             launch_prefix={'follower_2': [sys.executable, str(hook)]})
    plant = json.loads(result.metadata['run_stats'])['plant']
    assert plant['steps'] == sc.n_steps
    assert plant['late'][1] > 0.5 * sc.n_steps  # follower 2 is late on most steps (it computes for 3 periods)
    assert result.status.startswith('degraded: ') and 'late periods' in result.status, result.status
    assert f'late periods {plant["late_periods"]} of {sc.n_steps}' in result.status
    assert 'tolerance 1 %' in result.status
    # the score shows it
    from hydro_sync_nodes.evaluation.scoring.score import format_table, score_trace
    from hydro_sync_nodes.evaluation.scoring.bagtrace import trace_from_bag

    score = score_trace(trace_from_bag(result.bag))
    assert score.realtime['late_periods'] == plant['late_periods']
    assert score.realtime['centred'] == plant['centred']
    assert f'realtime: late periods {plant["late_periods"]} of {sc.n_steps}' in format_table(score)
