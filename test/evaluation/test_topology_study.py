"""A representative part of the topology study: the laws stay smooth on partially pinned graphs.

The whole grid (756 runs) is ``make study`` (docs/topology_study.md); here a chain pinned at one
end and a star pinned at its hub, with FTSMC and DOBC (a baseline in consensus mode).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.evaluation.smoothness import LIMITS, smoothness
from hydro_sync_nodes.evaluation.topology_study import StudyCase, case_scenario, render, run_study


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
