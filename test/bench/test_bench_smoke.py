"""The pure-Python parts of the benchmark scripts: figures to JSON and JSON to Markdown (no ROS, no timing)."""
from __future__ import annotations

import cProfile
import json
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / 'bench'
sys.path.insert(0, str(BENCH))

import _common  # noqa: E402
import echo_ceiling  # noqa: E402
import profile_nodes  # noqa: E402
import recorder  # noqa: E402
import report  # noqa: E402
import scale  # noqa: E402


def test_cpu_shares_from_proc_stat_samples():
    before = [100, 0, 50, 800, 10, 0, 0, 40, 0, 0]
    after = [200, 0, 100, 900, 10, 0, 0, 90, 0, 0]
    shares = _common.cpu_shares(before, after)
    assert shares == {'busy': 0.5, 'idle': 0.3333, 'steal': 0.1667}
    assert _common.cpu_shares(None, after)['steal'] is None


def test_histogram_bins_every_value_once():
    rows = echo_ceiling.histogram(np.array([0.1, 0.3, 0.8, 1.2, 250.0, np.nan]))
    assert sum(r['count'] for r in rows) == 5
    assert rows[-1]['hi_ms'] is None and rows[-1]['count'] == 1
    assert abs(sum(r['share'] for r in rows) - 1.0) < 1e-9
    assert '>= 100 ms' in echo_ceiling.text_histogram(rows)


def test_scaled_scenario_and_deliveries_per_step():
    sc = _common.scaled_scenario(10, 'chain', 0.1)
    assert sc.n_followers == 10 and sc.n_steps == 100
    d = scale.deliveries_per_step(sc.topology, 'topics')
    assert d['joint_states'] == 20 and d['command'] == 20  # follower + recorder each
    assert d['/clock'] == 1  # only the leader (no node uses sim time)
    assert d['shared_state'] == 18 + 10  # chain neighbours, and the recorder
    full = scale.deliveries_per_step(_common.scaled_scenario(10, 'all_to_all', 0.1).topology, 'topics')
    assert full['shared_state'] == 90 + 10 and full['total'] > d['total']
    # direct recording: the recorder takes nothing over DDS, recorder-only topics are not published there
    direct = scale.deliveries_per_step(sc.topology)
    assert direct['joint_states'] == 10 and direct['shared_state'] == 18 and 'plant_state' not in direct
    assert direct['published'] == 10 + 10 + 10 + 2 and direct['record_link'] == 61
    # plant, leader and followers in one process: nothing between them goes over DDS
    control = scale.deliveries_per_step(sc.topology, layout='control')
    assert control['total'] == 0 and control['published'] == 0 and control['in_process'] == direct['total']


def test_recorder_counts_dropped_messages():
    run = {'plant': {'steps': 100, 'wall_time': 2.0, 'published': {'/arm_1/joint_states': 100}},
           'recorded': {'/arm_1/joint_states': 100, '/arm_1/command': 98}, 'cpu': {'run_phase_s': {'recorder': 0.5}},
           'status': 'completed'}
    out = recorder.from_run(run)
    assert out['dropped'] == 2 and out['recorded'] == 198 and out['msg_per_s'] == 99.0
    assert out['recorder_core_share'] == 0.25


def _busy() -> None:
    for _ in range(300):
        sum(i * i for i in range(200))


def test_profile_summary_of_a_cprofile_file(tmp_path):
    prof = cProfile.Profile()
    prof.runcall(_busy)
    path = tmp_path / 'x.prof'
    prof.dump_stats(str(path))
    s = profile_nodes.summarize(path, steps=300, top=5)
    assert s['steps'] == 300 and len(s['top_tottime']) <= 5
    assert any('genexpr' in r['function'] for r in s['top_tottime'])
    assert set(s['breakdown']) >= {'callbacks', 'publish', 'time_source', 'executor', 'startup_imports', 'total'}


