"""Shared building blocks: float-level consensus errors, switches, dt checks."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.controllers.common import (
    MIN_DT,
    check_dt,
    local_errors,
    make_switch,
    sig_f,
)
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph

value = st.floats(-10.0, 10.0)


@dataclass(frozen=True)
class ConsensusErrors:
    """Local neighbourhood errors of one follower at one step (spec 1.2), each (n_joints,).

    Attributes:
        e_p: ``sum_j a_ij (x_i - x_j) + b_i (x_i - x_0)`` over the neighbours whose data is present.
        e_v: the same with velocities.
        accel_feedforward: ``sum_j a_ij a_hat_j + b_i a_0`` (the equivalent-control acceleration term).
        degree: effective ``d_i`` (weights of present neighbours plus ``b_i`` if leader data is present).
        tracking_p, tracking_v: ``x_i - x_0`` and ``v_i - v_0`` if leader data is present, else NaN.
    """

    e_p: np.ndarray
    e_v: np.ndarray
    accel_feedforward: np.ndarray
    degree: float
    tracking_p: np.ndarray
    tracking_v: np.ndarray


def consensus_errors(inp: ControlInput, local: LocalGraph, accel_source: str = 'leader') -> ConsensusErrors:
    """Compute the consensus errors from what the follower received.

    Missing neighbours (``None``: no data yet, or a lost link) are left out, and their weight is
    removed from the effective degree. ``accel_source`` selects the neighbour acceleration estimate
    ``a_hat_j``: ``'leader'`` uses ``a_0`` when this follower has leader data (spec default) and the
    follower's estimate of the neighbour's acceleration otherwise; ``'estimate'`` always uses the
    estimate. A NaN estimate counts as 0.
    """
    x, v = inp.own.position, inp.own.velocity
    e_p = np.zeros_like(x)
    e_v = np.zeros_like(v)
    acc = np.zeros_like(x)
    degree = 0.0
    leader = inp.leader if local.pinning > 0.0 else None
    for j, a_ij in local.neighbour_weights.items():
        nb = inp.neighbours.get(j)
        if nb is None:
            continue
        e_p += a_ij * (x - nb.position)
        e_v += a_ij * (v - nb.velocity)
        if accel_source == 'leader' and leader is not None:
            acc += a_ij * leader.acceleration
        else:
            acc += a_ij * np.nan_to_num(nb.acceleration, nan=0.0)
        degree += a_ij
    if leader is not None:
        b = local.pinning
        tp = x - leader.position
        tv = v - leader.velocity
        e_p += b * tp
        e_v += b * tv
        acc += b * leader.acceleration
        degree += b
    else:
        tp = np.full_like(x, np.nan)
        tv = np.full_like(v, np.nan)
    return ConsensusErrors(e_p, e_v, acc, degree, tp, tv)



@st.composite
def situations(draw):
    n = draw(st.sampled_from([1, 2, 3]))
    vec = lambda: np.array(draw(st.lists(value, min_size=n, max_size=n)))  # noqa: E731
    k = draw(st.integers(0, 4))
    weights = {j + 1: draw(st.floats(0.1, 3.0)) for j in range(k)}
    pinning = draw(st.sampled_from([0.0, 0.5, 1.0]))
    neighbours = {}
    for j in weights:
        if draw(st.booleans()):
            acc = vec() if draw(st.booleans()) else np.full(n, np.nan)
            neighbours[j] = AgentState(vec(), vec(), acc)
        else:
            neighbours[j] = None
    leader = LeaderSample(vec(), vec(), vec()) if pinning > 0.0 and draw(st.booleans()) else None
    inp = ControlInput(0.0, 1e-3, AgentState(vec(), vec(), vec()), neighbours, leader)
    return inp, LocalGraph(0, weights, pinning)


@settings(max_examples=200, deadline=None)
@given(case=situations(), source=st.sampled_from(['leader', 'estimate']))
def test_float_consensus_errors_match_the_array_version(case, source) -> None:
    inp, local = case
    ref = consensus_errors(inp, local, source)
    e_p, e_v, acc, degree = local_errors(inp, local, 'consensus', source)
    assert degree == pytest.approx(ref.degree)
    assert np.allclose(e_p, ref.e_p, rtol=1e-12, atol=1e-12)
    assert np.allclose(e_v, ref.e_v, rtol=1e-12, atol=1e-12)
    assert np.allclose(acc, ref.accel_feedforward, rtol=1e-12, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(case=situations())
def test_tracking_errors_use_the_leader_only(case) -> None:
    inp, local = case
    e_p, e_v, acc, degree = local_errors(inp, local, 'tracking')
    if inp.leader is None:
        assert degree == 0.0 and e_p == [0.0] * len(e_p)
    else:
        assert degree == 1.0
        assert np.array_equal(e_p, inp.own.position - inp.leader.position)
        assert np.array_equal(e_v, inp.own.velocity - inp.leader.velocity)
        assert np.array_equal(acc, inp.leader.acceleration)


@pytest.mark.parametrize('dt', [0.0, -1e-3, MIN_DT / 2, math.nan, math.inf, -math.inf])
def test_check_dt_rejects_unusable_periods(dt) -> None:
    with pytest.raises(ConfigError, match='dt'):
        check_dt(dt)


def test_check_dt_accepts_the_usual_periods() -> None:
    assert check_dt(1e-3) == 1e-3 and check_dt(1e-4) == 1e-4 and check_dt(MIN_DT) == MIN_DT


@settings(max_examples=100, deadline=None)
@given(s=st.floats(-1e3, 1e3), phi=st.floats(1e-3, 1.0))
def test_switches_are_odd_bounded_and_agree_outside_the_layer(s, phi) -> None:
    for kind in ('tanh', 'sat', 'sign'):
        f = make_switch(kind, phi)
        assert -1.0 <= f(s) <= 1.0
        assert f(-s) == -f(s)
    assert make_switch('sign', phi)(0.0) == 0.0
    if abs(s) >= phi:
        assert make_switch('sat', phi)(s) == math.copysign(1.0, s)


@settings(max_examples=100, deadline=None)
@given(s=st.floats(-1e3, 1e3), p=st.floats(0.1, 3.0))
def test_sig_is_the_signed_c_pow(s, p) -> None:
    assert sig_f(s, p) == (math.copysign(math.pow(abs(s), p), s) if s != 0.0 else 0.0)


def test_unknown_switch_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match='switch'):
        make_switch('relay', 0.1)
