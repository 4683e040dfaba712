"""Every position-stage law drives the nominal normalized cylinder onto the leader (spec 3.2, 3.3, 4)."""
from __future__ import annotations

import numpy as np
import pytest

CHAIN_ADJ = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])  # spec 1.1 chain preset, B = diag(1, 0, 0)
TOLERANCE = 0.01  # spec 3.1: steady-state error < 1 cm

CASES = [
    ('ftsmc', None),
    ('ftsmc', {'use_do': True}),
    ('ftsmc', {'switch': 'sign'}),
    ('smc', None),
    ('smc', {'pure_switching': True}),
    ('etasmc', None),
    ('asmc', None),
    ('pid', {'feedforward': True}),
    ('fixed_time_smc', None),
    ('dobc', None),
]


@pytest.mark.parametrize(('name', 'params'), CASES, ids=[f'{n}-{p}' if p else n for n, p in CASES])
def test_controller_drives_nominal_cylinder_within_one_centimetre(position_loop, name, params) -> None:
    run = position_loop(name, params, horizon=10.0)
    late = run.t >= 9.0
    assert np.all(np.isfinite(run.u))
    assert np.abs(run.error[late]).max() < TOLERANCE
    # the start really is 0.2 away: the law had to do the work
    assert np.abs(run.error[0]).max() > 0.1


def test_pid_default_gains_leave_the_residual_its_sensitivity_predicts(position_loop) -> None:
    # spec 4.3 PID without feedforward on 1/(s^2 + 0.5 s) tracking sin t: |S(j1)| = 1/|1 + C P|
    kp, ki, kd = 40.0, 10.0, 12.0
    jw = 1j
    c = kp + ki / jw + kd * jw
    p = 1.0 / (jw * jw + 0.5 * jw)
    predicted = abs(1.0 / (1.0 + c * p))
    run = position_loop('pid', None, horizon=20.0)
    late = run.t >= 15.0
    amplitude = np.abs(run.error[late]).max()
    assert predicted == pytest.approx(0.0286, abs=5e-4)
    assert amplitude == pytest.approx(predicted, rel=0.05)


@pytest.mark.parametrize('name', ['smc', 'asmc', 'dobc', 'pid', 'fixed_time_smc', 'etasmc'])
def test_baselines_in_consensus_mode_track_without_leader_access(position_loop, name) -> None:
    params = {'error': 'consensus'}
    if name == 'pid':
        params['feedforward'] = True
    run = position_loop(name, params, horizon=10.0, adjacency=CHAIN_ADJ, pinning=(1.0, 0.0, 0.0))
    late = run.t >= 9.0
    assert np.abs(run.error[late]).max() < 5 * TOLERANCE


def test_ftsmc_synchronizes_a_chain_with_one_pinned_follower(position_loop) -> None:
    run = position_loop('ftsmc', None, horizon=10.0, adjacency=CHAIN_ADJ, pinning=(1.0, 0.0, 0.0))
    late = run.t >= 9.0
    assert np.abs(run.error[late]).max() < TOLERANCE


def test_ftsmc_rejects_a_constant_disturbance_with_its_adaptive_gain(position_loop) -> None:
    run = position_loop('ftsmc', {'sigma_a': 0.0}, horizon=10.0, disturbance=lambda t: 1.0 if t >= 3.0 else 0.0,
                        keep_diagnostics=True)
    late = run.t >= 8.0
    assert np.abs(run.error[late]).max() < TOLERANCE
    k1 = [row[0]['K1_hat'] for row in run.diagnostics]
    assert k1[-1] > k1[2999]  # the gain grew after the disturbance appeared
    assert all(0.0 <= k <= 20.0 for k in k1)
