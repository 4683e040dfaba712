"""Fixed-time reaching sliding-mode control (Polyakov), paper A's Fixed-Time baseline (spec 4.4).

    s = e_v + lam e_p,    u = u_eq - k1 sig^alpha(s) - k2 sig^beta(s),    0 < alpha < 1 < beta,

with ``sig^p(s) = |s|^p sign(s)``. For ``ds/dt = -k1 sig^alpha(s) - k2 sig^beta(s)`` the settling
time is bounded independently of ``s(0)``:

    T <= 1 / (k1 (1 - alpha)) + 1 / (k2 (beta - 1))      (:func:`fixed_time_bound`).

On the position stage with feedforward the reaching dynamics are ``ds/dt = -(b/m_hat)(...)``, so
pass the model's ``gain / mass`` as ``input_scale`` (1 for the normalized cylinder).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .baseline import BaselineController
from .common import ACCEL_SOURCES, ERROR_MODES, check_dt, sig_f

__all__ = ['FixedTimeSmcController', 'FixedTimeSmcParams', 'fixed_time_bound']


@dataclass(frozen=True)
class FixedTimeSmcParams:
    """Gains of the fixed-time SMC baseline.

    Attributes:
        k1: gain of the ``sig^alpha`` term (valve units; rad/s^2 on the angle stage), > 0.
        k2: gain of the ``sig^beta`` term, > 0.
        alpha: exponent in (0, 1).
        beta: exponent > 1.
        lam: sliding-surface slope [1/s], > 0.
        feedforward: use the model feedforward ``u_eq``.
        error: ``'auto'`` (tracking where pinned, as spec 4; consensus otherwise), ``'tracking'``
            or ``'consensus'``.
        accel_source: neighbours' accelerations: ``'leader'`` (``a_0`` where the follower is
            pinned, else its local estimate, :mod:`~hydro_sync_nodes.core.neighbours`) or ``'estimate'``.
    """

    k1: float = param(3.0, 'gain of the sig^alpha term', unit='valve units (rad/s^2 on the angle stage)', gt=0.0)
    k2: float = param(3.0, 'gain of the sig^beta term', gt=0.0)
    alpha: float = param(0.5, 'exponent of the sig^alpha term', gt=0.0, lt=1.0)
    beta: float = param(1.5, 'exponent of the sig^beta term', gt=1.0)
    lam: float = param(0.8, 'sliding-surface slope', unit='1/s', gt=0.0)
    feedforward: bool = param(True, 'use the model feedforward u_eq')
    error: str = param('auto', 'error definition (auto: tracking where pinned, else consensus)', choices=ERROR_MODES)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)


def fixed_time_bound(params: FixedTimeSmcParams, input_scale: float = 1.0) -> float:
    """Polyakov bound on the reaching time of ``s = 0`` [s], independent of ``s(0)``.

    ``input_scale`` multiplies both gains (``b/m_hat`` on the position stage, 1 on the angle stage).
    """
    k1 = params.k1 * input_scale
    k2 = params.k2 * input_scale
    if not (k1 > 0.0 and k2 > 0.0):
        return float('inf')
    return 1.0 / (k1 * (1.0 - params.alpha)) + 1.0 / (k2 * (params.beta - 1.0))


class FixedTimeSmcController(BaselineController):
    """Fixed-time SMC per joint; :meth:`reaching_time_bound` reports the fixed-time bound."""

    name = 'fixed_time_smc'
    label = 'Fixed-Time'
    lane_form = True
    tuned_gains = ('k1', 'k2', 'lam')
    Params = FixedTimeSmcParams

    def __init__(self, params: FixedTimeSmcParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        self.diagnostic_names = tuple(f's/{j}' for j in self.joints)

    def reaching_time_bound(self) -> float:
        """Fixed-time bound of this follower's reaching phase [s].

        It holds for the nominal model with feedforward and no disturbance (angle stage: the
        switching terms act as joint accelerations, so the gains enter unscaled).
        """
        scale = self._b / self._m if self.stage == 'position' else 1.0
        return fixed_time_bound(self.params, scale)

    def reset(self) -> None:
        """Stateless law: nothing to reset."""

    def step(self, inp: ControlInput) -> ControlOutput:
        check_dt(inp.dt)
        p = self.params
        lam, k1, k2, al, be = p.lam, p.k1, p.k2, p.alpha, p.beta
        e_p, e_v, a_ref, _ = self._errors(inp)
        s = [e_v[k] + lam * e_p[k] for k in range(self.n)]
        a_eq = [a_ref[k] - lam * e_v[k] for k in range(self.n)]
        w = [k1 * sig_f(sk, al) + k2 * sig_f(sk, be) for sk in s]
        u, acc = self._command(inp, a_eq, w)
        return ControlOutput(u=u, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, s)))
