"""Classical (Utkin-type) sliding-mode control, paper A's SMC baseline (spec 4.1).

    s = e_v + lam e_p,    u = u_eq - K sign(s)

with the model feedforward ``u_eq`` of spec 4 (see :mod:`.baseline` for the error definitions and
the angle-stage mapping). ``pure_switching=True`` drops ``u_eq`` (``u = -K sign(s)``), as does
``feedforward=False``.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .baseline import BaselineController
from .common import ACCEL_SOURCES, ERROR_MODES, SWITCHES, check_dt, make_switch

__all__ = ['SmcController', 'SmcParams']


@dataclass(frozen=True)
class SmcParams:
    """Gains of the SMC baseline.

    Attributes:
        K: switching gain (valve units; rad/s^2 on the angle stage), > 0 (spec 4.1: 1.2).
        lam: sliding-surface slope [1/s], > 0 (spec 4: 0.8).
        switch: ``'sign'`` (spec), ``'sat'`` or ``'tanh'``.
        phi: boundary-layer width of ``sat``/``tanh`` [same unit as s], > 0.
        pure_switching: drop the model feedforward (spec 4.1 option).
        feedforward: use the model feedforward ``u_eq`` (ignored when ``pure_switching``).
        error: ``'auto'`` (tracking where pinned, as spec 4; consensus otherwise), ``'tracking'``
            or ``'consensus'``.
        accel_source: neighbours' accelerations: ``'leader'`` (``a_0`` where the follower is
            pinned, else its local estimate, :mod:`~hydro_sync_nodes.core.neighbours`) or ``'estimate'``.
    """

    K: float = param(1.2, 'switching gain (spec 4.1: 1.2)', unit='valve units (rad/s^2 on the angle stage)', gt=0.0)
    lam: float = param(0.8, 'sliding-surface slope (spec 4: 0.8)', unit='1/s', gt=0.0)
    switch: str = param('sign', 'switching function replacing sign(s) (spec: sign)', choices=SWITCHES)
    phi: float = param(0.05, 'boundary-layer width of sat/tanh', unit='unit of s', gt=0.0)
    pure_switching: bool = param(False, 'drop the model feedforward (spec 4.1 option)')
    feedforward: bool = param(True, 'use the model feedforward u_eq (ignored when pure_switching)')
    error: str = param('auto', 'error definition (auto: tracking where pinned, else consensus)', choices=ERROR_MODES)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)


class SmcController(BaselineController):
    """Utkin SMC, ``u = u_eq - K sw(s)`` per joint."""

    name = 'smc'
    label = 'SMC'
    lane_form = True
    tuned_gains = ('K', 'lam')
    Params = SmcParams

    def __init__(self, params: SmcParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        self.feedforward = params.feedforward and not params.pure_switching
        self._sw = make_switch(params.switch, params.phi)
        self.diagnostic_names = tuple(f's/{j}' for j in self.joints)

    def reset(self) -> None:
        """Stateless law: nothing to reset."""

    def step(self, inp: ControlInput) -> ControlOutput:
        check_dt(inp.dt)
        p = self.params
        lam, K, sw = p.lam, p.K, self._sw
        e_p, e_v, a_ref, _ = self._errors(inp)
        s = [e_v[k] + lam * e_p[k] for k in range(self.n)]
        a_eq = [a_ref[k] - lam * e_v[k] for k in range(self.n)]
        w = [K * sw(sk) for sk in s]
        u, acc = self._command(inp, a_eq, w)
        return ControlOutput(u=u, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, s)))
