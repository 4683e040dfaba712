"""core/exact.py: fixed-order products and solves, and math functions per element."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hydro_sync_nodes.core import exact


def test_elementwise_functions_are_the_c_library_per_element():
    x = np.random.default_rng(0).uniform(-20.0, 20.0, (50, 3))
    for fn, ref in ((exact.sin, math.sin), (exact.cos, math.cos), (exact.tanh, math.tanh)):
        out = fn(x)
        assert out.shape == x.shape
        assert out.tolist() == [[ref(v) for v in row] for row in x.tolist()]


def test_dot_and_matvec_sum_left_to_right_whatever_the_layout():
    rng = np.random.default_rng(1)
    for _ in range(200):
        m = rng.normal(size=(3, 3)) * 10.0 ** rng.integers(-5, 5, (3, 3))
        v = rng.normal(size=3)
        want = [(0.0 + r[0] * v[0]) + r[1] * v[1] + r[2] * v[2] for r in m.tolist()]
        assert exact.matvec(m, v).tolist() == want
        assert exact.matvec(np.asfortranarray(m), v).tolist() == want
        assert exact.matvec(m.T.copy().T, v.tolist()).tolist() == want
        assert exact.dot(m[0], v) == want[0]
        np.testing.assert_allclose(exact.matvec(m, v), m @ v, rtol=1e-12, atol=1e-12 * np.abs(m).max())


def test_total_is_a_plain_left_to_right_sum():
    values = [1e16, 1.0, -1e16, 1.0]
    assert exact.total(values) == ((1e16 + 1.0) - 1e16) + 1.0 == 1.0
    assert exact.total([]) == 0.0


@pytest.mark.parametrize('n', [1, 2, 3, 5])
def test_solve_matches_numpy_on_well_conditioned_systems(n):
    rng = np.random.default_rng(n)
    for _ in range(100):
        a = rng.normal(size=(n, n))
        m = a @ a.T + n * np.eye(n)  # symmetric positive definite, like a mass matrix
        b = rng.normal(size=n)
        x = exact.solve(m, b)
        np.testing.assert_allclose(x, np.linalg.solve(m, b), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(exact.matvec(m, x), b, rtol=1e-10, atol=1e-12)


def test_solve_pivots_and_refuses_a_singular_matrix():
    np.testing.assert_allclose(exact.solve([[0.0, 1.0], [2.0, 0.0]], [3.0, 4.0]), [2.0, 3.0])
    with pytest.raises(np.linalg.LinAlgError):
        exact.solve([[1.0, 2.0], [2.0, 4.0]], [1.0, 1.0])
    with pytest.raises(ValueError, match='square'):
        exact.solve([[1.0, 2.0]], [1.0])
    assert np.isnan(exact.solve([[1.0, 0.0], [0.0, 1.0]], [math.nan, 1.0])[0])
