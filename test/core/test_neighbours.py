"""A follower's estimate of its neighbours' accelerations from their shared velocities."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.neighbours import NeighbourAcceleration, NeighbourAccelerationSpec

DT = 1e-3


def _estimator(estimate: str = 'filtered_difference', tau: float = 0.02) -> NeighbourAcceleration:
    return NeighbourAcceleration(NeighbourAccelerationSpec(estimate, tau), DT, (1, 2), 1)


def test_filtered_difference_follows_a_sinusoid_with_the_filter_lag():
    est = _estimator(tau=0.02)
    t = np.arange(8000) * DT
    out = np.array([est.update(1, k, np.array([math.cos(tk)]))[0] for k, tk in enumerate(t)])
    true = -np.sin(t)
    # a first-order lag of T = 0.02 s on a 1 rad/s signal: error about T (plus the half-step of the difference)
    assert np.abs(out[2000:] - true[2000:]).max() < 0.025
    assert out[0] == 0.0  # nothing to difference yet


def test_filtered_difference_is_exactly_the_discrete_low_pass():
    est = _estimator(tau=0.05)
    v = [0.0, 0.1, 0.3, 0.3]
    got = [float(est.update(2, k, np.array([x]))[0]) for k, x in enumerate(v)]
    g = DT / (0.05 + DT)
    a1 = 0.0 + g * ((0.1 - 0.0) / DT - 0.0)
    a2 = a1 + g * ((0.3 - 0.1) / DT - a1)
    a3 = a2 + g * ((0.3 - 0.3) / DT - a2)
    assert got == [0.0, a1, a2, a3]


def test_a_repeated_or_late_sample_holds_and_a_gap_uses_its_length():
    est = _estimator(tau=0.05)
    est.update(1, 0, np.array([0.0]))
    a = est.update(1, 1, np.array([0.01]))[0]
    assert est.update(1, 1, np.array([0.01]))[0] == a  # the same step again (keep-last delivery)
    assert est.update(1, 0, np.array([5.0]))[0] == a  # an older one
    h = 4 * DT
    g = h / (0.05 + h)
    assert est.update(1, 5, np.array([0.05]))[0] == pytest.approx(a + g * ((0.05 - 0.01) / h - a), rel=1e-15)


def test_each_neighbour_has_its_own_estimate_and_reset_forgets_them():
    est = _estimator()
    est.update(1, 0, np.array([0.0]))
    est.update(2, 0, np.array([0.0]))
    assert est.update(1, 1, np.array([1e-3]))[0] != 0.0
    assert est.update(2, 1, np.array([0.0]))[0] == 0.0
    est.reset()
    assert est.update(1, 2, np.array([1.0]))[0] == 0.0


def test_zero_estimate_is_zero_for_one_run_and_for_lanes():
    est = _estimator('zero')
    assert est.update(1, 0, np.array([3.0]))[0] == 0.0
    assert est.update(1, 1, np.full((1, 4), 7.0)).tolist() == [[0.0] * 4]


def test_lanes_give_each_lane_the_bits_of_its_run_alone():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(200, 1, 5))
    lanes = _estimator()
    alone = [_estimator() for _ in range(5)]
    for k in range(200):
        got = lanes.update(1, k, v[k])
        for b in range(5):
            assert got[:, b].tobytes() == alone[b].update(1, k, v[k][:, b]).tobytes()


@pytest.mark.parametrize(('spec', 'match'), [(('median', 0.02), 'estimate'), (('zero', 0.0), 'time_constant'),
                                             (('zero', math.inf), 'time_constant')])
def test_a_bad_spec_is_one_line(spec, match):
    with pytest.raises(ConfigError, match=f'neighbour_acceleration.{match}'):
        NeighbourAccelerationSpec(*spec).validate()
