"""Proposed FTSMC (spec 3.4 position stage, spec 2.3 angle stage) and its reaching-time bound."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.controllers import make_controller, make_params
from hydro_sync_nodes.core.controllers.ftsmc import fractional_term, reaching_time_bound
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.integrators import semi_implicit_euler_step
from hydro_sync_nodes.core.plants import NormalizedCylinder, TwoLinkArm
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

DEFAULTS = make_params('ftsmc', {})


# ----------------------------------------------------------------------------- surface term psi


def test_fractional_term_and_its_derivative_vanish_at_zero() -> None:
    assert fractional_term(0.0, 0.6, 20.0) == (0.0, 0.0)
    psi, dpsi = fractional_term(1e-12, 0.6, 20.0)
    assert 0.0 < psi < 1e-9 and 0.0 < dpsi < 1e-5


@settings(max_examples=80, deadline=None)
@given(e=st.floats(1e-3, 3.0) | st.floats(-3.0, -1e-3), gamma=st.floats(0.2, 0.9), k_t=st.floats(1.0, 50.0))
def test_fractional_term_derivative_matches_central_difference(e: float, gamma: float, k_t: float) -> None:
    h = 1e-7 * max(1.0, abs(e))
    numeric = (fractional_term(e + h, gamma, k_t)[0] - fractional_term(e - h, gamma, k_t)[0]) / (2 * h)
    psi, dpsi = fractional_term(e, gamma, k_t)
    assert dpsi == pytest.approx(numeric, rel=1e-5, abs=1e-6)
    assert fractional_term(-e, gamma, k_t) == (-psi, dpsi)  # odd function, even derivative


@settings(max_examples=80, deadline=None)
@given(e=st.floats(-1e6, 1e6, allow_subnormal=True))
def test_fractional_term_derivative_is_bounded_without_singularity(e: float) -> None:
    _, dpsi = fractional_term(e, 0.6, 20.0)
    assert math.isfinite(dpsi)
    assert 0.0 <= dpsi <= 0.6 * 20.0 ** 0.4 + 20.0 ** 0.4


# ----------------------------------------------------------------------------- reaching-time bound


def test_reaching_time_bound_follows_the_spec_formula() -> None:
    s0 = 1.07
    k1, k2 = 1.2, 5.0
    assert reaching_time_bound(DEFAULTS, s0) == pytest.approx(math.log(1 + k2 * s0 / k1) / k2)
    assert reaching_time_bound(DEFAULTS, [0.6, -0.8]) == pytest.approx(reaching_time_bound(DEFAULTS, 1.0))
    assert reaching_time_bound(DEFAULTS, 0.0) == 0.0
    assert reaching_time_bound(DEFAULTS, 1.0, residual=1.2) == math.inf
    small = 1e-6
    assert reaching_time_bound(DEFAULTS, small) == pytest.approx(small / k1, rel=1e-5)
    no_linear = dataclasses.replace(DEFAULTS, K2=0.0)
    assert reaching_time_bound(no_linear, 2.4) == pytest.approx(2.0)
    assert reaching_time_bound(DEFAULTS, 1.0, stage='angle') == pytest.approx(math.log(1 + 20.0 / 2.0) / 20.0)


@settings(max_examples=50, deadline=None)
@given(a=st.floats(0.0, 10.0), b=st.floats(0.0, 10.0))
def test_reaching_time_bound_grows_with_the_initial_surface_value(a: float, b: float) -> None:
    lo, hi = sorted((a, b))
    assert reaching_time_bound(DEFAULTS, lo) <= reaching_time_bound(DEFAULTS, hi) <= hi / 1.2 + 1e-12


def single_follower_run(params: dict, horizon: float = 1.5, dt: float = 1e-3):
    ctl = make_controller('ftsmc', params, LocalGraph(0, {}, 1.0), NormalizedCylinder())
    x, v = 0.2, 0.0
    s = []
    for k in range(int(round(horizon / dt))):
        t = k * dt
        leader = LeaderSample(np.array([math.sin(t)]), np.array([math.cos(t)]), np.array([-math.sin(t)]))
        out = ctl.step(ControlInput(t, dt, AgentState(np.array([x]), np.array([v]), np.full(1, np.nan)), {}, leader))
        s.append(out.diagnostics['s/cylinder'])
        v += dt * (-0.5 * v + out.u[0])
        x += dt * v
    return ctl, np.array(s)


def test_sign_law_reaches_the_surface_before_the_bound() -> None:
    ctl, s = single_follower_run({'switch': 'sign'})
    bound = ctl.reaching_time_bound()
    assert bound == pytest.approx(reaching_time_bound(ctl.params, s[0]))
    reached = np.nonzero(np.abs(s) < 5e-3)[0][0] * 1e-3
    assert 0.05 < reached <= bound + 1e-3


def test_tanh_law_enters_the_boundary_layer_before_the_corrected_bound() -> None:
    ctl, s = single_follower_run({})
    corrected = dataclasses.replace(ctl.params, K1_0=ctl.params.K1_0 * math.tanh(1.0))
    entered = np.nonzero(np.abs(s) <= ctl.params.phi)[0][0] * 1e-3
    assert entered <= reaching_time_bound(corrected, s[0]) + 1e-3


def test_reaching_time_bound_is_nan_before_the_first_step() -> None:
    ctl = make_controller('ftsmc', None, LocalGraph(0, {}, 1.0), NormalizedCylinder())
    assert math.isnan(ctl.reaching_time_bound())


# ----------------------------------------------------------------------------- adaptive gain projection


@settings(max_examples=60, deadline=None)
@given(
    samples=st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3),
                               st.floats(1e-4, 0.5)), min_size=1, max_size=40),
    k_min=st.floats(0.0, 2.0), width=st.floats(0.0, 3.0), leakage=st.floats(0.0, 100.0),
)
def test_projection_keeps_adaptive_gain_in_bounds_under_adversarial_inputs(samples, k_min, width, leakage) -> None:
    params = {'K_min': k_min, 'K_max': k_min + width, 'K1_0': k_min + 0.5 * width, 'sigma_a': leakage,
              'gamma_a': 1e3}
    ctl = make_controller('ftsmc', params, LocalGraph(0, {1: 1.0}, 1.0), NormalizedCylinder())
    for k, (x, v, xn, dt) in enumerate(samples):
        nb = AgentState(np.array([xn]), np.array([-v]), np.array([np.nan]))
        inp = ControlInput(k * 0.1, dt, AgentState(np.array([x]), np.array([v]), np.array([0.0])), {1: nb},
                           LeaderSample(np.zeros(1), np.ones(1), np.zeros(1)))
        out = ctl.step(inp)
        assert k_min <= ctl.K1_hat <= k_min + width
        assert np.all(np.isfinite(out.u))


def test_gain_bounds_are_validated() -> None:
    with pytest.raises(ConfigError, match='K1_0'):
        make_params('ftsmc', {'K1_0': 25.0})
    with pytest.raises(ConfigError, match='gamma'):
        make_params('ftsmc', {'gamma': 1.0})
    with pytest.raises(ConfigError, match='switch'):
        make_params('ftsmc', {'switch': 'signum'})


# ----------------------------------------------------------------------------- angle stage (spec 2.3)


def test_angle_stage_consensus_settles_after_a_step_within_spec_time() -> None:
    arm = TwoLinkArm()
    d2r = math.pi / 180.0
    dt = 1e-3
    graphs = [LocalGraph(i, {j: 1.0 for j in range(3) if j != i}, 1.0) for i in range(3)]
    ctrls = [make_controller('ftsmc', None, g, arm) for g in graphs]
    xs = [arm.initial_state(np.array(q) * d2r, np.zeros(2)) for q in ((-85, 3), (-95, -3), (-88, 0))]
    acc = [np.full(2, np.nan)] * 3
    worst_after = []
    thetas = []
    for k in range(2500):
        t = k * dt
        level = (-90.0, 0.0) if t < 1.0 else (-74.0, -16.0)
        leader = LeaderSample(np.array(level) * d2r, np.zeros(2), np.zeros(2))
        states = [AgentState(x[:2].copy(), x[2:].copy(), acc[i]) for i, x in enumerate(xs)]
        for i, c in enumerate(ctrls):
            out = c.step(ControlInput(t, dt, states[i], {j: states[j] for j in graphs[i].neighbour_weights}, leader))
            acc[i] = out.acceleration
            xs[i] = semi_implicit_euler_step(arm, t, xs[i], out.u, np.zeros(2), dt)
            thetas.append(out.diagnostics['theta_hat'])
        if t >= 1.85:
            worst_after.append(max(np.abs(x[:2] - leader.position).max() for x in xs))
    assert max(worst_after) < 0.5 * d2r  # spec 7: below 0.5 deg within about 0.85 s of a step
    assert min(thetas) >= 0.0 and max(thetas) < 100.0
