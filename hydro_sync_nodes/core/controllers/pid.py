"""PID baseline of paper A (spec 4.3) with explicit anti-windup.

Per joint, with ``err = -e_p`` (reference minus measurement) and ``derr = -e_v``:

    u_unsat = u_ff + Kp err + I + Kd derr,    u = clip(u_unsat, -u_limit, u_limit)

where ``I`` is the integral term in output units (``dI/dt = Ki err``, so changing ``Ki`` does not
bump the output), and ``u_ff`` the optional model feedforward (off by default, spec 4.3):
``(m_hat a_ref + c_hat v) / b`` on the position stage, ``M a_ref + C qd + G`` on the angle stage.
The output is in valve units on the position stage and in N m on the angle stage (independent
joint PID, not mapped through the inertia). The derivative acts on the measured velocity error.

After computing ``u`` the integral advances over ``dt`` (forward Euler) by the chosen strategy,
as in control_toolbox:

* ``none``: ``I += dt Ki err``;
* ``back_calculation``: ``I += dt (Ki err + (u - u_unsat) / T_t)`` (only when ``Ki > 0``), with the tracking time
  constant ``T_t`` = ``tracking_time_constant``, or, when that is 0, ``sqrt(Kd / Ki)`` (``Kd > 0``)
  or ``Kp / Ki`` (``Kd = 0``);
* ``conditional_integration``: ``I += dt Ki err`` unless the output is saturated and ``err``
  drives it further into saturation (``err (u_unsat - u) > 0``);

and is then clamped to ``[-i_clamp, i_clamp]`` (if ``i_clamp > 0``). ``u_limit`` is the actuator
saturation the controller knows about (0: none); without it the three strategies coincide.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import exact, lanes
from ..errors import ConfigError
from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .baseline import BaselineController
from .common import ACCEL_SOURCES, ERROR_MODES, check_dt, per_lane

__all__ = ['ANTIWINDUP_STRATEGIES', 'PidController', 'PidParams']

ANTIWINDUP_STRATEGIES = ('none', 'back_calculation', 'conditional_integration')


@dataclass(frozen=True)
class PidParams:
    """Gains of the PID baseline.

    Attributes:
        Kp: proportional gain [output unit per unit of e_p], >= 0.
        Ki: integral gain [output unit per (unit of e_p * s)], >= 0.
        Kd: derivative gain [output unit per unit of e_v], >= 0.
        antiwindup: ``'none'``, ``'back_calculation'`` or ``'conditional_integration'``.
        u_limit: the saturation ``|u| <= u_limit`` the anti-windup acts at [output unit], >= 0; 0:
            the follower's actuator saturation where the law knows its actuator (none if unbounded).
        i_clamp: integral clamp ``|I| <= i_clamp`` [output unit], >= 0 (0: none).
        tracking_time_constant: back-calculation ``T_t`` [s], >= 0 (0: derived from the gains).
        feedforward: add the model feedforward ``u_ff``.
        error: ``'auto'`` (tracking where pinned, as spec 4; consensus otherwise), ``'tracking'``
            or ``'consensus'``.
        accel_source: neighbours' accelerations: ``'leader'`` (``a_0`` where the follower is
            pinned, else its local estimate, :mod:`~hydro_sync_nodes.core.neighbours`) or ``'estimate'``.
    """

    Kp: float = param(40.0, 'proportional gain', unit='output unit per unit of e_p', ge=0.0)
    Ki: float = param(10.0, 'integral gain', unit='output unit per (unit of e_p * s)', ge=0.0)
    Kd: float = param(12.0, 'derivative gain', unit='output unit per unit of e_v', ge=0.0)
    antiwindup: str = param('conditional_integration', 'anti-windup strategy', choices=ANTIWINDUP_STRATEGIES)
    u_limit: float = param(0.0, 'saturation the anti-windup acts at (0: the known actuator saturation, if any)',
                           unit='output unit', ge=0.0)
    i_clamp: float = param(0.0, 'integral clamp |I| <= i_clamp (0: none)', unit='output unit', ge=0.0)
    tracking_time_constant: float = param(0.0, 'back-calculation time constant T_t (0: derived from the gains)',
                                          unit='s', ge=0.0)
    feedforward: bool = param(False, 'add the model feedforward u_ff')
    error: str = param('auto', 'error definition (auto: tracking where pinned, else consensus)', choices=ERROR_MODES)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)

    def validate(self) -> None:
        if self.antiwindup == 'back_calculation' and self.Ki > 0.0 and self.tracking_time_constant == 0.0 \
                and self.Kd == 0.0 and self.Kp == 0.0:
            raise ConfigError('tracking_time_constant must be > 0 when Kp = Kd = 0 with back_calculation')

    def tracking_time(self) -> float:
        """Effective back-calculation time constant ``T_t`` [s] (inf when ``Ki = 0``)."""
        if self.tracking_time_constant > 0.0:
            return self.tracking_time_constant
        if self.Ki == 0.0:
            return math.inf
        if self.Kd > 0.0:
            return math.sqrt(self.Kd / self.Ki)
        return self.Kp / self.Ki


class PidController(BaselineController):
    """Per-joint PID with integral anti-windup."""

    name = 'pid'
    label = 'PID'
    lane_form = True
    tuned_gains = ('Kp', 'Ki', 'Kd')
    Params = PidParams

    def __init__(self, params: PidParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        saturation = math.inf if self.actuator is None else self.actuator.saturation
        self._u_lim = lanes.where(params.u_limit > 0.0, params.u_limit, saturation)
        self._i_lim = lanes.where(params.i_clamp > 0.0, params.i_clamp, math.inf)
        # 1 / T_t where back-calculation can use it (T_t = 0, possible with Kp = Kd = 0, is refused for it)
        self._inv_tt = per_lane(params, lambda p: 1.0 / p.tracking_time() if 0.0 < p.tracking_time() < math.inf
                                else 0.0)
        self._strategy = params.antiwindup
        self.diagnostic_names = tuple(f'i_term/{j}' for j in self.joints) + tuple(
            f'u_unsat/{j}' for j in self.joints
        )
        self.reset()

    def reset(self) -> None:
        """Integral terms back to 0."""
        self.i_term: list[float] = [0.0] * self.n

    def step(self, inp: ControlInput) -> ControlOutput:
        dt = check_dt(inp.dt)
        p = self.params
        n = self.n
        e_p, e_v, a_ref, informed = self._errors(inp)
        if self.feedforward:
            if self.stage == 'position':
                ff = [(self._m * a_ref[0] + self._c * lanes.rows(inp.own.velocity)[0]) * self._inv_b]
            else:
                q, qd = inp.own.position, inp.own.velocity
                ff = (exact.matvec(self.model.mass_matrix(q), a_ref) + exact.matvec(self.model.coriolis_matrix(q, qd), qd)
                      + self.model.gravity(q)).tolist()
        else:
            ff = [0.0] * n
        kp, ki, kd, lim = p.Kp, p.Ki, p.Kd, self._u_lim
        I = self.i_term
        i_used = list(I)
        u = [0.0] * n
        u_unsat = [0.0] * n
        for k in range(n):
            err = -e_p[k]
            uu = ff[k] + kp * err + I[k] - kd * e_v[k]
            uk = lanes.clip(uu, -lim, lim)
            u_unsat[k] = uu
            u[k] = uk
            if not informed:
                continue
            integrated = I[k] + dt * ki * err
            if self._strategy == 'conditional_integration':
                # saturated and the error pushes further into saturation: hold the integral
                integrated = lanes.where((uk != uu) & (err * (uu - uk) > 0.0), I[k], integrated)
            I[k] = integrated
            if self._strategy == 'back_calculation' and lanes.any_true(ki > 0.0):
                I[k] += lanes.where(ki > 0.0, dt * self._inv_tt * (uk - uu), 0.0)
            I[k] = lanes.clip(I[k], -self._i_lim, self._i_lim)
        u_arr = np.array(u)
        if self.stage == 'position':
            v = lanes.rows(inp.own.velocity)[0]
            acc = np.array(((self._b * u[0] - self._c * v) / self._m,))
        else:
            q, qd = inp.own.position, inp.own.velocity
            acc = exact.solve(self.model.mass_matrix(q),
                              u_arr - exact.matvec(self.model.coriolis_matrix(q, qd), qd) - self.model.gravity(q))
        return ControlOutput(u=u_arr, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, i_used + u_unsat)))
