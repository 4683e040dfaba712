"""Tests of the tracking, settling, energy and synchronization metrics (spec Section 5)."""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.metrics import (
    METRIC_DEFINITIONS,
    FollowerScore,
    consensus_error,
    control_energy,
    peak_error,
    rmse,
    score_follower,
    settling_time,
    st1,
    st2,
    st2_all,
    sync_error,
    time_tolerance,
    tracking_error,
)

H = 1e-3  # sample spacing of the hand-built records [s]
EPS = 0.025
INJECTIONS = (3.0, 6.0, 9.0, 12.0, 15.0)


def grid(duration: float, h: float = H) -> np.ndarray:
    """Stamps 0, h, ..., duration (inclusive), built as k * h like the engine does."""
    return np.arange(int(round(duration / h)) + 1) * h


def out_of_band(t: np.ndarray, *intervals: tuple[float, float], level: float = 0.1) -> np.ndarray:
    """Error equal to ``level`` on the half-open intervals [a, b) and 0 elsewhere."""
    e = np.zeros_like(t)
    for a, b in intervals:
        e[(t >= a - 1e-9) & (t < b - 1e-9)] = level
    return e


def assert_same(a: float, b: float, tol: float = 1e-9) -> None:
    if math.isnan(b):
        assert math.isnan(a), f'expected NaN, got {a}'
    else:
        assert a == pytest.approx(b, abs=tol)


# --------------------------------------------------------------------------------------------
# Settling time, ST1, ST2 on hand-built signals
# --------------------------------------------------------------------------------------------


def test_st1_is_the_band_entry_time_of_an_error_that_then_stays_in_band():
    t = grid(10.0)
    e = out_of_band(t, (0.0, 1.234), level=0.5)
    assert settling_time(t, e, EPS, 1.0) == t[1234]
    assert st1(t, e, t_d=3.0, eps=EPS, t_w=1.0) == pytest.approx(1.234, abs=1e-12)


def test_st1_of_an_exponential_decay_is_the_first_sample_after_the_analytic_crossing():
    t = grid(5.0)
    e = 0.2 * np.exp(-3.0 * t)
    crossing = math.log(0.2 / EPS) / 3.0  # 0.6931 s
    assert st1(t, e, 3.0, EPS, 1.0) == pytest.approx(math.ceil(crossing / H) * H, abs=1e-12)


def test_error_that_never_settles_gives_nan():
    t = grid(20.0)
    e = 0.1 * np.ones_like(t)
    assert math.isnan(settling_time(t, e))
    assert math.isnan(st1(t, e))
    assert math.isnan(st2(t, e))
    assert math.isnan(st2(t, e, variant='first_exit'))


def test_st1_is_nan_when_the_dwell_window_would_reach_past_the_disturbance():
    t = grid(10.0)
    e = out_of_band(t, (0.0, 2.001), level=0.5)  # in band from 2.001 s, window ends 3.001 > t_d
    assert math.isnan(st1(t, e, t_d=3.0))
    e = out_of_band(t, (0.0, 2.0), level=0.5)  # window [2, 3] ends exactly at t_d
    assert st1(t, e, t_d=3.0) == pytest.approx(2.0, abs=1e-12)


def test_st1_is_nan_when_the_disturbance_comes_before_one_dwell_window():
    t = grid(5.0)
    assert math.isnan(st1(t, np.zeros_like(t), t_d=0.5, t_w=1.0))


def test_violation_on_the_last_sample_of_the_dwell_window_delays_settling():
    t = grid(10.0)
    e = out_of_band(t, (0.0, 0.5), level=0.5)
    e[1500] = 0.03  # t = 1.5 = 0.5 + t_w: the window is closed, so this sample counts
    assert settling_time(t, e, EPS, 1.0) == t[1501]


def test_violation_one_sample_after_the_dwell_window_does_not_delay_settling():
    t = grid(10.0)
    e = out_of_band(t, (0.0, 0.5), level=0.5)
    e[1501] = 0.03
    assert settling_time(t, e, EPS, 1.0) == t[500]


def test_band_edge_counts_as_inside():
    t = grid(3.0)
    e = np.full_like(t, EPS)
    assert settling_time(t, e, EPS, 1.0) == 0.0
    assert math.isnan(settling_time(t, np.nextafter(e, 1.0), EPS, 1.0))


