"""Extended scores: saturation, clipping, chattering, events, per-injection peaks, pairs, pressures, groups."""
from __future__ import annotations

import copy
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.core import metrics
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.evaluation.scoring.group import RANK_DIRECTIONS, RunRow, group_runs, rank_values, run_row
from hydro_sync_nodes.evaluation.scoring.score import PRIMARY_KEYS, ScoreSettings, score_trace
from hydro_sync_nodes.evaluation.scoring.trace import FollowerTrace, RunTrace, trace_from_runlog

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / 'config' / 'scenarios'


def _scenario(name: str, **changes):
    from hydro_sync_nodes.engine.scenario import _load_with_bases, scenario_from_dict

    data = copy.deepcopy(_load_with_bases(SCENARIOS / name))
    if 'topology' in data and 'file' in data['topology']:
        data['topology'] = {'preset': 'all_to_all', 'n': 3}
    data.update(changes)
    return scenario_from_dict(data)


# --------------------------------------------------------------------------------------------
# core metrics against hand-computed or brute-force oracles
# --------------------------------------------------------------------------------------------


def test_saturation_share_counts_samples_with_any_channel_at_the_limit():
    u = np.array([[0.0, 2.0], [-2.0, 0.5], [1.999, -1.0], [2.0, -2.0], [0.1, 0.1]])
    assert metrics.saturation_share(u, 2.0) == pytest.approx(3 / 5)
    assert metrics.saturation_share(u[:, 1], 2.0) == pytest.approx(2 / 5)
    assert math.isnan(metrics.saturation_share(u, math.inf))
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ConfigError, match='limit'):
            metrics.saturation_share(u, bad)


def test_clipped_share_counts_samples_where_command_and_applied_input_differ():
    c = np.array([3.0, 1.0, -4.0, 0.5, 0.0])
    a = np.array([2.0, 1.0, -2.0, 0.45, 0.0])
    assert metrics.clipped_share(c, a) == pytest.approx(3 / 5)
    assert metrics.clipped_share(c, c) == 0.0
    c2 = np.stack([c, np.zeros(5)], axis=1)
    a2 = np.stack([c, np.array([0, 0, 0, 0, 1.0])], axis=1)
    assert metrics.clipped_share(c2, a2) == pytest.approx(1 / 5)


def test_chattering_index_is_total_variation_per_second_per_channel_and_summed():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, size=200))
    u = rng.normal(size=(200, 3))
    ci = metrics.chattering_index(t, u)
    duration = t[-1] - t[0]
    for j in range(3):
        tv = sum(abs(u[k + 1, j] - u[k, j]) for k in range(199))
        assert ci.per_channel[j] == pytest.approx(tv / duration, rel=1e-12)
    assert ci.overall == pytest.approx(sum(ci.per_channel), rel=1e-12)
    # a square wave of amplitude 1 switching every sample at 1 kHz: 2 per switch, 1000 switches/s
    tt = np.arange(1001) * 1e-3
    sq = np.where(np.arange(1001) % 2 == 0, 1.0, -1.0)
    assert metrics.chattering_index(tt, sq).overall == pytest.approx(2000.0)
    assert metrics.chattering_index(tt, np.full(1001, 0.7)).overall == 0.0


def test_event_count_is_the_last_events_value_or_none():
    d = np.array([[0.1, 0.0, 1.0], [0.2, 1.0, 2.0], [0.3, 0.0, 2.0]])
    assert metrics.event_count(('s/x', 'event', 'events'), d) == 2.0
    assert metrics.event_count(('s/x', 'K_hat'), d[:, :2]) is None
    assert metrics.event_count(('events',), np.zeros((0, 1))) is None


def test_peak_per_injection_matches_a_loop_over_windows():
    rng = np.random.default_rng(1)
    t = np.arange(1000) * 1e-3
    e = rng.normal(size=(1000, 2))
    times = (0.1, 0.35, 0.7)
    peaks = metrics.peak_per_injection(t, e, times)
    edges = (*times, math.inf)
    for j, p in enumerate(peaks):
        best, when = -1.0, math.nan
        for k in range(t.size):
            if edges[j] - 1e-9 <= t[k] < edges[j + 1] - 1e-9:
                m = math.hypot(e[k, 0], e[k, 1])
                if m > best:
                    best, when = m, t[k]
        assert p.value == pytest.approx(best, rel=1e-14) and p.time == when
    # a sample exactly on the next injection belongs to the next window
    tt = np.array([0.0, 1.0, 2.0, 3.0])
    ee = np.array([0.0, 1.0, 5.0, 2.0])
    assert [p.value for p in metrics.peak_per_injection(tt, ee, (1.0, 2.0))] == [1.0, 5.0]
    assert math.isnan(metrics.peak_per_injection(tt, ee, (5.0,))[0].value)


