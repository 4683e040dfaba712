"""A representative part of the topology study: the laws stay smooth on partially pinned graphs.

The whole grid (1,092 runs and the runs without estimators) is ``make study`` (docs/topology_study.md); here a chain pinned at one
end and a star pinned at its hub, with FTSMC and DOBC (a baseline in consensus mode).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.evaluation.scoring.smoothness import LIMITS, smoothness
from hydro_sync_nodes.evaluation.campaigns.topology_study import StudyCase, case_scenario, render, run_study


@pytest.fixture(scope='module')
def rows():
    cases = [StudyCase(topology, 5, pinning, controller, 'steps', 'none')
             for topology, pinning in (('chain', 'first'), ('star', 'hub')) for controller in ('ftsmc', 'dobc')]
    return run_study(cases, jobs=1)


def test_every_law_stays_finite_and_smooth_on_a_chain_and_a_star(rows):
    for r in rows:
        assert r['status'] == 'completed', r['name']
        assert max(r['tv_ratio']) <= LIMITS['tv_ratio'], (r['name'], r['tv_ratio'])
        assert max(r['envelope_ratio']) <= LIMITS['envelope_ratio'], (r['name'], r['envelope_ratio'])


def test_ftsmc_settles_every_follower_of_the_star_before_the_disturbances(rows):
    star = next(r for r in rows if r['name'] == 'star5-hub-ftsmc-steps')
    assert all(math.isfinite(v) for v in star['st1']) and star['passed']


def test_the_report_lists_every_run_with_its_failed_rules(rows):
    text = render(rows, command='test')
    assert f'{sum(r["passed"] for r in rows)} of {len(rows)} runs pass every rule' in text
    for r in rows:
        assert f'| {r["name"]} | {"pass" if r["passed"] else "FAIL"} |' in text


def test_the_five_chain_no_longer_amplifies_switching_along_the_chain():
    """FTSMC on a chain of five pinned at follower 1, sin t leader, S0's steps (8 s): sharing the
    commanded acceleration made follower 5's TV(u) 68 times follower 1's."""
    sc = case_scenario(StudyCase('chain', 5, 'first', 'ftsmc', 'steps', 'none'), duration=8.0)
    log = simulate(sc)
    check = smoothness(log, sc.topology.pinning, 0.025, 1.0, 4.0)
    tv = [f.tv for f in check.followers]
    assert max(tv) / tv[0] <= LIMITS['tv_ratio'], tv
    assert max(float(np.abs(f.applied_input).max()) for f in log.followers) < 10.0


def test_the_grid_holds_the_random_graph_once_and_the_runs_without_estimators():
    from hydro_sync_nodes.evaluation.campaigns.topology_study import RANDOM_SIZE, random_graph, study_cases

    a = random_graph()
    assert np.array_equal(a, a.T) and not np.diag(a).any()
    reach, frontier = {0}, [0]  # connected
    while frontier:
        frontier = [int(j) for i in frontier for j in np.flatnonzero(a[i]) if int(j) not in reach]
        reach.update(frontier)
    assert len(reach) == RANDOM_SIZE
    cases = study_cases(before=True)
    assert {c.n for c in cases if c.topology == 'random'} == {RANDOM_SIZE}
    assert {c.n for c in cases if c.topology == 'chain'} == {3, 5, 10, 20}
    off = [c for c in cases if c.estimator == 'off']
    assert off and all(c.pinning != 'all' and c.disturbance == 'steps' and c.nonideal == 'none' for c in off)


def test_the_tracking_rule_compares_each_run_with_its_graph_all_pinned():
    from hydro_sync_nodes.evaluation.campaigns.topology_study import apply_tracking_rule

    def row(pinning, rmse, estimator='auto'):
        case = StudyCase('chain', 3, pinning, 'pid', 'steps', 'none', estimator)
        return {**case.__dict__, 'name': case.name, 'passed': True, 'failures': [], 'recovery_rmse': rmse}

    rows = apply_tracking_rule([row('all', [0.01, 0.02, 0.01]), row('first', [0.02, 0.039, 0.03]),
                                row('first', [0.1, 0.2, 0.3], 'off'), row('hub', [0.01, 0.05, 0.01])])
    assert [r['passed'] for r in rows] == [True, True, False, False]
    assert rows[1]['tracking_ratio'] == pytest.approx(1.95) and rows[2]['tracking_ratio'] == pytest.approx(15.0)
    assert rows[3]['failures'] == ['tracking: worst recovery RMSE 2.5x the all-pinned worst']


def test_the_packaged_base_scenario_is_s0_and_the_nonidealities_of_s3():
    from pathlib import Path

    from hydro_sync_nodes.engine.scenario import _load_with_bases
    from hydro_sync_nodes.engine.yamlio import load_yaml_file
    from hydro_sync_nodes.evaluation.campaigns.topology_study import STUDY_BASE

    scenarios = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'
    packaged = load_yaml_file(STUDY_BASE)
    s0 = _load_with_bases(scenarios / 's0_step_disturbances.yaml')
    s0.pop('topology')
    assert packaged == {'scenario': s0, 'nonideal_s3': _load_with_bases(scenarios / 's3_nonideal.yaml')['nonideal']}