def test_violation_shortly_before_the_end_of_the_record_leaves_no_admissible_window():
    t = grid(20.0)
    e = np.zeros_like(t)
    e[19700] = 0.05  # 0.3 s before the end: no full dwell window follows it
    assert math.isnan(settling_time(t, e, EPS, 1.0, start=18.75))
    assert math.isnan(st2(t, e, t_d=18.75))
    assert st2(t, e, t_d=18.5) == 0.0  # the window [18.5, 19.5] still fits before the spike
    # the last admissible window starts exactly one dwell window before the end
    e = out_of_band(t, (0.0, 19.0), level=0.5)
    assert settling_time(t, e, EPS, 1.0) == t[19000]
    e = out_of_band(t, (0.0, 19.001), level=0.5)
    assert math.isnan(settling_time(t, e, EPS, 1.0))


def test_st2_is_zero_when_the_error_never_leaves_the_band_after_the_disturbance():
    t = grid(20.0)
    e = out_of_band(t, (0.0, 1.0), level=0.5)
    e[t >= 3.0] = 0.02 * np.sin(7.0 * t[t >= 3.0])
    assert st2(t, e, t_d=3.0) == 0.0
    assert st2(t, e, t_d=3.0, variant='first_exit') == 0.0


def test_st2_is_zero_on_stamps_accumulated_with_rounding_error():
    t = np.cumsum(np.full(20001, H)) - H  # t += dt, so t[3000] is not exactly 3.0
    assert t[3000] != 3.0
    e = np.zeros_like(t)
    assert st2(t, e, t_d=3.0) == 0.0
    assert st1(t, e, t_d=3.0) == 0.0


def test_window_edges_are_robust_to_rounding_in_accumulated_stamps():
    t = np.cumsum(np.full(20001, H)) - H
    starts = np.arange(100, 17900, 97)
    rounded_short = (t[starts] + 1.0) < t[starts + 1000]
    assert np.any(rounded_short)  # t_k + t_w falls just short of the stamp that closes the window
    for k in starts:
        e = out_of_band(t, (0.0, t[k] - 0.5 * H), level=0.5)
        e[k + 1000] = 0.03  # on the closing stamp of the window from t_k: must count
        assert settling_time(t, e, EPS, 1.0) == t[k + 1001]
        e[k + 1000] = 0.0
        e[k + 1001] = 0.03  # one stamp later: outside the window from t_k
        assert settling_time(t, e, EPS, 1.0) == t[k]


def test_last_window_fits_the_record_despite_rounding_in_accumulated_stamps():
    t_full = np.cumsum(np.full(20001, H)) - H
    ends = np.arange(2000, 20001, 331)
    assert np.any(t_full[ends - 1000] + 1.0 > t_full[ends])  # rounding pushes the window past the end
    for last in ends:
        t = t_full[: last + 1]
        e = out_of_band(t, (0.0, t[last - 1000] - 0.5 * H), level=0.5)
        assert settling_time(t, e, EPS, 1.0) == t[last - 1000]


def test_st2_after_a_known_excursion():
    t = grid(20.0)
    e = out_of_band(t, (3.0, 3.42))
    assert st2(t, e, t_d=3.0) == pytest.approx(0.42, abs=1e-12)


def test_first_exit_variant_measures_from_when_the_error_leaves_the_band():
    t = grid(20.0)
    e = out_of_band(t, (3.1, 3.42))
    assert st2(t, e, t_d=3.0) == pytest.approx(0.42, abs=1e-12)
    assert st2(t, e, t_d=3.0, variant='first_exit') == pytest.approx(0.32, abs=1e-12)


def test_first_exit_ignores_an_exit_after_a_completed_dwell_window():
    t = grid(20.0)
    e = out_of_band(t, (5.0, 5.5))  # leaves the band 2 s after t_d, once ok(t_d) already held
    assert st2(t, e, t_d=3.0, variant='first_exit') == 0.0


def test_st2_between_samples_is_measured_from_the_disturbance_instant():
    t = grid(10.0)
    e = out_of_band(t, (3.0, 3.2))
    assert st2(t, e, t_d=3.0005) == pytest.approx(0.1995, abs=1e-12)
    assert st2(t, np.zeros_like(t), t_d=3.0005) == pytest.approx(0.0005, abs=1e-12)