@pytest.mark.parametrize('shape', [(4, 300), (3, 300, 2)])
def test_sync_pairs_match_brute_force_per_pair(shape):
    x = np.random.default_rng(2).normal(size=shape)
    pairs = metrics.sync_pairs(metrics.sync_error(x))
    assert [(p.i, p.j) for p in pairs] == list(itertools.combinations(range(shape[0]), 2))
    for p in pairs:
        d = x[p.i] - x[p.j]
        dist = np.abs(d) if d.ndim == 1 else np.sqrt((d ** 2).sum(axis=1))
        assert p.max_error == pytest.approx(max(dist), rel=1e-14)
        assert p.rms_error == pytest.approx(math.sqrt(sum(v * v for v in dist) / len(dist)), rel=1e-12)


def test_chamber_pressure_columns_on_the_real_plant_names():
    from hydro_sync_nodes.core.plants.excavator_arm import ExcavatorArm
    from hydro_sync_nodes.core.plants.single_rod_cylinder import SingleRodCylinder

    arm = ('disturbance/swing', 'disturbance/boom', 'disturbance/stick', *ExcavatorArm().internal_names)
    cols = metrics.chamber_pressure_columns(arm, ExcavatorArm.pressure_internals)
    assert [arm[c] for c in cols] == ['p1/swing', 'p1/boom', 'p1/stick', 'p2/swing', 'p2/boom', 'p2/stick']
    cyl = SingleRodCylinder().internal_names
    assert [cyl[c] for c in metrics.chamber_pressure_columns(cyl, SingleRodCylinder.pressure_internals)] == ['p1', 'p2']
    assert metrics.chamber_pressure_columns(('disturbance/cylinder', 'q1', 'x/boom'), ('p1', 'p2')) == ()
    assert metrics.chamber_pressure_columns(('p1_supply', 'p1'), ('p1',)) == (1,)  # declared names, not a guess


def test_pressure_stats_peak_and_time_at_limits_by_hand():
    ps, pr, dt = 10e6, 0.0, 0.01  # tol = 1e4 Pa
    p = np.array([[9.995e6, 5e6], [9.0e6, 0.5e4], [10e6, 2e4], [1e6, 0.0]])
    st = metrics.pressure_stats(p, dt, ps, pr, ('p1', 'p2'))
    assert st.tol == pytest.approx(1e4)
    assert st.peak == (10e6, 5e6) and st.peak_overall == 10e6 and st.peak_name == 'p1'
    assert st.time_at_supply == pytest.approx((0.02, 0.0))
    assert st.time_at_tank == pytest.approx((0.0, 0.02))
    assert st.time_at_supply_any == pytest.approx(0.02)
    assert st.time_at_tank_any == pytest.approx(0.02)
    assert st.time_at_limit_any == pytest.approx(0.04)  # every sample has a chamber at a limit
    with pytest.raises(ConfigError, match='p_supply'):
        metrics.pressure_stats(p, dt, 1.0, 2.0)


def test_every_new_metric_has_a_definition():
    for key in ('saturation_share', 'clipped_share', 'chattering', 'chattering_command', 'events',
                'peak_per_injection', 'sync_pairs', 'pressure_peak', 'time_at_supply', 'time_at_tank',
                'time_at_pressure_limit', 'st2_per_injection'):
        assert len(metrics.METRIC_DEFINITIONS[key]) > 40, key


# --------------------------------------------------------------------------------------------
# score_trace on synthetic and simulated runs
# --------------------------------------------------------------------------------------------


