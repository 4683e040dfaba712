"""Every lane function equals its float path element by element, on any CPU.

A batch lane equals its run alone only if each lane helper gives, for every element, the bits
the one-run path gives for that float. The inputs are 100,000 random values over many decades
plus the edge cases (zeros, subnormals, 1, the largest floats, inf, NaN); the exponents are
those the control laws use. The checker itself is shown to catch numpy's SIMD kernels
(``test_checker_catches_*``): code that called them in the lane path would fail here on a CPU
where they differ from the C library, whatever CPU the suite runs on.
"""
from __future__ import annotations

import math
import sys
from collections.abc import Callable

import numpy as np
import pytest

from hydro_sync_nodes.core import lanes
from hydro_sync_nodes.core.controllers.common import make_switch, sig_f
from hydro_sync_nodes.core.controllers.fixed_time_smc import FixedTimeSmcParams
from hydro_sync_nodes.core.controllers.ftsmc import FtsmcParams, fractional_term

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

N_RANDOM = 100_000

EDGES = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-310, 1e-300, 1e-200, 1e-30, 1e-16,
                  np.nextafter(1.0, 0.0), 1.0, np.nextafter(1.0, 2.0), 0.5, 2.0, math.e, math.pi, 1e16, 1e150,
                  1e300, sys.float_info.max, math.inf, math.nan])

LAW_EXPONENTS = sorted({FtsmcParams().gamma, FixedTimeSmcParams().alpha, FixedTimeSmcParams().beta,
                        0.3, 0.5, 0.6, 0.7, 0.9, 1.5, 2.0, 2.5, 1.0 / 3.0, 1.0, 0.0})
"""The laws' default exponents, the ranges they accept (FTSMC gamma and fixed-time alpha in
(0, 1), beta > 1) and the exponents numpy would replace by other functions (0.5, 2, 1, 0)."""


