"""DOBC (spec 4.6): both acceleration-free observers estimate a constant disturbance at rate L."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hydro_sync_nodes.core.controllers import make_controller
from hydro_sync_nodes.core.controllers.dobc import ScalarDisturbanceObserver
from hydro_sync_nodes.core.integrators import semi_implicit_euler_step
from hydro_sync_nodes.core.plants import TwoLinkArm
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph


@pytest.mark.parametrize('gain', [5.0, 20.0, 50.0])
def test_disturbance_estimate_converges_at_rate_L_for_constant_disturbance(position_loop, gain) -> None:
    d = 0.8
    run = position_loop('dobc', {'L': gain}, horizon=0.5, disturbance=d, keep_diagnostics=True)
    d_hat = np.array([row[0]['d_hat/cylinder'] for row in run.diagnostics])
    t = run.t - run.t[0]  # d_hat of step k is the estimate at t_k = k dt
    e_d = d - d_hat
    assert d_hat[0] == 0.0
    assert np.abs(e_d / d - np.exp(-gain * t)).max() < 0.02
    # discrete-time form: exactly (1 - L dt)^k on the nominal model
    assert np.allclose(e_d / d, (1.0 - gain * 1e-3) ** np.arange(len(t)), rtol=1e-9, atol=1e-12)


def test_scalar_observer_error_bound_shrinks_with_L_for_a_drifting_disturbance() -> None:
    # d(t) = sin(2 t): |e_d| stays within about sup|d'| / L = 2 / L after the transient
    dt = 1e-3
    worst = []
    for gain in (10.0, 40.0):
        obs = ScalarDisturbanceObserver(gain, 1.0, 0.5, 1.0)
        v = 0.0
        errs = []
        for k in range(4000):
            t = k * dt
            d = math.sin(2.0 * t)
            errs.append(abs(d - obs.estimate(v)))
            u = -0.3 * v
            obs.update(v, u, dt)
            v += dt * (-0.5 * v + u + d)
        worst.append(max(errs[2000:]))
    assert worst[0] <= 2.0 / 10.0 * 1.05
    assert worst[1] <= 2.0 / 40.0 * 1.05
    assert worst[1] < worst[0] / 3.0


def test_euler_lagrange_observer_converges_at_rate_L_on_the_two_link_arm() -> None:
    arm = TwoLinkArm()
    gain, dt = 20.0, 1e-4
    ctl = make_controller('dobc', {'L': gain}, LocalGraph(0, {}, 1.0), arm)
    d = np.array([2.0, 1.0])
    q_ref = np.array([-0.9, 0.2])
    leader = LeaderSample(q_ref, np.zeros(2), np.zeros(2))
    x = arm.initial_state([-1.0, 0.3], [0.0, 0.0])
    errs = []
    for k in range(3000):
        t = k * dt
        out = ctl.step(ControlInput(t, dt, AgentState(x[:2].copy(), x[2:].copy(), np.full(2, np.nan)), {}, leader))
        d_hat = np.array([out.diagnostics['d_hat/primary_swing'], out.diagnostics['d_hat/foot_swing']])
        errs.append((d - d_hat) / d)
        x = semi_implicit_euler_step(arm, t, x, out.u, d, dt)
    errs = np.array(errs)
    expected = np.exp(-gain * np.arange(3000) * dt)
    assert np.abs(errs - expected[:, None]).max() < 0.02


def test_dobc_rejects_a_step_disturbance_better_than_without_observer(position_loop) -> None:
    step = lambda t: 1.0 if t >= 2.0 else 0.0  # noqa: E731
    with_do = position_loop('dobc', None, horizon=5.0, disturbance=step)
    without = position_loop('dobc', {'L': 1e-6}, horizon=5.0, disturbance=step)
    late = with_do.t >= 4.0
    assert np.abs(with_do.error[late]).max() < 0.2 * np.abs(without.error[late]).max()


@pytest.mark.parametrize(('law', 'extra'), [('dobc', {}), ('ftsmc', {'use_do': True})])
def test_the_observer_integrates_the_input_the_plant_received(law, extra):
    """A disturbance beyond the saturation: with the applied input the estimate is the disturbance,
    with the commanded one it winds up (it absorbs the saturation); DOBC and FTSMC's observer alike."""
    import copy
    from pathlib import Path

    from hydro_sync_nodes.engine.scenario import _load_with_bases, scenario_from_dict
    from hydro_sync_nodes.engine.simulate import simulate

    d = copy.deepcopy(_load_with_bases(Path(__file__).resolve().parents[3] / 'config' / 'scenarios'
                                       / 's0_step_disturbances.yaml'))
    d.update(duration=6.0, topology={'preset': 'chain', 'n': 1, 'pinned': 'all'},
             disturbance={'kind': 'steps', 'times': [1.0], 'levels': [0.0, 1.5]}, nonideal={'saturation': 1.0})
    d['plant'].update(initial_positions=[0.0], initial_velocities=[0.0])
    d_hat = {}
    for source in ('applied', 'commanded'):
        d['controller'] = {'name': law, 'params': {'observer_input': source, **extra}}
        f = simulate(scenario_from_dict(d, source)).followers[0]
        d_hat[source] = f.diagnostics[-1, f.diagnostic_names.index('d_hat/cylinder')]
        assert np.all(np.abs(f.applied_input) <= 1.0)
    assert d_hat['applied'] == pytest.approx(1.5, abs=1e-9)
    assert abs(d_hat['commanded']) > 100.0
