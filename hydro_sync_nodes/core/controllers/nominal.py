"""Nominal model-based law: consensus PD on top of exact feedforward.

A plain reference law (computed torque for the angle stage, inverse-model feedforward for the
position stage). It is not one of the paper's controllers; it is the baseline of the pipeline
and the simplest example of the :class:`Controller` interface.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import exact
from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .base import Controller
from .common import ACCEL_SOURCES, check_dt, local_errors

__all__ = ['NominalController', 'NominalParams']


@dataclass(frozen=True)
class NominalParams:
    """Gains of the nominal law.

    Attributes:
        kp: consensus position gain [1/s^2].
        kd: consensus velocity gain [1/s].
        accel_source: neighbours' accelerations: ``'leader'`` (``a_0`` where the follower is
            pinned, else its local estimate, :mod:`~hydro_sync_nodes.core.neighbours`) or ``'estimate'``.
    """

    kp: float = param(25.0, 'consensus position gain', unit='1/s^2', ge=0.0, finite=False)
    kd: float = param(10.0, 'consensus velocity gain', unit='1/s', ge=0.0, finite=False)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)


class NominalController(Controller):
    """``a_cmd = (ff - kp e_p - kd e_v) / d_i`` mapped through the nominal plant model."""

    name = 'nominal'
    label = 'nominal'
    lane_form = True
    compared_by_default = False
    stages = ('position', 'angle')
    Params = NominalParams

    def __init__(self, params: NominalParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        self.diagnostic_names = tuple(f'e_p/{j}' for j in model.joint_names) + tuple(
            f'e_v/{j}' for j in model.joint_names
        )

    def reset(self) -> None:
        """Stateless law: nothing to reset."""

    def step(self, inp: ControlInput) -> ControlOutput:
        check_dt(inp.dt)
        p = self.params
        e_p_l, e_v_l, ff_l, degree = local_errors(inp, self.local, 'consensus', p.accel_source)
        e_p, e_v = np.array(e_p_l), np.array(e_v_l)
        if degree > 0.0:
            a_cmd = (np.array(ff_l) - p.kp * e_p - p.kd * e_v) / degree
        else:
            a_cmd = -p.kd * inp.own.velocity  # no information at all: brake
        q, qd = inp.own.position, inp.own.velocity
        if self.stage == 'position':
            m = self.model.position_model()
            u = (m.mass * a_cmd + m.damping * qd) / m.gain
        else:
            u = (exact.matvec(self.model.mass_matrix(q), a_cmd) + exact.matvec(self.model.coriolis_matrix(q, qd), qd)
                 + self.model.gravity(q))
        diag = dict(zip(self.diagnostic_names, e_p_l + e_v_l))
        return ControlOutput(u=np.asarray(u, dtype=float), acceleration=a_cmd, diagnostics=diag)
