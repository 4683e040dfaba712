"""Observer-based adaptive robust control (ARC) of the 3-DOF hydraulic arm, paper B (spec 11).

Notation of spec 11; every vector is (3,) in joint order, ``J`` is the diagonal of ``dx/dq``,
``P_L = A1 P1 - A2 P2`` [N] the load pressure (force) and ``theta = [m_L, T_n (3), beta_e]``.

*Adaptive robust observer* (spec 11.3, no acceleration feedback), states ``y``, ``ys_dot`` and the
separate estimate ``theta_o = [m_L, T_n (3)]``:

    e_o1 = q - y,  e_o2 = qd - ys_dot,
    ys_ddot = M_o^-1 [J P_L + (K_o2 + K_o2s + k_os) e_o2 + theta_o2 - C_o(q, qd) ys_dot - G_o],
    dy/dt = ys_dot + k_o1 e_o1,   d(ys_dot)/dt = ys_ddot,
    dtheta_o/dt = Proj(-Gamma_o phi_o e_o2),  phi_o = [(M_L ys_ddot + C_L ys_dot + G_L)^T; -I].

*Step 1* (spec 11.2), with the observer velocity ``v = ys_dot`` wherever ``qd`` enters ``P_Ld``:

    z1 = q - q_d,  qr_dot = qd_d - k1 z1,  qr_ddot = qdd_d - k1 (v - qd_d),
    P_Ld = J^-1 [M_hat qr_ddot + C_hat(q, v) qr_dot + G_hat - theta_2] - J^-1 (K2 + k_s2)(v - qr_dot),

and ``z2 = qd - qr_dot`` (measured velocity), ``z3 = P_L - P_Ld``.

*Step 2* (spec 11.4): ``D = A1^2/V1 + A2^2/V2``,

    Q_Ldc = J z2 - theta_3 D J qd - dP_Ldc/dt,   Q_Ld = -Q_Ldc / theta_3 - (K3 + k_s3) z3 / theta_3min,

with ``dP_Ldc/dt`` from one central directional difference of ``P_Ld`` along
``(qd, ys_ddot, 1, dtheta/dt of the previous sample)`` with step ``fd_step``. The time direction
moves the reference by its own derivatives (``q_d +- h qd_d``, ``qd_d +- h qdd_d``,
``qdd_d +- h jerk``, the jerk being the backward difference of the reference acceleration when
``jerk_feedforward``). The valve command inverts the load-flow map (:func:`valve_inversion`) and
is saturated to ``±u_limit``.

*Adaptation* (spec 11.1): ``dtheta/dt = Proj(-Gamma (phi_2 z2 + phi_3 z3))`` with
``phi_2 = [(M_L qr_ddot + C_L qr_dot + G_L)^T; -I; 0]`` and the ``theta_3`` row of ``phi_3``
equal to ``(J z2 - dP_Ldc/dt) / theta_3``. ``theta_3`` is adapted as the normalized
``beta_e / beta_scale`` (scaling note of spec 11.1; ``beta_scale = 1`` adapts in Pa), so its
gain ``Gamma[4]`` acts on the normalized value. Its default is 3e-4, not the paper's printed 3:
with 3 on the normalized value (3e16 in Pa) the estimate switches between its projection bounds
about 7,000 times in 8 s of B0; with 3e-4 it is within 1.5 % of the true value from 1 s on and
leaves it only while a chamber sits at the 0 Pa clamp, where the pressure model does not hold
(docs/conventions.md, "The ARC bulk-modulus gain"). Projection is discontinuous: each forward-Euler
update is clipped into ``[theta_min, theta_max]`` (both estimates).

Without a leader sample the reference becomes the current pose at rest and adaptation freezes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import exact
from ..errors import ConfigError
from ..models import ArmStageModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .base import Controller
from .common import check_dt

__all__ = ['ArcController', 'ArcParams', 'load_flow', 'valve_inversion']


@dataclass(frozen=True)
class ArcParams:
    """Gains and bounds of the observer-based ARC; defaults: the paper's simulation set (spec 11.6).

    Attributes:
        k1: position-error gain [1/s], > 0.
        K2: step-1 gains (3,) [N m s/rad], > 0.
        K3: step-2 gains (3,) [1/s], > 0.
        k_o1: observer position gain [1/s], > 0.
        K_o2: observer velocity gains (3,) [N m s/rad], > 0.
        K_o2s: extra nonlinear observer gains (3,) [N m s/rad], >= 0 (spec default 0).
        k_os: robust observer feedback ``T_os = k_os e_o2`` [N m s/rad], >= 0 (default 0).
        k_s2: constant step-1 robust gain (``P_Lds2 = -J^-1 k_s2 z2``), >= 0 (default 0).
        k_s3: constant step-2 robust gain (``Q_Lds2 = -k_s3 z3 / theta_3min``), >= 0 (default 0).
        Gamma: adaptation gains (5,) for ``m_L``, ``T_n1..3``, ``beta_e / beta_scale``, >= 0; the
            paper's set except the last entry (3 printed, 3e-4 here: see the module notes).
        Gamma_o: observer adaptation gains (4,) for ``m_L``, ``T_n1..3``, >= 0 (the paper prints a
            fifth entry 0: the observer does not estimate ``beta_e``).
        theta0: initial estimates (5,) ``[m_L kg, T_n N m (3), beta_e Pa]``; the observer starts
            from the first four.
        theta_min: lower bounds (5,), same units; ``theta_min[4] > 0``.
        theta_max: upper bounds (5,), same units.
        beta_scale: unit of the adapted ``theta_3 = beta_e / beta_scale`` [Pa], > 0.
        fd_step: step of the central difference for ``dP_Ldc/dt`` [s], > 0.
        jerk_feedforward: include the reference jerk (backward difference) in ``dP_Ldc/dt``.
        u_limit: valve command saturation [V], > 0.
        valve_guard: smallest denominator of the valve inversion [m^2/(s V)], > 0.
    """

    k1: float = param(200.0, 'position-error gain', unit='1/s', gt=0.0)
    K2: tuple[float, ...] = param((310.0, 250.0, 240.0), 'step-1 gains (3)', unit='N m s/rad', gt=0.0)
    K3: tuple[float, ...] = param((310.0, 250.0, 240.0), 'step-2 gains (3)', unit='1/s', gt=0.0)
    k_o1: float = param(500.0, 'observer position gain', unit='1/s', gt=0.0)
    K_o2: tuple[float, ...] = param((500.0, 1000.0, 1000.0), 'observer velocity gains (3)', unit='N m s/rad', gt=0.0)
    K_o2s: tuple[float, ...] = param((0.0, 0.0, 0.0), 'extra nonlinear observer gains (3)', unit='N m s/rad', ge=0.0)
    k_os: float = param(0.0, 'robust observer feedback T_os = k_os e_o2', unit='N m s/rad', ge=0.0)
    k_s2: float = param(0.0, 'constant step-1 robust gain', ge=0.0)
    k_s3: float = param(0.0, 'constant step-2 robust gain', ge=0.0)
    Gamma: tuple[float, ...] = param((1.0, 100.0, 20.0, 1.0, 3.0e-4),
                                     'adaptation gains (5) for m_L, T_n1..3, beta_e / beta_scale', ge=0.0)
    Gamma_o: tuple[float, ...] = param((100.0, 100.0, 100.0, 100.0), 'observer adaptation gains (4) for m_L, T_n1..3',
                                       ge=0.0)
    theta0: tuple[float, ...] = param((0.0, 0.0, 0.0, 0.0, 2.0e8), 'initial estimates (5) [m_L, T_n (3), beta_e]',
                                      unit='kg, N m (3), Pa')
    theta_min: tuple[float, ...] = param((0.0, -500.0, -500.0, -500.0, 1.0e8), 'lower bounds (5) of the estimates',
                                         unit='kg, N m (3), Pa')
    theta_max: tuple[float, ...] = param((50.0, 500.0, 500.0, 500.0, 5.0e8), 'upper bounds (5) of the estimates',
                                         unit='kg, N m (3), Pa')
    beta_scale: float = param(1.0e8, 'unit of the adapted theta_3 = beta_e / beta_scale', unit='Pa', gt=0.0)
    fd_step: float = param(1.0e-6, 'step of the central difference for dP_Ldc/dt', unit='s', gt=0.0)
    jerk_feedforward: bool = param(True, 'include the reference jerk (backward difference) in dP_Ldc/dt')
    u_limit: float = param(10.0, 'valve command saturation', unit='V', gt=0.0)
    valve_guard: float = param(1.0e-9, 'smallest denominator of the valve inversion', unit='m^2/(s V)', gt=0.0)

    def validate(self) -> None:
        for name, size in (('K2', 3), ('K3', 3), ('K_o2', 3), ('K_o2s', 3), ('Gamma', 5), ('Gamma_o', 4),
                           ('theta0', 5), ('theta_min', 5), ('theta_max', 5)):
            value = getattr(self, name)
            if len(value) != size:
                hint = ' (drop the fifth entry 0 of the paper: no beta_e adaptation in the observer)' \
                    if name == 'Gamma_o' and len(value) == 5 else ''
                raise ConfigError(f'{name} must have {size} entries, got {len(value)}{hint}')
        lo, hi, th0 = self.theta_min, self.theta_max, self.theta0
        if not all(lo[k] <= hi[k] for k in range(5)):
            raise ConfigError(f'theta_min must be <= theta_max elementwise, got {list(lo)} and {list(hi)}')
        if not all(lo[k] <= th0[k] <= hi[k] for k in range(5)):
            raise ConfigError(f'theta0 must lie in [theta_min, theta_max], got {list(th0)}')
        if not lo[0] >= 0.0:
            raise ConfigError(f'theta_min[0] (payload) must be >= 0, got {lo[0]}')
        if not lo[4] > 0.0:
            raise ConfigError(f'theta_min[4] (bulk modulus) must be > 0, got {lo[4]}')


def load_flow(model: ArmStageModel, p1: np.ndarray, p2: np.ndarray, v1: np.ndarray, v2: np.ndarray,
              u: np.ndarray) -> np.ndarray:
    """Load flow ``Q_L = A1 V1^-1 Q1 + A2 V2^-1 Q2`` [m^2/s] of the plant's (unsaturated) orifice flows."""
    p = model.params
    q1, q2 = model.orifice_flows(p1, p2, u, saturate=False)
    return p.a1 / v1 * q1 + p.a2 / v2 * q2


