"""Utkin SMC (spec 4.1)."""
from __future__ import annotations

import numpy as np
import pytest

from hydro_sync_nodes.core.controllers import make_controller
from hydro_sync_nodes.core.plants import NormalizedCylinder, TwoLinkArm
from hydro_sync_nodes.core.types import AgentState, ControlInput, LeaderSample, LocalGraph


def one_step(params, x, v, leader, plant=None):
    plant = plant or NormalizedCylinder()
    ctl = make_controller('smc', params, LocalGraph(0, {}, 1.0), plant)
    n = plant.n_joints
    return ctl.step(ControlInput(0.0, 1e-3, AgentState(np.full(n, x), np.full(n, v), np.full(n, np.nan)), {}, leader))


def test_law_is_model_feedforward_minus_signed_gain() -> None:
    leader = LeaderSample(np.array([0.0]), np.array([1.0]), np.array([-0.5]))
    out = one_step(None, 0.2, 0.3, leader)
    e_p, e_v = 0.2, 0.3 - 1.0
    s = e_v + 0.8 * e_p
    u_eq = 1.0 * (-0.5 - 0.8 * e_v) + 0.5 * 0.3
    assert out.u[0] == pytest.approx(u_eq - 1.2 * np.sign(s))
    assert out.diagnostics['s/cylinder'] == pytest.approx(s)


def test_pure_switching_drops_the_feedforward() -> None:
    leader = LeaderSample(np.array([0.0]), np.array([1.0]), np.array([-0.5]))
    assert one_step({'pure_switching': True}, 0.2, 0.3, leader).u[0] == 1.2  # s < 0
    assert one_step({'pure_switching': True}, 0.0, 1.0, leader).u[0] == 0.0  # s = 0: sign(0) = 0


def test_angle_stage_switches_through_the_inertia() -> None:
    arm = TwoLinkArm()
    leader = LeaderSample(np.zeros(2), np.zeros(2), np.zeros(2))
    out = one_step({'feedforward': False}, 0.1, 0.0, leader, arm)
    assert np.allclose(out.u, arm.mass_matrix(np.full(2, 0.1)) @ np.full(2, -1.2))
