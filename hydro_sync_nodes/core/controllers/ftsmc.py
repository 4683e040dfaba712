"""Paper A's proposed distributed adaptive sliding-mode consensus law, both stages.

Both stages use the local consensus errors of spec 1.2 (``eps_i``, ``deps_i``, feedforward
``ff_i = sum_j a_ij a_hat_j + b_i a_0`` and effective degree ``d_i``; missing neighbours are left
out). ``sw`` is ``tanh(s/phi)`` by default (``switch``: ``tanh`` | ``sat`` | ``sign``).

*Position stage* (spec 3.4), per follower:

    s = deps + lambda1 eps + lambda2 psi(eps),     psi(e) = |e|^gamma tanh(k_t e),
    psi'(e) = gamma |e|^(gamma-1) |tanh(k_t e)| + k_t |e|^gamma sech^2(k_t e),  psi'(0) = 0,
    a_cmd = (ff - (lambda1 + lambda2 psi'(eps)) deps - K1_hat sw(s) - K2 s) / d_i,
    u = (m_hat a_cmd + c_hat v - d_hat) / b,
    dK1_hat/dt = gamma_a |s| - sigma_a (K1_hat - K1_0),  K1_hat projected onto [K_min, K_max]

(``d_hat`` from the scalar observer of spec 4.6 if ``use_do``, else 0).

*Angle stage* (spec 2.3), per follower with ``q`` in R^n:

    s = deps + lam eps,    phi_r = 1 + |qd| + |qd|^2,
    a_cmd = (ff - lam deps - (k0 + theta_hat phi_r) sw(s) - k_s s) / d_i,
    tau = M(q) a_cmd + C(q, qd) qd + G(q) (- d_hat if use_do, Euler-Lagrange observer of spec 4.6),
    dtheta_hat/dt = gamma_theta |s| phi_r - sigma_theta theta_hat,   theta_hat(0) = 0.

Adaptive states advance with forward Euler over ``dt`` after the command is computed (the
position gain is clipped into its bounds after each update). Without any information (no
leader, every neighbour missing) the law brakes (``a_cmd = -K2 v`` or ``-k_s qd``) and freezes
adaptation.

:func:`reaching_time_bound` gives the finite-time reaching bound of spec 3.4.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .. import exact, lanes
from ..errors import ConfigError
from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .base import Controller
from .common import ACCEL_SOURCES, SWITCHES, check_dt, local_errors, make_switch
from .dobc import OBSERVER_INPUTS, ElDisturbanceObserver, ScalarDisturbanceObserver

__all__ = ['FtsmcController', 'FtsmcParams', 'fractional_term', 'reaching_time_bound']


@dataclass(frozen=True)
class FtsmcParams:
    """Gains of the proposed law (spec 3.4 position stage, spec 2.3 angle stage; defaults [A]).

    Position stage:
        lambda1: linear surface weight [1/s], > 0.
        lambda2: fractional-power surface weight, >= 0.
        gamma: exponent of ``|e|^gamma``, in (0, 1).
        k_t: tanh slope replacing ``sign`` inside ``psi`` [1/unit of e], > 0.
        K2: linear reaching gain [1/s], >= 0.
        phi: tanh boundary layer of the reaching term [unit of s], > 0.
        K1_0: initial adaptive reaching gain ``K1_hat(0)`` and leakage target, in [K_min, K_max].
        gamma_a: adaptation rate of ``K1_hat``, >= 0.
        K_min: lower projection bound of ``K1_hat``, >= 0.
        K_max: upper projection bound of ``K1_hat``, >= K_min.
        sigma_a: leakage rate [1/s] towards ``K1_0``, >= 0 (0: none). Default 0.1: without it
            ``K1_hat`` integrates the noise in ``|s|`` and drifts to ``K_max`` (docs/conventions.md).
        dead_zone: adapt only while ``|s| > dead_zone`` [unit of s], >= 0 (0: always).

    Both stages:
        switch: ``'tanh'`` (spec default), ``'sat'`` or ``'sign'`` for the reaching term.
        use_do: subtract a disturbance-observer estimate (spec 4.6 observer of the stage).
        L_do: observer gain [1/s], > 0.
        observer_input: what the observer integrates, ``'applied'`` (the command through the law's copy of
            the actuator, as the plant receives it: DOBC's default) or ``'commanded'``.
        accel_source: neighbours' accelerations: ``'leader'`` (spec default) (``a_0`` where the follower is
            pinned, else its local estimate, :mod:`~hydro_sync_nodes.core.neighbours`) or ``'estimate'``.

    Angle stage:
        angle_lam: surface slope ``lambda`` [1/s], > 0.
        angle_k0: constant switching gain ``k0`` [rad/s^2], >= 0.
        angle_k_s: linear reaching gain ``k_s`` [1/s], >= 0.
        angle_phi: boundary layer ``varphi`` [rad/s], > 0.
        angle_gamma_theta: adaptation rate ``gamma_theta``, >= 0.
        angle_sigma_theta: sigma-modification rate ``sigma_theta`` [1/s], >= 0.
    """

    lambda1: float = param(2.0, 'linear surface weight', unit='1/s', gt=0.0)
    lambda2: float = param(1.0, 'fractional-power surface weight', ge=0.0)
    gamma: float = param(0.6, 'exponent of |e|^gamma', gt=0.0, lt=1.0)
    k_t: float = param(20.0, 'tanh slope replacing sign inside psi', unit='1/unit of e', gt=0.0)
    K2: float = param(5.0, 'linear reaching gain', unit='1/s', ge=0.0)
    phi: float = param(0.02, 'tanh boundary layer of the reaching term', unit='unit of s', gt=0.0)
    K1_0: float = param(1.2, 'initial adaptive reaching gain K1_hat(0) and leakage target, in [K_min, K_max]')
    gamma_a: float = param(5.0, 'adaptation rate of K1_hat', ge=0.0)
    K_min: float = param(0.0, 'lower projection bound of K1_hat', ge=0.0)
    K_max: float = param(20.0, 'upper projection bound of K1_hat, >= K_min')
    sigma_a: float = param(0.1, 'leakage rate towards K1_0 (0: none)', unit='1/s', ge=0.0)
    dead_zone: float = param(0.0, 'adapt only while |s| > dead_zone (0: always)', unit='unit of s', ge=0.0)
    switch: str = param('tanh', 'switching function of the reaching term (spec: tanh)', choices=SWITCHES)
    use_do: bool = param(False, 'subtract a disturbance-observer estimate (spec 4.6)')
    L_do: float = param(20.0, 'observer gain', unit='1/s', gt=0.0)
    observer_input: str = param('applied', 'input the observer integrates (applied: after the actuator model)',
                                choices=OBSERVER_INPUTS)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)
    angle_lam: float = param(5.0, 'angle-stage surface slope lambda', unit='1/s', gt=0.0)
    angle_k0: float = param(2.0, 'angle-stage constant switching gain k0', unit='rad/s^2', ge=0.0)
    angle_k_s: float = param(20.0, 'angle-stage linear reaching gain k_s', unit='1/s', ge=0.0)
    angle_phi: float = param(0.05, 'angle-stage boundary layer varphi', unit='rad/s', gt=0.0)
    angle_gamma_theta: float = param(10.0, 'angle-stage adaptation rate gamma_theta', ge=0.0)
    angle_sigma_theta: float = param(0.1, 'angle-stage sigma-modification rate sigma_theta', unit='1/s', ge=0.0)

    def validate(self) -> None:
        if not self.K_max >= self.K_min:
            raise ConfigError(f'K_max must be >= K_min = {self.K_min}, got {self.K_max}')
        if not self.K_min <= self.K1_0 <= self.K_max:
            raise ConfigError(f'K1_0 must be in [K_min, K_max] = [{self.K_min}, {self.K_max}], got {self.K1_0}')


def fractional_term(e: lanes.Value, gamma: float, k_t: float) -> tuple[lanes.Value, lanes.Value]:
    """``(psi(e), psi'(e))`` with ``psi(e) = |e|^gamma tanh(k_t e)`` (both 0 at ``e = 0``), of a float or lanes.

    ``psi'`` uses ``sech^2 = 1 - tanh^2`` so that it stays finite for any ``e``.
    """
    a = abs(e)
    ag = lanes.power(a, gamma)
    th = lanes.tanh(k_t * a)
    return lanes.copysign(ag * th, e), gamma * ag / lanes.where(a > 0.0, a, 1.0) * th + k_t * ag * (1.0 - th * th)


def reaching_time_bound(
    params: FtsmcParams,
    s0: float | Sequence[float] | np.ndarray,
    *,
    residual: float = 0.0,
    weight: float = 1.0,
    stage: str = 'position',
) -> float:
    """Finite-time reaching bound of spec 3.4 [s].

    From ``dV/dt <= -kappa1 |s| - kappa2 |s|^2`` (``V = s^T s / 2``) with
    ``kappa1 = weight * K1 - residual`` and ``kappa2 = weight * K2``:

        T_reach <= ln(1 + kappa2 |s(0)| / kappa1) / kappa2      (|s(0)| / kappa1 if kappa2 = 0).

    ``K1`` is the lower bound of the switching gain (``K1_0`` on the position stage, since the
    adaptive gain never falls below it; ``angle_k0`` on the angle stage, since ``theta_hat >= 0``)
    and ``K2`` the linear gain (``K2`` or ``angle_k_s``). ``s0`` is ``s(0)`` of one follower or the
    stacked vector of all followers; ``residual`` bounds the unmatched uncertainty. The bound is
    exact for ``switch='sign'``; with ``tanh``/``sat`` it bounds the time to reach the boundary
    layer when ``K1`` is read as ``K1 tanh(1)`` resp. ``K1`` outside ``|s| > phi``.
    Returns ``inf`` if ``kappa1 <= 0``.
    """
    s0 = np.atleast_1d(np.asarray(s0, dtype=float))
    norm = math.sqrt(exact.dot(s0, s0))
    if stage == 'angle':
        k1, k2 = params.angle_k0, params.angle_k_s
    else:
        k1, k2 = params.K1_0, params.K2
    kappa1 = weight * k1 - residual
    kappa2 = weight * k2
    if not kappa1 > 0.0:
        return math.inf
    if norm == 0.0:
        return 0.0
    if kappa2 <= 0.0:
        return norm / kappa1
    return math.log1p(kappa2 * norm / kappa1) / kappa2


class FtsmcController(Controller):
    """Distributed adaptive finite-time sliding-mode consensus (position and angle stage)."""

    name = 'ftsmc'
    label = 'FTSMC(C)'
    lane_form = True
    tuned_gains = ('lambda1', 'K2', 'gamma_a')
    stages = ('position', 'angle')
    Params = FtsmcParams
    needs_leader = False

    def __init__(self, params: FtsmcParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        stage = self.stage
        self.joints = tuple(model.joint_names)
        self.n = len(self.joints)
        names = [f's/{j}' for j in self.joints]
        if stage == 'position':
            if self.n != 1:
                raise ConfigError(f"controller 'ftsmc' expects one joint on the position stage, got {self.n}")
            pm = model.position_model()
            self._m, self._c, self._b = float(pm.mass), float(pm.damping), float(pm.gain)
            if not (self._m > 0.0 and self._b != 0.0):
                raise ConfigError("controller 'ftsmc' needs a nominal mass > 0 and a non-zero input gain")
            self._sw = make_switch(params.switch, params.phi)
            names.append('K1_hat')
            self.observer: ScalarDisturbanceObserver | ElDisturbanceObserver | None = (
                ScalarDisturbanceObserver(params.L_do, self._m, self._c, self._b) if params.use_do else None
            )
        else:
            self._sw = make_switch(params.switch, params.angle_phi)
            names.append('theta_hat')
            self.observer = ElDisturbanceObserver(params.L_do, model) if params.use_do else None
        if params.use_do:
            names += [f'd_hat/{j}' for j in self.joints]
        self.diagnostic_names = tuple(names)
        self.reset()

    def reset(self) -> None:
        """Adaptive gain to its initial value, observer to ``d_hat = 0``, ``s(0)`` forgotten."""
        self.K1_hat = lanes.value(self.params.K1_0)
        self.theta_hat = 0.0
        self.s0: float | None = None
        self.t0: float | None = None
        if self.observer is not None:
            self.observer.reset()
        if self.actuator is not None:
            self.actuator.reset()

    def _observed(self, u: np.ndarray, dt: float) -> np.ndarray:
        """The input the disturbance observer integrates (``observer_input``)."""
        return self.applied_input(u, dt) if self.params.observer_input == 'applied' else u

    def reaching_time_bound(self) -> float:
        """Spec 3.4 bound for this follower without residual uncertainty, from ``s(0)`` at the first step
        with all its information (:meth:`reaching`) [s] (NaN before that step)."""
        if self.s0 is None:
            return math.nan
        return reaching_time_bound(self.params, self.s0, stage=self.stage)

    def reaching(self) -> dict[str, float]:
        """The start of the reaching phase: ``t0`` [s], the first step at which the follower had every
        neighbour's data and, if pinned, the leader's, ``s0`` (``|s|`` there on the angle stage) and the
        nominal bound (NaN before that step)."""
        return {'t0': math.nan if self.t0 is None else float(self.t0),
                's0': math.nan if self.s0 is None else float(self.s0), 'bound': float(self.reaching_time_bound())}

    def _informed(self, inp: ControlInput) -> bool:
        """Every neighbour's data and, if pinned, the leader's."""
        return (inp.leader is not None or not self.local.pinned) and all(
            nb is not None for nb in inp.neighbours.values())

    def step(self, inp: ControlInput) -> ControlOutput:
        dt = check_dt(inp.dt)
        if self.stage == 'position':
            return self._step_position(inp, dt)
        return self._step_angle(inp, dt)

    # ------------------------------------------------------------------ position stage (spec 3.4)

    def _step_position(self, inp: ControlInput, dt: float) -> ControlOutput:
        p = self.params
        e_p, e_v, ff, degree = local_errors(inp, self.local, 'consensus', p.accel_source)
        v = lanes.rows(inp.own.velocity)[0]
        k1 = self.K1_hat
        if degree > 0.0:
            e, ev = e_p[0], e_v[0]
            psi, dpsi = fractional_term(e, p.gamma, p.k_t)
            s = ev + p.lambda1 * e + p.lambda2 * psi
            a_cmd = (ff[0] - (p.lambda1 + p.lambda2 * dpsi) * ev - k1 * self._sw(s) - p.K2 * s) / degree
            if self.s0 is None and self._informed(inp):
                self.s0, self.t0 = s, inp.t
        else:
            s = 0.0
            a_cmd = -p.K2 * v
        u = (self._m * a_cmd + self._c * v) / self._b
        values = [s, k1]
        obs = self.observer
        if obs is not None:
            d_hat = obs.estimate(v)
            u -= d_hat / self._b
            obs.update(v, lanes.rows(self._observed(np.array((u,)), dt))[0], dt)
            values.append(d_hat)
        if degree > 0.0:
            rate = p.gamma_a * abs(s)
            if lanes.any_true(p.dead_zone != 0.0):  # a lane without a dead zone keeps its bits
                rate = lanes.where(abs(s) > p.dead_zone, rate, 0.0)
            if lanes.any_true(p.sigma_a != 0.0):  # rate >= 0: a lane with sigma_a = 0 keeps its bits
                rate -= p.sigma_a * (k1 - p.K1_0)
            self.K1_hat = lanes.clip(k1 + dt * rate, p.K_min, p.K_max)
        return ControlOutput(
            u=np.array((u,)), acceleration=np.array((a_cmd,)), diagnostics=dict(zip(self.diagnostic_names, values))
        )

    # ------------------------------------------------------------------ angle stage (spec 2.3)

    def _step_angle(self, inp: ControlInput, dt: float) -> ControlOutput:
        p = self.params
        n = self.n
        e_p, e_v, ff, degree = local_errors(inp, self.local, 'consensus', p.accel_source)
        q, qd = inp.own.position, inp.own.velocity
        qd_l = qd.tolist()
        qn = math.sqrt(exact.dot(qd_l, qd_l))
        phi_r = 1.0 + qn + qn * qn
        theta = self.theta_hat
        if degree > 0.0:
            lam, ks = p.angle_lam, p.angle_k_s
            gain = p.angle_k0 + theta * phi_r
            sw = self._sw
            s = [e_v[k] + lam * e_p[k] for k in range(n)]
            inv = 1.0 / degree
            a_cmd = [(ff[k] - lam * e_v[k] - gain * sw(s[k]) - ks * s[k]) * inv for k in range(n)]
            s_norm = math.sqrt(exact.dot(s, s))
            if self.s0 is None and self._informed(inp):
                self.s0, self.t0 = s_norm, inp.t
        else:
            s = [0.0] * n
            a_cmd = [-p.angle_k_s * w for w in qd_l]
            s_norm = 0.0
        acc = np.array(a_cmd)
        model = self.model
        mm = model.mass_matrix(q)
        cc = model.coriolis_matrix(q, qd)
        g = model.gravity(q)
        tau = exact.matvec(mm, acc) + exact.matvec(cc, qd) + g
        values = s + [theta]
        obs = self.observer
        if obs is not None:
            d_hat = obs.estimate(q, qd, mm)
            tau = tau - d_hat
            obs.update(q, qd, self._observed(tau, dt), dt, cc, g)
            values += d_hat.tolist()
        if degree > 0.0:
            self.theta_hat = theta + dt * (p.angle_gamma_theta * s_norm * phi_r - p.angle_sigma_theta * theta)
        return ControlOutput(u=tau, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, values)))