def test_st2_per_injection_with_several_injections():
    t = grid(20.0)
    e = out_of_band(t, (3.0, 3.1), (9.0, 9.7), (12.2, 12.5), (15.0, 15.2))
    res = st2_all(t, e, INJECTIONS)
    expected = (0.1, 0.0, 0.7, 0.5, 0.2)
    assert res.per_injection == pytest.approx(expected, abs=1e-12)
    assert res.worst == pytest.approx(0.7, abs=1e-12)
    assert res.injection_times == INJECTIONS
    exit_res = st2_all(t, e, INJECTIONS, variant='first_exit')
    assert exit_res.per_injection == pytest.approx((0.1, 0.0, 0.7, 0.3, 0.2), abs=1e-12)


def test_st2_worst_is_nan_if_one_injection_never_recovers():
    t = grid(20.0)
    e = out_of_band(t, (3.0, 3.1), (15.0, 20.1))
    res = st2_all(t, e, INJECTIONS)
    assert res.per_injection[:4] == pytest.approx((0.1, 0.0, 0.0, 0.0), abs=1e-12)
    assert math.isnan(res.per_injection[4])
    assert math.isnan(res.worst)


def test_st2_window_may_run_past_the_next_injection_unless_segmented():
    t = grid(20.0)
    e = out_of_band(t, (6.0, 8.3))  # recovers at 8.3 s; its dwell window ends after the 9 s injection
    full = st2_all(t, e, INJECTIONS)
    assert full.per_injection[1] == pytest.approx(2.3, abs=1e-12)
    seg = st2_all(t, e, INJECTIONS, segment=True)
    assert math.isnan(seg.per_injection[1])
    assert seg.per_injection[2:] == (0.0, 0.0, 0.0)
    e = out_of_band(t, (6.0, 8.0))  # window [8, 9] fits the segment exactly
    assert st2_all(t, e, INJECTIONS, segment=True).per_injection[1] == pytest.approx(2.0, abs=1e-12)


def test_st2_is_nan_for_a_disturbance_after_the_end_of_the_record():
    t = grid(5.0)
    assert math.isnan(st2(t, np.zeros_like(t), t_d=6.0))


def test_zero_dwell_window_settles_on_the_first_in_band_sample_of_the_final_run():
    t = grid(1.0)
    e = out_of_band(t, (0.0, 0.2), (0.5, 0.6))
    assert settling_time(t, e, EPS, 0.0) == t[200]
    assert settling_time(t, e, EPS, 0.0, start=0.55) == t[600]
    assert settling_time(np.array([2.0]), np.array([0.0]), EPS, 0.0) == 2.0
    assert math.isnan(settling_time(np.array([2.0]), np.array([0.0]), EPS, 1.0))


def test_start_and_end_bound_the_window_start():
    t = grid(10.0)
    e = out_of_band(t, (0.0, 1.0), (4.0, 4.5))
    assert settling_time(t, e, EPS, 1.0) == t[1000]
    assert settling_time(t, e, EPS, 1.0, start=3.2) == t[4500]
    assert math.isnan(settling_time(t, e, EPS, 1.0, start=3.2, end=4.4))
    assert math.isnan(settling_time(t, e, EPS, 1.0, end=0.9))


def test_non_uniform_stamps():
    t = np.array([0.0, 0.1, 0.5, 0.55, 1.6, 2.0, 2.05, 3.1, 3.2, 4.0])
    e = np.array([0.3, 0.3, 0.0, 0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 0.0])
    # [0.5, 1.5] holds the stamps 0.5 and 0.55; [0.5, 1.6] also 1.6: both clean
    assert settling_time(t, e, EPS, 1.0) == 0.5
    assert settling_time(t, e, EPS, 1.1) == 0.5
    # with 1.5 s every window starting at 0.5 .. 2.0 contains the violation at 2.0
    assert settling_time(t, e, EPS, 1.5) == 2.05
    assert settling_time(t, e, EPS, 1.95) == 2.05  # 2.05 + 1.95 = 4.0, the last stamp
    assert math.isnan(settling_time(t, e, EPS, 2.0))


