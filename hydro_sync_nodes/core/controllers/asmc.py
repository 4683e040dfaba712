"""Adaptive sliding-mode control with a boundary layer, paper A's ASMC baseline (spec 4.5).

    s = e_v + lam e_p,    u = u_eq - K_hat sat(s / phi),    dK_hat/dt = gamma_K |s|

per joint, discretized with forward Euler: the command of step ``k`` uses ``K_hat_k`` and then
``K_hat_{k+1} = clip(K_hat_k + h (gamma_K |s_k| - sigma (K_hat_k - K0)), K_min, K_max)`` with
``h = dt``. Options: a dead zone (adapt only while ``|s| > phi``), leakage ``sigma`` towards
``K0`` and an upper bound ``K_max``. :mod:`.etasmc` reuses this exact update at its events.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import lanes
from ..errors import ConfigError
from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .baseline import BaselineController
from .common import ACCEL_SOURCES, ERROR_MODES, SWITCHES, check_dt, make_switch

__all__ = ['AsmcController', 'AsmcParams']


@dataclass(frozen=True)
class AsmcParams:
    """Gains of the ASMC baseline.

    Attributes:
        K0: initial switching gain ``K_hat(0)`` (valve units; rad/s^2 on the angle stage), >= 0.
        gamma_K: adaptation rate of ``K_hat`` [1/(s * unit of s)], >= 0.
        phi: boundary-layer width [unit of s], > 0.
        lam: sliding-surface slope [1/s], > 0.
        switch: ``'sat'`` (spec), ``'tanh'`` or ``'sign'``.
        dead_zone: adapt only while ``|s| > phi``.
        leakage: leakage rate ``sigma`` towards ``K0`` [1/s], >= 0 (0: none). Default 0.1, which
            bounds ``K_hat`` under noise and repeated steps (docs/conventions.md).
        K_min: lower bound of ``K_hat``, >= 0 and <= K0.
        K_max: upper bound of ``K_hat``, >= K0; 0 means unbounded.
        feedforward: use the model feedforward ``u_eq``.
        error: ``'auto'`` (tracking where pinned, as spec 4; consensus otherwise), ``'tracking'``
            or ``'consensus'``.
        accel_source: neighbours' accelerations: ``'leader'`` (``a_0`` where the follower is
            pinned, else its local estimate, :mod:`~hydro_sync_nodes.core.neighbours`) or ``'estimate'``.
    """

    K0: float = param(1.2, 'initial switching gain K_hat(0)', unit='valve units (rad/s^2 on the angle stage)', ge=0.0)
    gamma_K: float = param(2.0, 'adaptation rate of K_hat', unit='1/(s * unit of s)', ge=0.0)
    phi: float = param(0.05, 'boundary-layer width', unit='unit of s', gt=0.0)
    lam: float = param(0.8, 'sliding-surface slope', unit='1/s', gt=0.0)
    switch: str = param('sat', 'switching function replacing sign(s) (spec: sat)', choices=SWITCHES)
    dead_zone: bool = param(False, 'adapt only while |s| > phi')
    leakage: float = param(0.1, 'leakage rate sigma towards K0 (0: none)', unit='1/s', ge=0.0)
    K_min: float = param(0.0, 'lower bound of K_hat, <= K0', ge=0.0)
    K_max: float = param(0.0, 'upper bound of K_hat, >= K0 (0: unbounded)')
    feedforward: bool = param(True, 'use the model feedforward u_eq')
    error: str = param('auto', 'error definition (auto: tracking where pinned, else consensus)', choices=ERROR_MODES)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)

    def validate(self) -> None:
        if not self.K_min <= self.K0:
            raise ConfigError(f'K_min must be in [0, K0 = {self.K0}], got {self.K_min}')
        if not (self.K_max == 0.0 or self.K_max >= self.K0):
            raise ConfigError(f'K_max must be 0 (unbounded) or >= K0 = {self.K0}, got {self.K_max}')


class AsmcController(BaselineController):
    """ASMC, ``u = u_eq - K_hat sat(s/phi)`` with an adaptive gain per joint."""

    name = 'asmc'
    label = 'ASMC'
    lane_form = True
    tuned_gains = ('K0', 'gamma_K', 'lam')
    Params = AsmcParams

    def __init__(self, params: AsmcParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        self._sw = make_switch(params.switch, params.phi)
        self._k_max = lanes.where(params.K_max > 0.0, params.K_max, float('inf'))
        self.diagnostic_names = tuple(f's/{j}' for j in self.joints) + tuple(f'K_hat/{j}' for j in self.joints)
        self.reset()

    def reset(self) -> None:
        """Gains back to ``K0``."""
        self.K_hat: list[lanes.Value] = [lanes.value(self.params.K0)] * self.n

    def _law(self, inp: ControlInput, e_v: list[float], a_ref: list[float], s: list[float], h: float,
             informed: bool) -> tuple[np.ndarray, np.ndarray]:
        """Command from the current gains, then the gain update over ``h`` seconds."""
        p = self.params
        lam, sw = p.lam, self._sw
        n = self.n
        K = self.K_hat
        a_eq = [a_ref[k] - lam * e_v[k] for k in range(n)]
        w = [K[k] * sw(s[k]) for k in range(n)]
        u, acc = self._command(inp, a_eq, w)
        if informed:
            g, sigma, k0, phi = p.gamma_K, p.leakage, p.K0, p.phi
            k_min, k_max, dead = p.K_min, self._k_max, p.dead_zone
            for k in range(n):
                a = abs(s[k])
                rate = lanes.where(a > phi, g * a, 0.0) if dead else g * a
                if lanes.any_true(sigma != 0.0):  # rate >= 0: a lane with no leakage keeps its bits
                    rate -= sigma * (K[k] - k0)
                K[k] = lanes.clip(K[k] + h * rate, k_min, k_max)
        return u, acc

    def step(self, inp: ControlInput) -> ControlOutput:
        dt = check_dt(inp.dt)
        lam = self.params.lam
        e_p, e_v, a_ref, informed = self._errors(inp)
        s = [e_v[k] + lam * e_p[k] for k in range(self.n)]
        k_used = list(self.K_hat)
        u, acc = self._law(inp, e_v, a_ref, s, dt, informed)
        return ControlOutput(u=u, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, s + k_used)))
