"""The finite-time reaching check (spec 3.4) on synthetic signals and on runs with neighbours and disturbances."""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from hydro_sync_nodes.engine.scenario import _load_with_bases, scenario_from_dict
from hydro_sync_nodes.engine.simulate import simulate
from hydro_sync_nodes.evaluation.scoring.finite_time import entry_index, reaching_bound, reaching_checks
from hydro_sync_nodes.evaluation.scoring.score import scenario_config, score_trace, ScoreSettings
from hydro_sync_nodes.evaluation.scoring.trace import trace_from_runlog

S0 = Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 's0_step_disturbances.yaml'
K1_TANH = 1.2 * math.tanh(1.0)  # FTSMC's K1_0 with the tanh switch, outside the layer
K2 = 5.0


def test_entry_index_is_the_first_step_after_which_s_stays_inside():
    s = np.array([2.0, 1.0, 0.01, 0.5, 0.01, 0.0, -0.01, 0.3])
    assert entry_index(s, 0.02, 0, 7) == 4  # inside from step 4 up to step 6 (the 0.3 at 7 is after t_d)
    assert entry_index(s, 0.02, 0, 8) == 8  # leaves again at 7: never stays
    assert entry_index(np.zeros(5), 0.02, 1, 5) == 1


def test_reaching_bound_formula():
    assert reaching_bound(1.0, 0.5, 5.0) == pytest.approx(math.log1p(5.0 * 1.0 / 0.5) / 5.0)
    assert reaching_bound(-1.0, 0.5, 0.0) == pytest.approx(2.0)
    assert reaching_bound(1.0, 0.0, 5.0) == math.inf and reaching_bound(1.0, -0.3, 5.0) == math.inf
    assert reaching_bound(0.0, 0.5, 5.0) == 0.0


def _run(**changes):
    d = copy.deepcopy(_load_with_bases(S0))
    d.update(duration=3.5, **changes)
    log = simulate(scenario_from_dict(d, 'finite-time test'))
    trace = trace_from_runlog(log)
    return trace, reaching_checks(trace, scenario_config(trace), 3.0)


def test_a_lone_follower_without_disturbance_has_no_residual_and_reaches_within_its_bound():
    trace, checks = _run(topology={'preset': 'chain', 'n': 1, 'pinned': 'all'},
                         plant={'kind': 'normalized_cylinder', 'params': {'mass': 1.0, 'damping': 0.5, 'b_u': 1.0},
                                'initial_positions': [0.2]})
    c = checks[1]
    assert c.reaching_residual < 1e-9
    assert c.reaching_bound == pytest.approx(c.reaching_bound_nominal, rel=1e-6)
    assert c.reaching_bound == pytest.approx(math.log1p(K2 * abs(c.s0) / (K1_TANH - c.reaching_residual)) / K2)
    assert 0.0 < c.reaching_time <= c.reaching_bound and not c.violated and not c.nominal_violated
    assert c.t0 == pytest.approx(0.0)  # no neighbours: informed from the first step


def test_a_disturbance_during_reaching_enters_the_residual_and_widens_the_bound():
    trace, checks = _run(topology={'preset': 'chain', 'n': 1, 'pinned': 'all'},
                         plant={'kind': 'normalized_cylinder', 'params': {'mass': 1.0, 'damping': 0.5, 'b_u': 1.0},
                                'initial_positions': [0.2]},
                         disturbance={'kind': 'steps', 'times': [0.0], 'levels': [0.0, 0.3]})
    c = checks[1]
    assert c.reaching_residual == pytest.approx(0.3, rel=1e-6)  # d / m with d_i = 1
    assert c.reaching_bound == pytest.approx(math.log1p(K2 * abs(c.s0) / (K1_TANH - 0.3)) / K2, rel=1e-6)
    assert c.reaching_bound > c.reaching_bound_nominal
    assert c.reaching_time <= c.reaching_bound and not c.violated


def test_with_neighbours_s0_is_taken_once_every_neighbour_has_sent_and_their_mismatch_is_residual():
    trace, checks = _run()  # S0: three followers, all-to-all, all pinned, neighbours' data from step 1
    for i, c in checks.items():
        assert c.t0 == pytest.approx(0.001)
        f = trace.followers[i - 1]
        assert c.s0 == f.diagnostics[1, f.diagnostic_names.index('s/cylinder')]
        # the neighbours accelerate far from the leader's a_0 while they converge: no guarantee
        assert c.reaching_residual > K1_TANH and c.reaching_bound == math.inf and not c.violated
        # the bound as stated (no residual) is exceeded: the violation is shown
        assert c.reaching_time > c.reaching_bound_nominal and c.nominal_violated
    score = score_trace(trace, ScoreSettings(t_d=3.0))
    d = score.to_dict()['followers']['1']
    assert d['reaching_nominal_violated'] is True and d['reaching_bound'] is None and d['reaching_time'] > 0