def test_epoch_scale_stamps_give_the_same_times_as_stamps_from_zero():
    t = grid(20.0)
    e = out_of_band(t, (0.0, 0.8), (3.0, 3.42), (9.0, 9.5))
    base = score_follower(t, e, e, H, injection_times=INJECTIONS)
    offset = 1.7e9
    shifted = score_follower(
        t + offset, e, e, H, t_d=3.0 + offset, injection_times=tuple(x + offset for x in INJECTIONS)
    )
    assert shifted.st1 == pytest.approx(base.st1, abs=1e-6)
    assert shifted.st2 == pytest.approx(base.st2, abs=1e-6)
    assert shifted.st2_per_injection == pytest.approx(base.st2_per_injection, abs=1e-6)
    assert time_tolerance(t + offset, 1.0) < 1e-2 * H


# --------------------------------------------------------------------------------------------
# Brute-force oracle for settling_time (the main correctness check)
# --------------------------------------------------------------------------------------------


def brute_force_settling(n, mag, eps, w2, start2, end2):
    """O(K^2) reference on integer stamps ``n`` (t = n * h); limits are in half-steps."""
    last = 2 * n[-1]
    for k in range(len(n)):
        tk2 = 2 * n[k]
        if start2 is not None and tk2 < start2:
            continue
        if end2 is not None and tk2 > end2:
            continue
        if tk2 + w2 > last:
            continue
        if all(mag[j] <= eps for j in range(len(n)) if tk2 <= 2 * n[j] <= tk2 + w2):
            return k
    return None


LEVELS = [0.0, 0.2, -0.2, 0.5, -0.5, 0.5000001, -0.7, 1.0]
VECTOR_LEVELS = [(0.0, 0.0), (0.3, 0.3), (0.0, 0.5), (-0.5, 0.0), (0.4, 0.4), (0.6, 0.8)]


@st.composite
def records(draw, vector=False):
    k = draw(st.integers(1, 40))
    gaps = draw(st.lists(st.integers(1, 4), min_size=k - 1, max_size=k - 1))
    n = draw(st.integers(-20, 20)) + np.concatenate([[0], np.cumsum(gaps, dtype=np.int64)]).astype(np.int64)
    h = draw(st.sampled_from([1e-3, 0.01, 0.1, 0.25, 1.0 / 3.0]))
    if vector:
        e = np.array(draw(st.lists(st.sampled_from(VECTOR_LEVELS), min_size=k, max_size=k)), dtype=float)
        mag = [math.hypot(a, b) for a, b in e]
    else:
        e = np.array(draw(st.lists(st.sampled_from(LEVELS), min_size=k, max_size=k)), dtype=float)
        mag = [abs(x) for x in e]
    w2 = draw(st.integers(0, 24))  # t_w = w2 / 2 * h, on or halfway between stamps
    lim = st.none() | st.integers(int(2 * n[0]) - 4, int(2 * n[-1]) + 4)
    start2, end2 = draw(lim), draw(lim)
    return n, h, e, mag, w2, start2, end2


def _check_against_oracle(case):
    n, h, e, mag, w2, start2, end2 = case
    t = n * h
    half = h / 2.0
    got = settling_time(
        t,
        e,
        eps=0.5,
        t_w=w2 * half,
        start=None if start2 is None else start2 * half,
        end=None if end2 is None else end2 * half,
    )
    k = brute_force_settling(list(n), mag, 0.5, w2, start2, end2)
    if k is None:
        assert math.isnan(got), f'expected NaN, got {got}'
    else:
        assert got == t[k]


@settings(max_examples=300, deadline=None)
@given(records())
def test_settling_time_matches_brute_force_on_random_scalar_records(case):
    _check_against_oracle(case)


@settings(max_examples=150, deadline=None)
@given(records(vector=True))
def test_settling_time_matches_brute_force_on_random_vector_records(case):
    _check_against_oracle(case)