def _random(n: int = N_RANDOM, seed: int = 0) -> np.ndarray:
    """Signed values from 1e-12 to 1e12 (log-uniform) and a dense share in [-3, 3]."""
    rng = np.random.default_rng(seed)
    wide = np.exp(rng.uniform(math.log(1e-12), math.log(1e12), n // 2)) * rng.choice([-1.0, 1.0], n // 2)
    return np.concatenate([wide, rng.uniform(-3.0, 3.0, n - n // 2), EDGES, -EDGES])


def _bits_differ(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.broadcast_arrays(np.asarray(a, float), np.asarray(b, float))
    both_nan = np.isnan(a) & np.isnan(b)
    return (a.view(np.int64) != b.view(np.int64)) & ~both_nan


def lane_mismatches(lane_fn: Callable[..., np.ndarray], float_fn: Callable[..., float], *args: np.ndarray) -> np.ndarray:
    """Indices where ``lane_fn`` of the arrays differs, in any bit, from ``float_fn`` of each element's floats."""
    args = np.broadcast_arrays(*[np.asarray(a, float) for a in args])
    lane = np.asarray(lane_fn(*args), float)
    assert lane.shape == args[0].shape
    alone = np.array([float(float_fn(*xs)) for xs in zip(*[a.ravel().tolist() for a in args])]).reshape(lane.shape)
    return np.flatnonzero(_bits_differ(lane, alone))


def assert_lanes_match(lane_fn, float_fn, *args) -> None:
    bad = lane_mismatches(lane_fn, float_fn, *args)
    if bad.size:
        flat = [np.broadcast_to(a, np.broadcast_shapes(*[np.shape(a) for a in args])).ravel() for a in args]
        first = bad[0]
        raise AssertionError(f'{bad.size} of {flat[0].size} elements differ from the float path, first at '
                             f'{[float(a[first]) for a in flat]}')


X = _random()
X_POS = np.abs(X)


# --------------------------------------------------------------------------- each lane helper


def test_tanh_equals_float_path():
    assert_lanes_match(lanes.tanh, lanes.tanh, X)


@pytest.mark.parametrize('p', LAW_EXPONENTS)
def test_power_with_a_law_exponent_equals_float_path(p):
    assert_lanes_match(lambda x: lanes.power(x, p), lambda x: lanes.power(x, p), X_POS)


def test_power_with_lane_exponents_equals_float_path():
    rng = np.random.default_rng(1)
    p = rng.choice(np.array(LAW_EXPONENTS + [0.55, 0.65, 1.2]), X_POS.size)
    assert_lanes_match(lanes.power, lanes.power, X_POS, p)
    assert_lanes_match(lanes.power, lanes.power, X_POS[:64].reshape(2, 32), p[:32])  # (joints, lanes) x lane gains


def test_power_of_floats_is_c_pow():
    finite = X_POS[np.isfinite(X_POS) & (X_POS < 1e100)]
    for p in LAW_EXPONENTS:
        assert all(lanes.power(x, p) == math.pow(x, p) for x in finite[:2000].tolist())
    assert lanes.power(1e300, 2.0) == math.inf and lanes.power(0.0, -1.0) == math.inf
    assert math.isnan(lanes.power(math.nan, 0.6)) and math.isnan(lanes.power(-1.0, 0.5))


def test_overflow_gives_inf_in_both_paths():
    big = np.array([1e200, 1e300, 2.0, math.inf])
    assert_lanes_match(lambda x: lanes.power(x, 1.5), lambda x: lanes.power(x, 1.5), big)
    assert lanes.power(big, 1.5)[1] == math.inf


@pytest.mark.parametrize('name', ['copysign', 'clip', 'where', 'maximum'])
def test_two_argument_helpers_equal_float_path(name):
    rng = np.random.default_rng(2)
    y = rng.permutation(X)
    if name == 'copysign':
        assert_lanes_match(lanes.copysign, lanes.copysign, X, y)
    elif name == 'clip':
        low, high = np.minimum(y, 0.3), np.maximum(y, 0.3)
        assert_lanes_match(lanes.clip, lanes.clip, X, low, high)
        assert_lanes_match(lambda x: lanes.clip(x, -1.0, 1.0), lambda x: lanes.clip(x, -1.0, 1.0), X)
    elif name == 'where':
        assert_lanes_match(lambda c, a, b: lanes.where(c > 0.0, a, b), lambda c, a, b: lanes.where(c > 0.0, a, b),
                           y, X, -X)
    else:
        assert_lanes_match(lambda a, b: lanes.maximum([a, b, 0.25]), lambda a, b: lanes.maximum([a, b, 0.25]), X, y)


@pytest.mark.parametrize('fn', [lanes.sign, lanes.nan_to_zero, lanes.value])
def test_one_argument_helpers_equal_float_path(fn):
    assert_lanes_match(fn, fn, X)


# --------------------------------------------------------------------------- the laws' building blocks


@pytest.mark.parametrize('kind', ['tanh', 'sat', 'sign'])
def test_switches_equal_float_path(kind):
    switch = make_switch(kind, 0.05)
    assert_lanes_match(switch, switch, X)


@pytest.mark.parametrize('p', [FixedTimeSmcParams().alpha, FixedTimeSmcParams().beta, 0.6, 0.8, 1.9])
def test_sig_equals_float_path(p):
    assert_lanes_match(lambda s: sig_f(s, p), lambda s: sig_f(s, p), X)


@pytest.mark.parametrize('part', [0, 1])
def test_ftsmc_fractional_term_equals_float_path(part):
    p = FtsmcParams()
    fn = lambda e: fractional_term(e, p.gamma, p.k_t)[part]  # noqa: E731
    assert_lanes_match(fn, fn, X)


# --------------------------------------------------------------------------- the checker has teeth


def _numpy_power(x, p):
    return np.power(x, p)


def test_checker_catches_a_numpy_composition_kernel():
    """``exp(p log x)`` in numpy, a vectorized power: off by an ulp or more for many inputs on every CPU."""
    x = X_POS[(X_POS > 1e-6) & (X_POS < 1e6)]
    bad = lane_mismatches(lambda a: np.exp(0.6 * np.log(a)), lambda a: math.pow(a, 0.6), x)
    assert bad.size > x.size // 100
    with pytest.raises(AssertionError, match='differ from the float path'):
        assert_lanes_match(lambda a: np.exp(0.6 * np.log(a)), lambda a: lanes.power(a, 0.6), x)


@pytest.mark.parametrize('p', [0.5, 2.0])
def test_checker_catches_numpys_power_shortcuts(p):
    """numpy computes ``x ** 0.5`` and ``x ** 2`` with ``sqrt`` and ``square`` (correctly rounded), the C
    library's ``pow`` is not correctly rounded: the array kernel differs from the float path."""
    assert lane_mismatches(lambda a: _numpy_power(a, p), lambda a: lanes.power(a, p), X_POS).size > 0


def _cpu_has(*features: str) -> bool:
    from numpy._core._multiarray_umath import __cpu_features__
    return any(__cpu_features__.get(f, False) for f in features)


def test_checker_catches_numpys_simd_tanh():
    if not _cpu_has('AVX2', 'AVX512F', 'ASIMD', 'NEON', 'VSX2'):
        pytest.skip('numpy has no SIMD tanh kernel for this CPU')
    assert lane_mismatches(np.tanh, math.tanh, X).size > X.size // 100


def test_checker_catches_numpys_avx512_power():
    """On AVX-512 CPUs ``np.power(x, 0.6)`` differs from ``math.pow`` for about 5 % of inputs."""
    if not _cpu_has('AVX512_SKX'):
        pytest.skip('no AVX-512 on this CPU: numpy\'s power kernel here is the C library\'s pow')
    assert lane_mismatches(lambda a: np.power(a, 0.6), lambda a: math.pow(a, 0.6), X_POS).size > 0


def test_signed_zero_ties_and_nan_equal_float_path():
    """Every combination of the values where min/max implementations disagree (±0 ties, NaN, inf)."""
    special = np.array([0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, math.nan])
    x, low, high = (a.ravel() for a in np.meshgrid(special, special, special, indexing='ij'))
    assert_lanes_match(lanes.clip, lanes.clip, x, low, high)
    assert_lanes_match(lambda a, b, c: lanes.maximum([a, b, c]), lambda a, b, c: lanes.maximum([a, b, c]), x, low, high)
    assert_lanes_match(lanes.copysign, lanes.copysign, x, low)
    assert_lanes_match(lambda a, b: lanes.where(a > b, a, b), lambda a, b: lanes.where(a > b, a, b), x, low)