def _fake_bench() -> dict:
    hist = echo_ceiling.histogram(np.array([0.6, 0.7, 0.9, 1.4]))
    lock_raw = {'plant': {'steps': 5000, 'wall_time': 10.0, 'published': {}}, 'recorded': {'/a': 5000},
                'cpu': {'run_phase_s': {'recorder': 2.0}}, 'status': 'completed'}
    topo = _common.scaled_scenario(3, 'all_to_all', 0.1).topology
    return {
        'date': '2026-01-01T00:00:00+00:00', 'json_path': 'runs/bench/bench.json',
        'machine': {'cpu_count': 2, 'cpu_model': 'x', 'platform': 'linux'}, 'versions': {'python': '3.11'},
        'run': {'wall_s': 600.0, 'load_before': [1, 1, 1], 'load_after': [2, 2, 2],
                'cpu': {'busy': 0.9, 'idle': 0.05, 'steal': 0.05}},
        'benchmarks': {
            'echo': {'result': {'steps': 3000, 'warmup': 300, 'by_n': {
                '1': {'steps_per_s': 5000.0, 'rtf_at_1ms': 5.0, 'step_latency_ms': {'p50': 0.1, 'p99': 0.3}},
                '3': {'steps_per_s': 2000.0, 'rtf_at_1ms': 2.0, 'step_latency_ms': {'p50': 0.4, 'p99': 0.9}},
                '10': {'steps_per_s': 500.0, 'rtf_at_1ms': 0.5, 'step_latency_ms': {'p50': 1.4, 'p99': 2.9}}}},
                'phase': {'wall_s': 20, 'cpu': {'busy': 0.9, 'steal': 0.01}, 'load_before': [1.0], 'load_after': [1.5]}},
            'echo_timed': {'result': {'rate_hz': 1000.0, 'n': 3, 'step_latency_ms': {'p50': 0.6, 'p99': 1.2},
                                      'tick_lateness_ms': {'p50': 0.1, 'p99': 0.5}, 'latency_hist': hist,
                                      'late_share_over_period': 0.02, 'missing_replies': 0}},
            'lockstep': {'result': {'rtf': 0.45, 'steps_per_s': 450.0, 'ceiling_steps_per_s': 2000.0,
                                    'ceiling_share': 0.225, 'n_followers': 3, 'dt_s': 0.001, 'duration_s': 5.0,
                                    'status': 'completed', 'target_rtf': 1.0, 'target_ceiling_share': 0.6,
                                    'cpu': {'cores_used': 1.7, 'per_process_share_of_core': {'plant': 0.4},
                                            'per_process_s': {'plant': 4.0}}, 'raw': lock_raw,
                                    'layouts': {'control': {
                                        'rtf': 1.1, 'steps_per_s': 1100.0, 'ceiling_steps_per_s': 2000.0,
                                        'ceiling_share': 0.55, 'status': 'completed', 'layout': 'control',
                                        'cpu': {'cores_used': 1.5, 'per_process_s': {'control': 4.0, 'recorder': 2.0},
                                                'per_process_share_of_core': {'control': 0.9, 'recorder': 0.45}},
                                        'raw': lock_raw}}}},
            'realtime': {'result': {'duration_s': 5.0, 'by_case': {
                '1kHz': {'control_hz': 1000, 'plant_hz': 1000, 'substeps': 1, 'status': 'completed',
                         'on_time_share': 0.997, 'latency_ms': {'p50': 0.5, 'p99': 0.9, 'max': 3.0},
                         'tick_lateness_ms': {'p99': 0.4}, 'slipped_steps': 0, 'hist_window_latency_p99': hist,
                         'target_on_time': 0.995, 'target_p99_ms': 1.0, 'late_period_share': 0.003},
                '1kHz_control': {'control_hz': 1000, 'plant_hz': 1000, 'substeps': 1, 'status': 'completed',
                                 'layout': 'control', 'on_time_share': 0.985, 'late_period_share': 0.015,
                                 'latency_ms': {'p50': 0.3, 'p99': 1.1, 'max': 9.0}, 'tick_lateness_ms': {'p99': 0.7},
                                 'slipped_steps': 2, 'hist_window_latency_p99': hist},
                '200Hz_x5': {'control_hz': 200, 'plant_hz': 1000, 'substeps': 5, 'status': 'completed',
                             'on_time_share': 0.99, 'late_period_share': 0.01,
                             'latency_ms': {'p50': 1.5, 'p99': 4.5, 'max': 20.0}, 'tick_lateness_ms': {'p99': 1.2},
                             'slipped_steps': 0, 'hist_window_latency_p99': hist}}}},
            'demo': {'result': {'wall_s': 48.0, 'exit_code': 0, 'scored': True, 'target_s': 60.0}},
            'scale': {'result': {'target_n10_rtf': 0.5, 'layouts': 'per_node, control',
                                 'rows': [{'topology': 'all_to_all', 'n': 3, 'duration_s': 2.0, 'status': 'completed',
                                           'rtf': 0.4, 'steps_per_s': 400.0, 'cpu_ms_per_step': 4.0,
                                           'cpu': {'cores_used': 1.6, 'run_phase_s': {'plant': 1.0}},
                                           'deliveries_per_step': scale.deliveries_per_step(topo)},
                                          {'topology': 'chain', 'n': 10, 'duration_s': 1.0, 'status': 'completed',
                                           'rtf': 0.15, 'steps_per_s': 150.0, 'cpu_ms_per_step': 12.0,
                                           'cpu': {'cores_used': 1.8, 'run_phase_s': {}},
                                           'deliveries_per_step': {'total': 114, 'published': 62}},
                                          {'layout': 'control', 'topology': 'chain', 'n': 10, 'duration_s': 1.0,
                                           'status': 'completed', 'rtf': 0.55, 'steps_per_s': 550.0,
                                           'cpu_ms_per_step': 3.0, 'cpu': {'cores_used': 1.2, 'run_phase_s': {}},
                                           'deliveries_per_step': {'total': 101, 'published': 51}}]}},
            'engine': {'result': {'duration_s': 20.0, 'by_controller': {
                'pid': {'sim_s': 2.0, 'rtf_no_bag': 10.0, 'write_s': 1.0, 'rtf_with_bag': 6.7, 'steps_per_s': 10000.0,
                        'bag_msg_per_s': 380000.0}},
                'comparison': {'wall_time_s': 394.0, 'n_runs': 162, 'jobs': 2, 'cpu_count': 2, 'gap_factor': 39.4,
                               'per_run_s': 4.9, 'command': 'hydrosync compare', 'source': 'runs/x'},
                'batch': {'scenario': 'S3', 'controller': 'ftsmc', 'duration_s': 2.0, 'alone_run_sim_s_per_cpu_s': 3.4,
                          'by_batch_size': {'1': {'runs': 1, 'cpu_s': 0.4, 'run_sim_s_per_cpu_s': 5.0, 'vs_alone': 1.5},
                                            '100': {'runs': 100, 'cpu_s': 1.8, 'run_sim_s_per_cpu_s': 113.0,
                                                    'vs_alone': 33.2}},
                          'power_kernel': {'scenario': 'S3', 'duration_s': 2.0, 'by_case': {'ftsmc_B100': {
                              'controller': 'ftsmc', 'runs': 100, 'math_pow': 1.19, 'numpy_power': 1.08,
                              'cost_ratio': 1.10}}}},
                'target_comparison': {'n_runs': 105, 'duration_s': 20.0, 'seeds': 10, 'jobs': 2, 'batches': [5, 10],
                                      'wall_s': 30.5, 'alone_sample_s': [5.1, 6.3], 'alone_estimate_s': 300.0,
                                      'speedup': 9.8}}},
            'recorder': {'result': {'from_run': recorder.from_run(lock_raw), 'without_recorder': 'not possible',
                                    'writer_ceiling': {'write': {'msg_per_s': 400000.0},
                                                       'write_many': {'msg_per_s': 500000.0},
                                                       'messages_per_step': 19.0, 'write_core_share_at_1kHz': 0.05}}},
            'scorer': {'error': 'RuntimeError: boom'},
            'profile': {'skipped': 'not selected (--only)'},
        },
    }