# --------------------------------------------------------------------------------------------
# Time-shift invariance
# --------------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    levels=st.lists(st.sampled_from([0.0, 0.01, -0.02, 0.03, 0.1, -0.2]), min_size=2, max_size=30),
    repeat=st.integers(1, 40),
    d_index=st.integers(0, 600),
    shift=st.floats(-1000.0, 1000.0, allow_nan=False),
    variant=st.sampled_from(['first_entry', 'first_exit']),
)
def test_metrics_are_invariant_under_a_time_shift(levels, repeat, d_index, shift, variant):
    e = np.repeat(np.array(levels), repeat)
    t = np.arange(e.size) * 0.01
    u = np.cos(np.arange(e.size))
    t_d = d_index * 0.01
    injections = (t_d, t_d + 0.5, t_d + 1.25)
    kw = dict(eps=EPS, t_w=0.2, st2_variant=variant)
    base = score_follower(t, e, u, 0.01, t_d=t_d, injection_times=injections, **kw)
    moved = score_follower(
        t + shift, e, u, 0.01, t_d=t_d + shift, injection_times=tuple(x + shift for x in injections), **kw
    )
    assert moved.rmse == base.rmse
    assert moved.energy_u2 == base.energy_u2
    assert_same(moved.peak_error, base.peak_error, 0.0)
    for name in ('st1', 'st2', 'st2_max'):
        assert_same(getattr(moved, name), getattr(base, name))
    for a, b in zip(moved.st2_per_injection, base.st2_per_injection):
        assert_same(a, b)


# --------------------------------------------------------------------------------------------
# RMSE, energy, peak error
# --------------------------------------------------------------------------------------------


def test_rmse_and_energy_of_a_sinusoid_match_the_closed_form():
    amp, omega, dt = 1.7, 2.0 * math.pi / 4.0, 1e-3
    t = np.arange(20000) * dt  # five whole periods of 4 s, end point excluded
    x = amp * np.sin(omega * t)
    assert rmse(x) == pytest.approx(amp / math.sqrt(2.0), rel=1e-12)
    energy = control_energy(x, dt)
    assert energy.energy_u2 == pytest.approx(amp**2 * 20.0 / 2.0, rel=1e-12)
    assert energy.energy_l2 == pytest.approx(math.sqrt(energy.energy_u2), rel=1e-15)
    e2, l2 = energy
    assert (e2, l2) == (energy.energy_u2, energy.energy_l2)


def test_vector_signals_sum_over_components():
    amp, omega, dt = 0.5, 1.0, 1e-3
    t = np.arange(int(2 * math.pi / dt)) * dt
    v = np.column_stack([amp * np.sin(omega * t), amp * np.cos(omega * t)])  # |v_k| = amp
    assert rmse(v) == pytest.approx(amp, rel=1e-12)
    assert control_energy(v, dt).energy_u2 == pytest.approx(amp**2 * t.size * dt, rel=1e-12)
    e = np.column_stack([0.03 * np.ones(10), 0.04 * np.ones(10)])  # |e| = 0.05
    assert peak_error(np.arange(10.0), e).value == pytest.approx(0.05)
    assert math.isnan(settling_time(np.arange(10.0), e, eps=0.049, t_w=1.0))
    assert settling_time(np.arange(10.0), e, eps=0.051, t_w=1.0) == 0.0


def test_energy_with_per_sample_widths_uses_the_rectangle_rule():
    u = np.array([1.0, 2.0, -1.0])
    assert control_energy(u, np.array([0.1, 0.2, 0.3])).energy_u2 == pytest.approx(0.1 + 0.8 + 0.3)


def test_peak_error_after_the_disturbance_and_its_time():
    t = grid(10.0)
    e = np.zeros_like(t)
    e[500] = 0.9  # before t_d, ignored
    e[3200] = -0.3
    e[4100] = 0.3  # same magnitude later: the earliest peak is reported
    peak = peak_error(t, e, after=3.0)
    assert peak.value == 0.3
    assert peak.time == t[3200]
    assert peak_error(t, e).value == 0.9
    assert all(math.isnan(x) for x in peak_error(t, e, after=11.0))


# --------------------------------------------------------------------------------------------
# Follower score object
# --------------------------------------------------------------------------------------------