def valve_inversion(model: ArmStageModel, p1: np.ndarray, p2: np.ndarray, v1: np.ndarray, v2: np.ndarray,
                    q_ld: np.ndarray, u_limit: float = 10.0, guard: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Valve commands that make the load flow equal ``q_ld`` (spec 11.4), ``(u, u_unsat)`` [V].

    ``u_i`` takes the sign of ``Q_Ld,i`` and ``u = Q_Ld / [A1 V1^-1 kq1 g3 + A2 V2^-1 kq2 g4]``
    with the orifice functions ``g3``, ``g4`` of that sign; the denominator is floored at
    ``guard`` and the result saturated to ``±u_limit``. Unsaturated, the plant's flow model
    returns ``Q_L = q_ld`` up to rounding (:func:`load_flow`).
    """
    p = model.params
    ps, pr = p.p_s, p.p_r
    pos = q_ld >= 0.0
    g3 = np.sqrt(np.maximum(np.where(pos, ps - p1, p1 - pr), 0.0))
    g4 = np.sqrt(np.maximum(np.where(pos, p2 - pr, ps - p2), 0.0))
    den = p.a1 / v1 * p.kq1 * g3 + p.a2 / v2 * p.kq2 * g4
    u_unsat = q_ld / np.maximum(den, guard)
    return np.clip(u_unsat, -u_limit, u_limit), u_unsat


class ArcController(Controller):
    """Observer-based ARC of the swing/boom/stick arm (spec 11); the reference is ``inp.leader``."""

    name = 'arc'
    label = 'ARC'
    stages = ('arm3',)
    Params = ArcParams
    needs_leader = True

    def __init__(self, params: ArcParams, local: LocalGraph, model: ArmStageModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        mp = model.params
        self.joints = tuple(model.joint_names)
        if len(self.joints) != 3:
            raise ConfigError(f"controller 'arc' expects 3 joints, got {len(self.joints)}")
        self._a1 = np.asarray(mp.a1, dtype=float)
        self._a2 = np.asarray(mp.a2, dtype=float)
        p = params
        self._K2 = np.asarray(p.K2) + p.k_s2
        self._K3 = np.asarray(p.K3) + p.k_s3
        self._Ko = np.asarray(p.K_o2) + np.asarray(p.K_o2s) + p.k_os
        scale = np.array((1.0, 1.0, 1.0, 1.0, p.beta_scale))
        self._scale = scale
        self._gamma = np.asarray(p.Gamma)
        self._gamma_o = np.asarray(p.Gamma_o)
        self._lo = np.asarray(p.theta_min) / scale
        self._hi = np.asarray(p.theta_max) / scale
        self._theta3_min = p.theta_min[4]
        j = self.joints
        self.diagnostic_names = (
            tuple(f'z1/{n}' for n in j) + tuple(f'z2/{n}' for n in j) + tuple(f'z3/{n}' for n in j)
            + ('theta_hat/m_L',) + tuple(f'theta_hat/T_n/{n}' for n in j) + ('theta_hat/beta_e',)
            + ('theta_o_hat/m_L',) + tuple(f'theta_o_hat/T_n/{n}' for n in j)
            + tuple(f'v_obs/{n}' for n in j) + tuple(f'a_obs/{n}' for n in j) + tuple(f'u_unsat/{n}' for n in j)
        )
        self.reset()

    def reset(self) -> None:
        """Estimates to ``theta0``, observer re-initialized from the next measurement."""
        self.theta = np.asarray(self.params.theta0, dtype=float) / self._scale  # normalized theta_3
        self.theta_o = np.asarray(self.params.theta0[:4], dtype=float)
        self._theta_rate = np.zeros(5)
        self._y: np.ndarray | None = None
        self._ys_dot: np.ndarray | None = None
        self._prev_acc_ref: np.ndarray | None = None

    @property
    def theta_hat(self) -> np.ndarray:
        """Controller estimate ``[m_L kg, T_n N m (3), beta_e Pa]``, (5,)."""
        return self.theta * self._scale

    # ------------------------------------------------------------------ pieces

    def _p_ld(self, q: np.ndarray, v: np.ndarray, r_p: np.ndarray, r_v: np.ndarray, r_a: np.ndarray,
              m_l: float, t_n: np.ndarray) -> np.ndarray:
        """``P_Ld(q, v, reference, theta_1, theta_2)`` [N] (spec 11.2); uses that the rigid body is
        linear in the payload, so ``M_hat = M(q; m_L = theta_1)`` etc."""
        mm, cc, gg = self.model.rigid_body(q, v, m_l)
        _, jac = self.model.cylinder_kinematics(q)
        k1 = self.params.k1
        qr_dot = r_v - k1 * (q - r_p)
        qr_ddot = r_a - k1 * (v - r_v)
        torque = exact.matvec(mm, qr_ddot) + exact.matvec(cc, qr_dot) + gg - t_n
        return (torque - self._K2 * (v - qr_dot)) / jac

    # ------------------------------------------------------------------ step

    def step(self, inp: ControlInput) -> ControlOutput:
        dt = check_dt(inp.dt)
        p = self.params
        model = self.model
        q = np.asarray(inp.own.position, dtype=float)
        qd = np.asarray(inp.own.velocity, dtype=float)
        extra = np.asarray(inp.extra, dtype=float)
        if extra.shape != (6,):
            raise ConfigError(f"controller 'arc' needs the measured pressures [P1 (3), P2 (3)], got {extra.shape[0]} values")
        p1, p2 = extra[:3], extra[3:]
        leader = inp.leader
        informed = leader is not None
        if informed:
            r_p = np.asarray(leader.position, dtype=float)
            r_v = np.asarray(leader.velocity, dtype=float)
            r_a = np.asarray(leader.acceleration, dtype=float)
        else:
            r_p, r_v, r_a = q.copy(), np.zeros(3), np.zeros(3)
        if p.jerk_feedforward and informed and self._prev_acc_ref is not None:
            jerk = (r_a - self._prev_acc_ref) / dt
        else:
            jerk = np.zeros(3)
        self._prev_acc_ref = r_a if informed else None

        if self._y is None:
            self._y = q.copy()
            self._ys_dot = qd.copy()
        y, v = self._y, self._ys_dot

        # hydraulics seen by the controller
        x_cyl, jac = model.cylinder_kinematics(q)
        v1, v2 = model.chamber_volumes(x_cyl)
        a1, a2 = self._a1, self._a2
        p_load = a1 * p1 - a2 * p2

        # payload-linear rigid body at the observer velocity; C is in Christoffel form, so
        # C(q, qd) v = C(q, v) qd serves the observer terms as well
        mc, cv, gc, ml, clv, gl = model.rigid_body_split(q, v)

        # adaptive robust observer (spec 11.3)
        m_o, t_o = self.theta_o[0], self.theta_o[1:]
        e_o1 = q - y
        e_o2 = qd - v
        cl_v_obs = exact.matvec(clv, qd)  # = C_L(q, qd) v
        rhs = jac * p_load + self._Ko * e_o2 + t_o - exact.matvec(cv, qd) - m_o * cl_v_obs - (gc + gl * m_o)
        a_obs = exact.solve(mc + ml * m_o, rhs)

        # step 1 (spec 11.2), observer velocity inside P_Ld
        theta = self.theta
        m_l, t_n = theta[0], theta[1:4]
        theta3 = theta[4] * p.beta_scale
        k1 = p.k1
        z1 = q - r_p
        qr_dot = r_v - k1 * z1
        qr_ddot = r_a - k1 * (v - r_v)
        z2 = qd - qr_dot
        torque = exact.matvec(mc + ml * m_l, qr_ddot) + exact.matvec(cv + clv * m_l, qr_dot) + gc + gl * m_l - t_n
        p_ld = (torque - self._K2 * (v - qr_dot)) / jac
        z3 = p_load - p_ld

        # dP_Ldc/dt: central directional difference (spec 11.4)
        h = p.fd_step
        rate = self._theta_rate if informed else np.zeros(5)
        dq, dv = h * qd, h * a_obs
        dm, dtn = h * rate[0], h * rate[1:4]
        rp_h, rv_h, ra_h = h * r_v, h * r_a, h * jerk
        plus = self._p_ld(q + dq, v + dv, r_p + rp_h, r_v + rv_h, r_a + ra_h, m_l + dm, t_n + dtn)
        minus = self._p_ld(q - dq, v - dv, r_p - rp_h, r_v - rv_h, r_a - ra_h, m_l - dm, t_n - dtn)
        p_ld_dot = (plus - minus) / (2.0 * h)

        # step 2 (spec 11.4) and valve inversion
        dd = a1 * a1 / v1 + a2 * a2 / v2
        q_ldc = jac * z2 - theta3 * dd * jac * qd - p_ld_dot
        q_ld = -q_ldc / theta3 - self._K3 * z3 / self._theta3_min
        u, u_unsat = valve_inversion(model, p1, p2, v1, v2, q_ld, p.u_limit, p.valve_guard)

        diag = np.concatenate((z1, z2, z3, self.theta_hat, self.theta_o, v, a_obs, u_unsat))

        # adaptation (spec 11.1) with discontinuous projection (frozen without a reference), then the observer
        if informed:
            phi2_m = exact.matvec(ml, qr_ddot) + exact.matvec(clv, qr_dot) + gl
            tau = np.empty(5)
            tau[0] = exact.dot(phi2_m, z2)
            tau[1:4] = -z2
            tau[4] = p.beta_scale * exact.dot(q_ldc / theta3 + dd * jac * qd, z3)
            new = np.clip(theta - dt * self._gamma * tau, self._lo, self._hi)
            self._theta_rate = (new - theta) / dt
            self.theta = new
        phi_o_m = exact.matvec(ml, a_obs) + cl_v_obs + gl
        tau_o = np.empty(4)
        tau_o[0] = exact.dot(phi_o_m, e_o2)
        tau_o[1:] = -e_o2
        self.theta_o = np.clip(self.theta_o - dt * self._gamma_o * tau_o, self._lo[:4], self._hi[:4])
        self._y = y + dt * (v + p.k_o1 * e_o1)
        self._ys_dot = v + dt * a_obs
        return ControlOutput(u=u, acceleration=qr_ddot, diagnostics=dict(zip(self.diagnostic_names, diag.tolist())))
