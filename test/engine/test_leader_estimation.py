"""Leader estimation: followers the leader does not reach follow it through their neighbours' estimates."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.leader_estimator import LeaderEstimator, LeaderEstimatorSpec
from hydro_sync_nodes.core.types import AgentState, LeaderSample, LocalGraph
from hydro_sync_nodes.engine.batch import simulate_batch
from hydro_sync_nodes.engine.scenario import scenario_from_dict
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.evaluation.scoring.leader_estimation import estimator_convergence
from hydro_sync_nodes.evaluation.campaigns.topology_study import StudyCase, case_scenario
from hydro_sync_nodes.evaluation.scoring.trace import trace_from_runlog

ARRAYS = ('measured_position', 'measured_velocity', 'command', 'diagnostics', 'true_position', 'true_velocity',
          'applied_input', 'internals')


def recovery_rmse(log, t_d: float) -> list[float]:
    s = int(round(t_d / log.dt))
    ref = log.reference_position[s:, 0]
    return [float(np.sqrt(np.mean((f.true_position[s:, 0] - ref) ** 2))) for f in log.followers]


def with_mode(sc, mode: str):
    return sc.replace(leader_estimator=dataclasses.replace(sc.leader_estimator, mode=mode))


def test_a_neighbour_moving_at_constant_velocity_is_followed_exactly():
    est = LeaderEstimator(LeaderEstimatorSpec(), LocalGraph(index=1, neighbour_weights={0: 1.0}, pinning=0.0), 0.01)
    est.start(0, np.array([5.0]), np.array([0.0]))
    for k in range(1, 400):
        m = k - 1
        sent = AgentState(np.array([0.0]), np.array([0.0]), np.zeros(0), m, np.array([2.0 + 0.5 * m * 0.01]),
                          np.array([0.5]), 1)
        out = est.update(k, {0: sent}, None)
    assert out.position[0] == pytest.approx(2.0 + 0.5 * 399 * 0.01, abs=1e-9)
    assert out.velocity[0] == pytest.approx(0.5, abs=1e-9) and abs(out.acceleration[0]) < 1e-6


def test_with_nothing_to_refresh_from_the_estimate_runs_on_its_model_and_ages():
    est = LeaderEstimator(LeaderEstimatorSpec(), LocalGraph(index=1, neighbour_weights={0: 1.0}, pinning=1.0), 0.01)
    est.start(0, np.array([1.0]), np.array([2.0]))
    start_age = est.age
    assert est.stale and not est.informed  # the follower's own measurement rests on no leader sample
    out = est.update(1, {0: None}, None)
    out = est.update(2, {0: None}, None)
    assert est.age == start_age + 2 and out.position[0] == pytest.approx(1.04) and out.velocity[0] == 2.0
    est.update(3, {0: None}, LeaderSample(np.array([0.0]), np.array([0.0]), np.array([0.0])))
    assert est.age == 1 and est.informed and not est.stale


def test_an_uninformed_estimate_is_not_used_and_the_first_informed_one_is_the_leader_s_moved_along():
    spec = LeaderEstimatorSpec()
    est = LeaderEstimator(spec, LocalGraph(index=1, neighbour_weights={0: 1.0, 2: 1.0}, pinning=0.0), 0.01)
    est.start(0, np.array([5.0]), np.array([0.0]))
    uninformed = AgentState(np.zeros(1), np.zeros(1), np.zeros(0), 0, np.array([7.0]), np.array([3.0]), est.age)
    informed = AgentState(np.zeros(1), np.zeros(1), np.zeros(0), 0, np.array([1.0]), np.array([2.0]), 1)
    out = est.update(1, {0: informed, 2: uninformed}, None)
    assert out.position[0] == pytest.approx(1.02) and out.velocity[0] == 2.0 and est.age == 2
    assert out.acceleration[0] == 0.0  # the jump from 5 to the leader's estimate is not an acceleration


def test_an_estimate_older_than_stale_after_is_not_used_and_its_follower_goes_stale():
    spec = LeaderEstimatorSpec(stale_after=0.05)  # 5 steps of 0.01 s
    est = LeaderEstimator(spec, LocalGraph(index=1, neighbour_weights={0: 1.0, 2: 1.0}, pinning=0.0), 0.01)
    est.start(0, np.array([0.0]), np.array([0.0]))
    fresh = AgentState(np.zeros(1), np.zeros(1), np.zeros(0), 0, np.array([1.0]), np.array([0.0]), 1)
    old = AgentState(np.zeros(1), np.zeros(1), np.zeros(0), 0, np.array([9.0]), np.array([0.0]), 5)
    out = est.update(1, {0: fresh, 2: old}, None)
    assert out.position[0] == 1.0 and est.age == 2 and not est.stale  # the old one (age 6) is left out
    for k in range(2, 6):
        est.update(k, {0: None, 2: None}, None)
    assert est.age == 6 and est.stale


def test_the_feed_forward_acceleration_stays_within_the_leader_bound():
    est = LeaderEstimator(LeaderEstimatorSpec(), LocalGraph(index=1, neighbour_weights={0: 1.0}, pinning=0.0), 0.001,
                          acceleration_bound=(1.0,))
    est.start(0, np.array([0.0]), np.array([0.0]))
    still = AgentState(np.zeros(1), np.zeros(1), np.zeros(0), 0, np.array([0.0]), np.array([0.0]), 1)
    est.update(1, {0: still}, None)
    jump = AgentState(np.zeros(1), np.zeros(1), np.zeros(0), 1, np.array([0.0]), np.array([1.0]), 1)
    out = est.update(2, {0: jump}, None)
    assert out.acceleration[0] == 1.0 and est.acceleration[0] > 100.0  # the internal estimate is not clipped


@pytest.mark.parametrize('kind, n, law', [('chain', 5, 'ftsmc'), ('ring', 5, 'ftsmc'), ('chain', 5, 'pid'),
                                          ('star', 5, 'dobc')])
def test_every_follower_of_a_partially_pinned_graph_tracks_as_if_all_were_pinned(kind, n, law):
    """The topology study's tracking rule: each follower's recovery RMSE within 2x the worst follower's on
    the same graph with every follower pinned; without estimators the far followers fail it."""
    pinned = 'hub' if kind == 'star' else 'first'
    partial = case_scenario(StudyCase(kind, n, pinned, law, 'steps', 'none'), duration=8.0)
    assert partial.estimates_leader
    all_pinned = case_scenario(StudyCase(kind, n, 'all', law, 'steps', 'none'), duration=8.0)
    assert not all_pinned.estimates_leader
    limit = 2.0 * max(recovery_rmse(simulate(all_pinned), 4.0))
    assert max(recovery_rmse(simulate(partial), 4.0)) <= limit
    if kind == 'chain':
        assert max(recovery_rmse(simulate(with_mode(partial, 'off')), 4.0)) > 5 * limit


def test_all_pinned_runs_are_unchanged_and_on_changes_only_the_shared_estimate(s0_dict):
    """S0 (every follower pinned): auto leaves the estimators off, so the run is today's; ``on`` adds
    the estimates to shared_state and changes nothing else (a pinned follower's law tracks the leader)."""
    sc = scenario_from_dict({**s0_dict, 'duration': 1.0})
    assert not sc.estimates_leader
    off, auto, on = simulate(with_mode(sc, 'off')), simulate(sc), simulate(with_mode(sc, 'on'))
    for a, b, c in zip(off.followers, auto.followers, on.followers):
        assert b.leader_estimate_position is None and c.leader_estimate_position is not None
        for name in ARRAYS:
            assert np.array_equal(getattr(a, name), getattr(b, name)) and np.array_equal(getattr(a, name), getattr(c, name))


def test_lanes_of_a_partially_pinned_chain_equal_their_runs_alone():
    cases = [case_scenario(StudyCase('chain', 4, 'first', 'ftsmc', d, nonideal), duration=0.5, seed=s)
             for s, d, nonideal in ((1, 'steps', 'none'), (2, 'continuous', 'none'))]
    for lane, sc in zip(simulate_batch(cases), cases):
        alone = simulate(sc)
        for fl, fa in zip(lane.followers, alone.followers):
            for name in ARRAYS + ('leader_estimate_position', 'leader_estimate_velocity'):
                assert np.array_equal(getattr(fl, name), getattr(fa, name)), name


def test_estimates_converge_within_their_bound_and_stay_close_with_lost_and_late_messages():
    sc = case_scenario(StudyCase('chain', 5, 'first', 'ftsmc', 'steps', 'none'), duration=6.0)
    conv = estimator_convergence(trace_from_runlog(simulate(sc)))
    assert len(conv) == 5
    for c in conv.values():
        assert math.isfinite(c.bound) and c.time <= c.bound and c.error_after <= c.tolerance
    data = sc.resolved()
    data['links'] = [{'from': i, 'to': i + 1, 'drop': 0.2, 'delay_steps': 3} for i in range(1, 5)]
    faulty = scenario_from_dict(data)
    log = simulate(faulty)
    s = int(round(4.0 / sc.dt))
    worst = max(float(np.abs(f.leader_estimate_position[s:, 0] - log.reference_position[s:, 0]).max())
                for f in log.followers)
    assert worst < 2e-3


def test_a_bad_leader_estimator_section_is_named(s0_dict):
    with pytest.raises(ConfigError, match=r"leader_estimator: unknown key 'gian' \(did you mean 'gain'\?\)"):
        scenario_from_dict({**s0_dict, 'leader_estimator': {'gian': 1.0}})
    with pytest.raises(ConfigError, match='leader_estimator.mode'):
        scenario_from_dict({**s0_dict, 'leader_estimator': {'mode': 'sometimes'}})
    with pytest.raises(ConfigError, match='leader_estimator.gain'):
        scenario_from_dict({**s0_dict, 'leader_estimator': {'gain': 1.5}})


def test_followers_cut_off_from_the_leader_hold_their_arms_say_so_and_resume():
    """Chain 1-2-3-4 pinned at 1; follower 3 hears nothing from 2 for a second. Followers 3 and 4 still
    hear each other, but the age of their estimates grows, so they do not keep refreshing each other:
    after ``stale_after`` each holds its arm (valve centred), the run ends degraded, and once 2 is
    heard again they track as before."""
    sc = case_scenario(StudyCase('chain', 4, 'first', 'ftsmc', 'steps', 'none'), duration=6.0)
    data = sc.resolved()
    data['links'] = [{'from': 2, 'to': 3, 'outages': [[2.0, 3.0]]}]
    log = simulate(scenario_from_dict(data))
    status = log.metadata['status']
    assert status.startswith('degraded: ') and 'follower 3: leader estimate not refreshed' in status
    assert 'follower 4: leader estimate not refreshed' in status and 'follower 2' not in status
    limit = int(round(sc.leader_estimator.stale_after / sc.dt))
    for i in (2, 3):
        f = log.followers[i]
        stale = np.flatnonzero(f.leader_estimate_age > limit)
        assert stale[:i + 1].tolist() == list(range(i + 1)) and stale[i + 1] > 1000  # the start-up, then the cut
        stale = stale[i + 1:]
        assert 2000 + limit - 5 <= stale[0] <= 2000 + limit + i and stale[-1] < 3000 + i
        assert np.all(f.command[stale] == 0.0)  # held, not chasing the stale estimate
    assert max(recovery_rmse(log, 4.0)) <= 2.0 * max(recovery_rmse(simulate(sc), 4.0))


def test_the_convergence_watch_gives_the_same_record_streamed_in_any_order_as_from_arrays():
    from hydro_sync_nodes.core.metrics.leader_estimation import ConvergenceWatch

    rng = np.random.default_rng(3)
    K, n = 200, 3
    ref_p, ref_v = rng.normal(size=(K, 2)), rng.normal(size=(K, 2))
    est_p = [ref_p + np.where(np.arange(K)[:, None] < 50 * (i + 1), 0.1, 1e-4) for i in range(n)]
    est_v = [ref_v + 0.01 * i for i in range(n)]
    whole = ConvergenceWatch(n, 1e-3)
    whole.feed_arrays(ref_p, ref_v, est_p, est_v)
    streamed = ConvergenceWatch(n, 1e-3)
    events = [(k, -1) for k in range(K)] + [(k, i) for k in range(K) for i in range(n)]
    for j in rng.permutation(len(events)):
        k, i = events[j]
        if i < 0:
            streamed.reference(k, ref_p[k], ref_v[k])
        else:
            streamed.estimate(i, k, est_p[i][k], est_v[i][k])
    assert streamed.times(0.01, K) == whole.times(0.01, K) == [0.5, 1.0, 1.5]
    assert streamed.initial == whole.initial


def test_score_prints_each_follower_s_estimate_convergence_against_its_bound(tmp_path):
    import subprocess
    import sys

    from hydro_sync_nodes.bag import write_run

    sc = case_scenario(StudyCase('chain', 3, 'first', 'pid', 'steps', 'none'), duration=1.0)
    write_run(simulate(sc), tmp_path / 'run')
    out = subprocess.run([sys.executable, '-m', 'hydro_sync_nodes.cli.main', 'score', str(tmp_path / 'run')],
                         capture_output=True, text=True, check=True).stdout
    for i in (1, 2, 3):
        assert f'follower {i} leader estimate within 0.001: from t = ' in out and '(within)' in out