def test_score_follower_collects_every_metric_and_serialises_to_strict_json():
    t = grid(20.0)
    e = out_of_band(t, (0.0, 2.5), (3.0, 3.42), (15.0, 20.1))
    u = np.sin(t)
    score = score_follower(t, e, u, H, injection_times=INJECTIONS)
    assert math.isnan(score.st1)  # window from 2.5 s ends after t_d = 3 s
    # not settled before t_d: no ST2 (0.42 s would time the end of the start, not a recovery), and why
    assert math.isnan(score.st2) and not score.settled_at_td and 'not settled before t_d' in score.st2_reason
    settled = score_follower(t, out_of_band(t, (0.0, 0.5), (3.0, 3.42)), u, H)
    assert settled.settled_at_td and settled.st2_reason is None
    assert settled.st2 == pytest.approx(0.42, abs=1e-12)  # settled at 0.5 s: ST2 is a recovery time
    before = t < 3.0
    assert score.rmse_transient == pytest.approx(math.sqrt(np.mean(e[before] ** 2)), rel=1e-12)
    assert score.rmse_recovery == pytest.approx(math.sqrt(np.mean(e[~before] ** 2)), rel=1e-12)
    assert score.rmse ** 2 * t.size == pytest.approx(score.rmse_transient ** 2 * before.sum()
                                                     + score.rmse_recovery ** 2 * (~before).sum(), rel=1e-12)
    assert math.isnan(score.st2_max)
    assert score.peak_error == 0.1
    assert score.peak_time == pytest.approx(3.0, abs=1e-12)
    assert score.rmse == pytest.approx(rmse(e))
    assert score.energy_u2 == pytest.approx(control_energy(u, H).energy_u2)
    assert score.n_samples == t.size
    d = score.to_dict()
    assert d['st1'] is None and d['st2'] is None and d['st2_max'] is None and d['st2_per_injection'][-1] is None
    assert d['settled_at_td'] is False and d['st2_reason']
    assert d['injection_times'] == list(INJECTIONS)
    json.dumps(d, allow_nan=False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        score.rmse = 0.0


def test_score_follower_without_injections_reports_no_worst_case():
    t = grid(5.0)
    score = score_follower(t, np.zeros_like(t), np.zeros_like(t), H)
    assert score.st2_per_injection == ()
    assert math.isnan(score.st2_max)


def test_every_reported_metric_has_a_definition():
    settings_fields = {'t_d', 'eps', 't_w', 'st2_variant', 'segment', 'n_samples', 'injection_times'}
    metric_fields = {f.name for f in dataclasses.fields(FollowerScore)} - settings_fields
    assert metric_fields <= set(METRIC_DEFINITIONS)
    assert {'st2_first_exit', 'settling_time', 'sync_max', 'sync_rms', 'consensus_error'} <= set(METRIC_DEFINITIONS)
    assert all(isinstance(v, str) and len(v) > 40 and '\n' not in v for v in METRIC_DEFINITIONS.values())


# --------------------------------------------------------------------------------------------
# Synchronization and consensus
# --------------------------------------------------------------------------------------------


def test_sync_error_of_identical_followers_is_zero():
    x = np.tile(np.sin(grid(5.0)), (3, 1))
    score = sync_error(x)
    assert score.max_error == 0.0 and score.rms_error == 0.0
    assert not np.any(score.pairwise_max) and not np.any(score.spread)


def test_sync_error_of_offset_followers_equals_the_offset():
    base = np.sin(grid(5.0))
    x = np.vstack([base, base + 0.02, base - 0.01])
    score = sync_error(x)
    assert score.max_error == pytest.approx(0.03)
    assert score.pairwise_max[0, 1] == pytest.approx(0.02) and score.pairwise_max[1, 0] == pytest.approx(0.02)
    assert score.pairwise_rms[0, 2] == pytest.approx(0.01)
    assert score.rms_error == pytest.approx(math.sqrt((0.02**2 + 0.01**2 + 0.03**2) / 3.0))
    np.testing.assert_allclose(score.spread, 0.03)
    assert sync_error(x, offsets=[0.0, 0.02, -0.01]).max_error == pytest.approx(0.0, abs=1e-12)


def test_sync_error_of_vector_followers_uses_the_euclidean_distance():
    k = 50
    a = np.zeros((k, 2))
    b = a + np.array([0.03, 0.04])
    score = sync_error(np.stack([a, b]))
    assert score.max_error == pytest.approx(0.05)
    assert score.spread.shape == (k,)


def test_consensus_error_is_the_pinned_laplacian_times_the_tracking_error():
    t = grid(1.0)
    leader = np.sin(t)
    delta = np.array([0.1, -0.2, 0.05])
    x = leader[None, :] + delta[:, None]
    adjacency = np.ones((3, 3)) - np.eye(3)
    pinning = np.ones(3)
    np.testing.assert_allclose(tracking_error(x, leader), np.broadcast_to(delta[:, None], x.shape), atol=1e-15)
    eps = consensus_error(x, leader, adjacency, pinning)
    expected = np.array([3 * 0.1 + 0.2 - 0.05, 3 * -0.2 - 0.1 - 0.05, 3 * 0.05 - 0.1 + 0.2])
    np.testing.assert_allclose(eps, np.broadcast_to(expected[:, None], x.shape), atol=1e-12)
    # chain pinned at follower 1 only
    chain = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]], dtype=float)
    eps = consensus_error(x, leader, chain, [1.0, 0.0, 0.0])
    expected = np.array([(0.1 + 0.2) + 0.1, (-0.2 - 0.1) + (-0.2 - 0.05), 0.05 + 0.2])
    np.testing.assert_allclose(eps[:, 0], expected, atol=1e-12)
    # offsets that match the formation give zero consensus error
    assert not np.any(np.abs(consensus_error(x, leader, adjacency, pinning, offsets=delta)) > 1e-12)