def test_report_renders_every_section_with_targets():
    data = json.loads(json.dumps(_fake_bench()))  # what run_all writes and reads back
    md = report.render(data)
    for heading in ('## Machine', '## Targets', '## 1. Ceiling', '## 2. Lockstep', '## 3. Realtime', '## 4. Scale',
                    '## 5. Offline engine', '## 6. Recorder', '## 7. Scorer', '## Where the time goes'):
        assert heading in md
    rows = dict((r[0], r[3]) for r in report.headline(data))
    share = 'share of the echo ceiling (N = 3, measured just before)'
    assert rows[f'Lockstep S0, a process per node: {share}'] == 'missed'  # 22.5 % < 50 %
    assert rows[f'Lockstep S0, plant + leader + followers in one process: {share}'] == 'missed'  # 55 % < 90 %
    assert rows['Lockstep S0 (3 followers, 1 kHz), a process per node: real-time factor'] == ''  # measured only
    late = 'late periods (and x the bare timer echo\'s late share, section 1)'
    assert rows[f'Realtime 1 kHz, a process per node: {late}'] == ''  # the target is on the shared layout
    assert rows['Realtime 1 kHz, plant + leader + followers in one process: ' + late] == 'met'  # 1.5 % <= 2 x 2 %
    assert rows['Realtime 200 Hz (x5 sub-steps), a process per node: periods on time'] == 'missed'
    assert rows['Realtime 200 Hz, a process per node: state-to-command latency p99'] == 'met'
    # N = 10 chain per node: RTF 0.15 over the N = 10 echo's 0.5 = 30 % < 40 %
    assert rows['Lockstep N = 10, chain, a process per node: share of the N = 10 echo ceiling (section 1)'] == 'missed'
    assert rows['Recorder: messages dropped in a lockstep run'] == 'met'
    assert rows['make demo (one process per follower, venv built): wall time'] == 'met'
    changes = report.before_after(data, data)
    assert changes and all(before == after for _, before, after, _ in changes)
    assert '## Before and after' in report.render(data, data) and '## Before and after' not in md
    assert rows['Several follower nodes in one process (figures in section 4)'] == 'met'
    power = [r for r in report.headline(data) if r[0].startswith('Batch mode, CPU time with per-element math.pow')]
    assert power and power[0][1] == '1.10' and 'B = 100' in power[0][0]
    assert 'ms of CPU per step' in md  # the layout point of "where the time goes"
    assert 'the benchmark failed (RuntimeError: boom)' in md
    assert 'Not measured in this run: not selected (--only).' in md
    assert '22.5 %' in md and '2026-01-01' in md
    target = next(r for r in report.headline(data) if r[0].startswith('Comparison of the target'))
    assert target[1:] == ('30.5 s', '<= 10 s', 'missed')
    assert '| 100 | 1.80 | 113.0 | 33.2x |' in md


@pytest.mark.parametrize('value, target, higher, expected', [
    (1.0, 1.0, True, 'met'), (0.99, 1.0, True, 'missed'), (1.2, 1.0, False, 'missed'), (None, 1.0, True, 'n/a')])
def test_verdict(value, target, higher, expected):
    assert report.verdict(value, target, higher) == expected
