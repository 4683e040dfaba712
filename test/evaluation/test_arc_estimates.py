"""ARC estimates against the truth, clamp times and the bulk-modulus bound use, on synthetic signals."""
from __future__ import annotations

import numpy as np

from hydro_sync_nodes.evaluation.scoring.arc_estimates import ArcTruth, arc_estimates, arc_truth, intervals
from hydro_sync_nodes.evaluation.scoring.trace import FollowerTrace, RunTrace

JOINTS = ('swing', 'boom', 'stick')
TRUTH = ArcTruth(payload=20.0, beta_e=2.7e8, lumped_torque=0.0, beta_bounds=(1e8, 5e8), p_r=0.0, p_s=6.9e6)


def _trace(beta: np.ndarray, p1_swing: np.ndarray, dt: float = 0.01) -> RunTrace:
    k = len(beta)
    t = np.arange(k) * dt
    names = (['theta_hat/m_L'] + [f'theta_hat/T_n/{j}' for j in JOINTS] + ['theta_hat/beta_e', 'theta_o_hat/m_L']
             + [f'theta_o_hat/T_n/{j}' for j in JOINTS])
    diag = np.zeros((k, len(names)))
    diag[:, 0] = np.linspace(0.0, 19.0, k)
    diag[:, names.index('theta_hat/beta_e')] = beta
    diag[:, names.index('theta_o_hat/m_L')] = 19.5
    diag[:, names.index('theta_hat/T_n/boom')] = -5.0
    inames = [f'p{c}/{j}' for c in (1, 2) for j in JOINTS]
    internals = np.full((k, 6), 3e6)
    internals[:, 0] = p1_swing
    f = FollowerTrace(joint_names=JOINTS, position=np.zeros((k, 3)), velocity=np.zeros((k, 3)),
                      command=np.zeros((k, 3)), applied_input=np.zeros((k, 3)), diagnostic_names=tuple(names),
                      diagnostics=diag, internal_names=tuple(inames), internals=internals)
    return RunTrace(t=t, reference=np.zeros((k, 3)), followers=[f], metadata={})


def test_intervals_are_the_maximal_runs() -> None:
    t = np.arange(10) * 0.5
    mask = np.array([1, 1, 0, 0, 1, 0, 1, 1, 1, 0], dtype=bool)
    assert intervals(t, mask) == [(0.0, 0.5), (2.0, 2.0), (3.0, 4.0)]
    assert intervals(t, np.zeros(10, dtype=bool)) == []


def test_bound_switches_times_and_their_share_inside_clamps() -> None:
    beta = np.full(300, 2.7e8)
    beta[10:20] = 5e8           # upper, 0.1 s, no clamp near
    beta[30:40] = 1e8           # lower: a switch
    beta[50:60] = 5e8           # upper again: a second switch
    beta[200:230] = 1e8         # lower, inside the clamp below: a third switch
    p1 = np.full(300, 3e6)
    p1[195:240] = 0.0           # the swing forward chamber on the 0 Pa clamp, 0.45 s
    est = arc_estimates(_trace(beta, p1), TRUTH)
    assert est.beta_switches == 3
    assert np.allclose(est.beta_time_at, (0.4, 0.2))
    assert [iv[2] for iv in est.beta_bound_intervals] == ['upper', 'lower', 'upper', 'lower']
    assert np.isclose(est.clamp_time['p1/swing'][0], 0.45) and est.clamp_time['p1/swing'][1] == 0.0
    assert est.clamp_time['p2/stick'] == (0.0, 0.0)
    assert est.clamp_intervals == [(1.95, 2.39, 'p1/swing')]
    assert np.isclose(est.beta_bound_in_clamp, 30 / 60)


def test_estimates_are_reported_at_1_s_the_end_and_over_the_last_second() -> None:
    est = {e.name: e for e in arc_estimates(_trace(np.full(300, 2.7e8), np.full(300, 3e6)), TRUTH).estimates}
    m = est['controller m_L [kg]']
    assert m.true == 20.0 and np.isclose(m.final, 19.0) and np.isclose(m.at_1s, 19.0 * 100 / 299)
    assert m.last_min < m.last_mean < m.last_max == m.final
    assert est['controller T_n/boom [N m]'].final == -5.0 and est['controller T_n/boom [N m]'].true == 0.0
    assert est['observer m_L [kg]'].last_mean == 19.5
    assert est['controller beta_e [Pa]'].true == 2.7e8


def test_truth_comes_from_the_resolved_scenario() -> None:
    resolved = {'plant': {'params': {'payload': 12.0, 'damping': [0.0, 0.0, 0.0]}}, 'disturbance': {'kind': 'none'},
                'controller': {'name': 'arc', 'params': {'theta_max': [50, 500, 500, 500, 4e8]}}}
    truth = arc_truth(resolved)
    assert truth.payload == 12.0 and truth.beta_e == 2.7148e8 and truth.lumped_torque == 0.0
    assert truth.beta_bounds == (1e8, 4e8)
    resolved['plant']['params']['coulomb'] = [0.0, 3.0, 0.0]
    assert arc_truth(resolved).lumped_torque is None