def _synthetic_trace(config_yaml: str, injections: str = '[0.2, 0.5]') -> RunTrace:
    rng = np.random.default_rng(7)
    k = 801
    t = np.arange(k) * 1e-3
    ref = np.sin(t)[:, None]
    followers = []
    for i in range(2):
        cmd = rng.normal(scale=2.0, size=(k, 1))
        followers.append(FollowerTrace(
            joint_names=('cylinder',), position=ref + 0.01 * (i + 1) * rng.normal(size=(k, 1)),
            velocity=np.zeros((k, 1)), command=cmd, applied_input=np.clip(cmd, -1.5, 1.5),
            diagnostic_names=('s/cylinder', 'events'), diagnostics=np.stack([t, np.arange(k) // 10], axis=1),
            internal_names=('disturbance/cylinder', 'p1', 'p2'),
            internals=np.stack([np.zeros(k), np.linspace(0, 7e6, k), np.full(k, 3e6)], axis=1),
        ))
    meta = {'scenario': 'SYN', 'controller': 'etasmc', 'seed': '5', 'dt': '0.001', 'injection_times': injections,
            'config_yaml': config_yaml}
    return RunTrace(t=t, reference=ref, followers=followers, metadata=meta)


CFG_SAT = 'nonideal: {saturation: 1.5, rate_limit: .inf}\nplant:\n  kind: single_rod_cylinder\n  params: {p_s: 7.0e+6, p_r: 0.0}\n'
CFG_NONE = 'nonideal: {saturation: .inf}\nplant: {kind: single_rod_cylinder, params: {}}\n'


def test_score_trace_details_equal_the_core_metrics_on_the_followers_signals():
    trace = _synthetic_trace(CFG_SAT)
    score = score_trace(trace, ScoreSettings(eps=0.05, t_w=0.1, t_d=0.2))
    for i, f in enumerate(trace.followers, start=1):
        d = score.details[i]
        u = f.applied_input[:, 0]
        assert d.saturation_limit == 1.5
        assert d.saturation_share == pytest.approx(np.mean(np.abs(u) >= 1.5))
        assert d.clipped_share == pytest.approx(np.mean(np.abs(f.command[:, 0]) > 1.5))
        assert d.chattering.overall == pytest.approx(np.sum(np.abs(np.diff(u))) / 0.8)
        assert d.chattering_command.overall == pytest.approx(np.sum(np.abs(np.diff(f.command[:, 0]))) / 0.8)
        assert d.events == 80.0
        e = f.position[:, 0] - trace.reference[:, 0]
        assert [p.value for p in d.peak_per_injection] == [np.max(np.abs(e[200:500])), np.max(np.abs(e[500:]))]
        assert score.followers[i].st2_per_injection == metrics.st2_all(trace.t, e, (0.2, 0.5), 0.05, 0.1).per_injection
        # p1 ramps 0 -> 7 MPa over 801 samples: p1 at supply within 7 kPa, p1 at tank at the start
        p1 = np.linspace(0, 7e6, 801)
        assert d.pressure is not None and d.pressure.names == ('p1', 'p2')
        assert d.pressure.peak_overall == 7e6 and d.pressure.peak_name == 'p1'
        assert d.pressure.time_at_supply_any == pytest.approx(np.count_nonzero(p1 >= 7e6 - 7e3) * 1e-3)
        assert d.pressure.time_at_tank_any == pytest.approx(np.count_nonzero(p1 <= 7e3) * 1e-3)
    pair = score.sync_pairs()
    assert len(pair) == 1 and pair[0][:2] == (1, 2) and pair[0][2] == score.sync.max_error
    data = json.loads(json.dumps(score.to_dict(), allow_nan=False))
    assert {'source', 'scenario', 'controller', 'status', 'settings', 'evaluated_follower', 'followers', 'mean',
            'sync'} <= set(data)
    assert data['seed'] == '5' and data['follower_details']['1']['events'] == 80.0
    assert data['sync_pairs'][0]['followers'] == [1, 2]


def test_without_saturation_the_share_is_none_with_the_reason_and_pressures_need_limits():
    score = score_trace(_synthetic_trace(CFG_NONE, '[]'))
    d = score.details[1]
    assert d.saturation_share is None and d.saturation_limit is None
    assert 'no actuator saturation' in d.saturation_note and 'inf' in d.saturation_note
    assert d.pressure is None and 'p_s' in d.pressure_note
    assert d.peak_per_injection == ()
    assert score.to_dict()['follower_details']['1']['saturation_share'] is None
    missing = score_trace(_synthetic_trace('', '[]')).details[1]
    assert missing.saturation_share is None and 'config_yaml' in missing.saturation_note


def test_real_s3_like_run_saturates_and_clips_and_nominal_s0_does_not():
    from hydro_sync_nodes.engine.simulate import simulate

    sat = _scenario('s0_step_disturbances.yaml', duration=0.6,
                    nonideal={'saturation': 2.0, 'rate_limit': 100.0})
    trace = trace_from_runlog(simulate(sat))
    score = score_trace(trace)
    for i, f in enumerate(trace.followers, start=1):
        u = f.applied_input[:, 0]
        assert score.details[i].saturation_limit == 2.0
        assert score.details[i].saturation_share == pytest.approx(np.mean(np.abs(u) >= 2.0 * (1 - 1e-9)))
        assert score.details[i].clipped_share == pytest.approx(np.mean(f.command[:, 0] != u))
    assert score.details[2].saturation_share > 0.1 and score.details[2].clipped_share > 0.1
    nominal = score_trace(trace_from_runlog(simulate(_scenario('s0_step_disturbances.yaml', duration=0.3))))
    assert all(d.clipped_share == 0.0 and d.saturation_share is None for d in nominal.details.values())
    assert all(d.pressure is None and d.pressure_note is None for d in nominal.details.values())


def test_real_b0_run_reports_its_chamber_pressures_against_supply_and_tank():
    from hydro_sync_nodes.engine.simulate import simulate

    trace = trace_from_runlog(simulate(_scenario('b0_arc_arm.yaml', duration=0.05)))
    d = score_trace(trace).details[1]
    f = trace.followers[0]
    cols = [k for k, n in enumerate(f.internal_names) if n.split('/')[0] in ('p1', 'p2')]
    assert len(cols) == 6 and d.pressure is not None
    assert d.pressure.peak_overall == pytest.approx(f.internals[:, cols].max())
    assert (d.pressure.p_supply, d.pressure.p_tank) == (6.9e6, 0.0)
    at = (f.internals[:, cols] >= 6.9e6 - 6.9e3) | (f.internals[:, cols] <= 6.9e3)
    assert d.pressure.time_at_limit_any == pytest.approx(np.count_nonzero(at.any(axis=1)) * 1e-4)
    assert d.saturation_share is None and d.events is None


# --------------------------------------------------------------------------------------------
# cross-bag groups
# --------------------------------------------------------------------------------------------


def _row(scenario: str, controller: str, seed: int, base: float) -> RunRow:
    from hydro_sync_nodes.evaluation.scoring.group import GROUP_METRICS

    values = {k: base + 0.1 * j + 0.01 * seed for j, k in enumerate(GROUP_METRICS)}
    return RunRow(f'{scenario}_{controller}_{seed}', scenario, controller, str(seed), 'completed', 1, values)


def test_group_mean_and_std_equal_numpy_over_the_rows_and_ranks_are_per_scenario():
    rows = [_row('S3', 'pid', s, 2.0) for s in (1, 2, 3)] + [_row('S3', 'ftsmc', s, 1.0) for s in (1, 2)]
    rows += [_row('S0', 'pid', 0, 5.0), _row('S0', 'ftsmc', 0, 9.0)]
    rows[0].values['st1'] = math.nan  # one pid S3 seed never settles
    table = group_runs(rows)
    assert [(g.scenario, g.controller) for g in table.groups] == [('S0', 'ftsmc'), ('S0', 'pid'), ('S3', 'ftsmc'),
                                                                    ('S3', 'pid')]
    for g in table.groups:
        members = [r for r in rows if (r.scenario, r.controller) == (g.scenario, g.controller)]
        assert g.n == len(members) and g.seeds == tuple(r.seed for r in members)
        for k, mean in g.mean.items():
            vals = np.array([r.values[k] for r in members])
            if np.any(np.isnan(vals)):
                assert math.isnan(mean) and math.isnan(g.std[k])
                continue
            assert mean == pytest.approx(np.mean(vals), rel=1e-14)
            if len(vals) > 1:
                assert g.std[k] == pytest.approx(np.std(vals, ddof=1), rel=1e-12)
            else:
                assert math.isnan(g.std[k])
    by = {(g.scenario, g.controller): g for g in table.groups}
    assert by[('S3', 'ftsmc')].ranks['rmse'] == 1 and by[('S3', 'pid')].ranks['rmse'] == 2
    assert by[('S0', 'pid')].ranks['rmse'] == 1 and by[('S0', 'ftsmc')].ranks['rmse'] == 2
    assert by[('S3', 'pid')].ranks['st1'] == 2  # NaN mean ranks last
    assert set(by[('S0', 'pid')].ranks) == set(RANK_DIRECTIONS)
    assert json.loads(json.dumps(table.to_dict(), allow_nan=False))['rank_directions']['rmse'] == 'lower is better'


def test_rank_values_competition_ranking():
    assert rank_values([0.3, 0.1, 0.3, math.nan, 0.2]) == [3, 1, 3, 5, 2]
    assert rank_values([0.3, 0.1, math.nan, math.nan]) == [2, 1, 3, 3]
    assert rank_values([1.0, 2.0], 'higher') == [2, 1]


def test_run_row_takes_the_mean_over_followers_or_one_follower_and_the_run_sync():
    score = score_trace(_synthetic_trace(CFG_SAT), ScoreSettings(eps=0.05, t_w=0.1, t_d=0.2))
    row = run_row(score)
    assert row.follower is None
    assert row.values['rmse'] == pytest.approx(np.mean([s.rmse for s in score.followers.values()]), rel=1e-15)
    assert row.values['rmse'] == pytest.approx(score.mean['rmse'], rel=1e-15)
    assert row.values['sync_rms'] == score.sync.rms_error
    assert row.values['events'] == 80.0 and row.seed == '5' and row.controller == 'etasmc'
    one = run_row(score, follower=2)
    assert one.follower == 2 and one.values['rmse'] == score.followers[2].rmse
    assert one.values['saturation_share'] == score.details[2].saturation_share
    assert set(PRIMARY_KEYS) <= set(row.values)