# --------------------------------------------------------------------------------------------
# Input validation
# --------------------------------------------------------------------------------------------


T5 = np.arange(5.0)
Z5 = np.zeros(5)


@pytest.mark.parametrize(
    ('call', 'match'),
    [
        (lambda: settling_time(T5, np.zeros(4)), 'e has 4 samples'),
        (lambda: settling_time(np.array([]), np.array([])), 't must not be empty'),
        (lambda: rmse([]), 'e must not be empty'),
        (lambda: settling_time(T5, Z5, eps=0.0), 'eps must be > 0'),
        (lambda: settling_time(T5, Z5, eps=-1.0), 'eps must be > 0'),
        (lambda: settling_time(T5, Z5, eps=float('nan')), 'eps must be finite'),
        (lambda: settling_time(T5, Z5, t_w=-0.1), 't_w must be >= 0'),
        (lambda: settling_time(np.array([0.0, 1.0, 0.5, 2.0, 3.0]), Z5), r't must be strictly increasing.*t\[2\]'),
        (lambda: settling_time(np.array([0.0, 1.0, 1.0, 2.0, 3.0]), Z5), 't must be strictly increasing'),
        (lambda: settling_time(T5.reshape(5, 1), Z5), 't must be one-dimensional'),
        (lambda: settling_time(T5, np.zeros((2, 5))), 'transpose'),
        (lambda: settling_time(T5, np.zeros((5, 2, 1))), r'e must have shape \(K,\) or \(K, n\)'),
        (lambda: settling_time(T5, np.array([0.0, 0.0, np.nan, 0.0, 0.0])), 'e contains NaN or inf'),
        (lambda: settling_time(T5, ['a'] * 5), 'e must be an array of numbers'),
        (lambda: settling_time(T5, Z5, start='soon'), 'start must be a number'),
        (lambda: st2(T5, Z5, variant='first'), 'variant must be one of'),
        (lambda: score_follower(T5, Z5, Z5, 1.0, st2_variant='last'), 'st2_variant must be one of'),
        (lambda: st2_all(T5, Z5, []), 'injection_times must not be empty'),
        (lambda: st2_all(T5, Z5, [3.0, 3.0]), 'injection_times must be strictly increasing'),
        (lambda: control_energy(Z5, 0.0), 'dt must be > 0'),
        (lambda: control_energy(Z5, np.ones(4)), 'dt must be a scalar or have shape'),
        (lambda: score_follower(T5, Z5, np.zeros(6), 1.0), 'u has 6 samples'),
        (lambda: sync_error(np.zeros((1, 5))), 'at least 2 followers'),
        (lambda: sync_error(np.zeros(5)), 'positions must have shape'),
        (lambda: sync_error(np.zeros((3, 5)), offsets=[0.0, 1.0]), 'offsets must have shape'),
        (
            lambda: consensus_error(np.zeros((3, 5)), np.zeros(4), np.zeros((3, 3)), np.ones(3)),
            'leader must have shape',
        ),
        (lambda: consensus_error(np.zeros((3, 5)), np.zeros(5), np.zeros((2, 2)), np.ones(2)), 'topology has 2'),
    ],
)
def test_bad_arguments_raise_a_one_line_config_error(call, match):
    with pytest.raises(ConfigError, match=match) as info:
        call()
    assert '\n' not in str(info.value)
    assert isinstance(info.value, ValueError)
