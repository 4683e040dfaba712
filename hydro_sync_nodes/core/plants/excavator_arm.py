"""3-DOF swing/boom/stick arm driven by single-rod hydraulic cylinders (paper B, spec 8-10).

Rigid body (spec 8, reconstructed [R]: uniform slender links, payload point mass at the stick
tip, swing about the vertical axis, boom and stick pitching in the rotating vertical plane):

    M(q) qdd + C(q, qd) qd + G(q) = J(q) (A1 P1 - A2 P2) - D qd - F_c tanh(qd / w_c) + d

with ``M = Mc + ML m_L``, ``C = Cc + CL m_L``, ``G = Gc + GL m_L`` linear in the payload ``m_L``.
Friction (viscous ``D``, smoothed Coulomb ``F_c``) is optional and off by default; ``d`` [N m] is
the external joint torque (the lumped ``T~`` of spec 8).

Cylinder kinematics (spec 9, triangle mounting [R/A]): ``l_j = sqrt(a_j^2 + b_j^2 - 2 a_j b_j
cos(q_j + phi_j))``, ``x_j = l_j(q_j) - l_j(q_c,j)``, ``J_j = a_j b_j sin(q_j + phi_j) / l_j``.

Hydraulics (spec 10, no leakage): per cylinder

    V1 dP1/dt / beta_e = -A1 J qd + Q1,   V1 = Vh1 + A1 x
    V2 dP2/dt / beta_e =  A2 J qd - Q2,   V2 = Vh2 - A2 x

with the critically-centred orifice flows ``Q1 = kq1 g3 u``, ``Q2 = kq2 g4 u`` and the valve
command ``u`` [V] saturated to ``±u_max``. Pressures are clamped to ``[Pr, Ps]`` by
:meth:`ExcavatorArm.project`. The chamber volumes are floored at 1 % of ``Vh`` (a dead volume)
so that an arm driven far outside the reconstructed stroke stays finite; with the default
geometry the volumes stay positive for -0.24 m < x < 0.82 m, far beyond normal motion.

Integrate with ``rk4`` (spec 11.7 uses ``dt = 1e-4`` s; 1e-3 s steps agree closely with the
defaults); semi-implicit Euler at 1 ms without sub-steps does not resolve the hydraulic modes.

State ``[q (3), qd (3), P1 (3), P2 (3)]`` [rad, rad/s, Pa, Pa], input ``u`` (3,) [V],
joints ``'swing'``, ``'boom'``, ``'stick'``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from .. import exact
from ..errors import ConfigError
from ._common import (
    ConfiguredPlant, PlantDrawing, PlantParams, as_joint_vector, check_nonnegative, check_positive, check_scale,
)

__all__ = ['ExcavatorArm', 'ExcavatorArmParams']

JOINTS = ('swing', 'boom', 'stick')
VOLUME_FLOOR = 0.01
"""Smallest chamber volume as a fraction of ``Vh`` (dead volume) [-]."""


def _vec(*values: float) -> Any:
    return lambda: np.array(values, dtype=float)


@dataclass(frozen=True, eq=False)
class ExcavatorArmParams(PlantParams):
    """Parameters of :class:`ExcavatorArm`; defaults from spec 8-10.1.

    Vectors are (3,) in joint order swing, boom, stick.

    Attributes:
        link_masses: link masses ``m1, m2, m3`` [kg], > 0 [S].
        payload: payload point mass at the stick tip ``m_L`` [kg], >= 0 [S].
        lengths: pin-to-pin link lengths ``l1, l2, l3`` [m], > 0 [S].
        g: gravitational acceleration [m/s^2], >= 0.
        mount_a: cylinder mount distance on the proximal link ``a_j`` [m], > 0 [R/A].
        mount_b: cylinder mount distance on the distal link ``b_j`` [m], > 0, != ``a_j`` [R/A].
        mount_phi: mounting angle offset ``phi_j`` [rad] [R/A].
        q_centre: centre pose ``q_c`` where ``x = 0`` and the volumes are ``Vh1, Vh2`` [rad];
            the moment arm ``J`` must be > 0 there [R/A].
        a1: forward-chamber areas ``A1`` [m^2], > 0 [S].
        a2: return-chamber areas ``A2`` [m^2], > 0 [S].
        vh1: forward chamber plus hose volumes at ``x = 0``, ``Vh1`` [m^3], > 0 [S].
        vh2: return chamber plus hose volumes at ``x = 0``, ``Vh2`` [m^3], > 0 [S].
        kq1: forward orifice flow gains [m^3/(s V sqrt(Pa))], > 0 [S*].
        kq2: return orifice flow gains [m^3/(s V sqrt(Pa))], > 0 [S*].
        p_s: supply pressure ``Ps`` [Pa], > ``p_r`` [S*].
        p_r: tank pressure ``Pr`` [Pa] (gauge) [A].
        beta_e: effective bulk modulus [Pa], > 0 [S*].
        u_max: valve command saturation [V], > 0 [A].
        damping: viscous joint friction [N m s/rad], >= 0 (default 0) [A].
        coulomb: Coulomb joint friction [N m], >= 0 (default 0), smoothed with tanh [A].
        coulomb_velocity: tanh smoothing rate ``w_c`` [rad/s], > 0 [A].
    """

    link_masses: np.ndarray = field(default_factory=_vec(22.98, 24.94, 19.68))
    payload: float = 20.0
    lengths: np.ndarray = field(default_factory=_vec(0.3683, 0.9906, 0.8001))
    g: float = 9.81
    mount_a: np.ndarray = field(default_factory=_vec(0.30, 0.35, 0.30))
    mount_b: np.ndarray = field(default_factory=_vec(0.12, 0.25, 0.15))
    mount_phi: np.ndarray = field(default_factory=_vec(math.pi / 2 - 0.9, math.pi / 2 - 0.5, math.pi / 2 + 0.6))
    q_centre: np.ndarray = field(default_factory=_vec(0.9, 0.5, -0.6))
    a1: np.ndarray = field(default_factory=_vec(2.0268e-3, 2.0268e-3, 2.0268e-3))
    a2: np.ndarray = field(default_factory=_vec(1.0688e-3, 1.0688e-3, 1.0688e-3))
    vh1: np.ndarray = field(default_factory=_vec(4.9953e-4, 5.2125e-4, 4.8505e-4))
    vh2: np.ndarray = field(default_factory=_vec(9.0676e-4, 8.7237e-4, 9.2667e-4))
    kq1: np.ndarray = field(default_factory=_vec(3.5904e-8, 7.4965e-8, 7.4965e-8))
    kq2: np.ndarray = field(default_factory=_vec(3.7206e-8, 6.9047e-8, 6.9047e-8))
    p_s: float = 6.9e6
    p_r: float = 0.0
    beta_e: float = 2.7148e8
    u_max: float = 10.0
    damping: np.ndarray = field(default_factory=_vec(0.0, 0.0, 0.0))
    coulomb: np.ndarray = field(default_factory=_vec(0.0, 0.0, 0.0))
    coulomb_velocity: float = 0.01

    def validate(self) -> None:
        for name in ('link_masses', 'lengths', 'mount_a', 'mount_b', 'a1', 'a2', 'vh1', 'vh2', 'kq1', 'kq2'):
            check_positive(name, getattr(self, name))
        check_nonnegative('payload', self.payload)
        check_nonnegative('g', self.g)
        check_positive('beta_e', self.beta_e)
        check_positive('u_max', self.u_max)
        check_nonnegative('damping', self.damping)
        check_nonnegative('coulomb', self.coulomb)
        check_positive('coulomb_velocity', self.coulomb_velocity)
        if self.p_s <= self.p_r:
            raise ConfigError(f"parameter 'p_s' must exceed p_r = {self.p_r}, got {self.p_s}")
        if np.any(self.mount_a == self.mount_b):
            raise ConfigError(
                f"parameter 'mount_b' must differ from mount_a (cylinder length > 0), got {self.mount_b.tolist()}"
            )
        arm = exact.sin(self.q_centre + self.mount_phi)
        if np.any(arm <= 0.0):
            raise ConfigError(
                "parameters 'q_centre'/'mount_phi' must give a positive moment arm at the centre, "
                f'got sin(q_c + phi) = {arm.tolist()}'
            )


class ExcavatorArm(ConfiguredPlant):
    """Swing/boom/stick arm with three valve-controlled single-rod cylinders (module docstring).

    Args:
        params: parameters; defaults to :class:`ExcavatorArmParams` ().
    """

    kind: ClassVar[str] = 'excavator_arm'
    stage: ClassVar[str] = 'arm3'
    position_unit: ClassVar[str] = 'rad'
    input_label: ClassVar[str] = 'valve command [V]'
    pressure_internals: ClassVar[tuple[str, ...]] = tuple(f'{k}/{j}' for k in ('p1', 'p2') for j in JOINTS)
    run_cost: ClassVar[float] = 4.0
    Params: ClassVar[type[ExcavatorArmParams]] = ExcavatorArmParams
    params: ExcavatorArmParams

    def drawing(self) -> PlantDrawing:
        """The swing offset turned about the vertical, boom and stick pitching in the turned plane."""
        return PlantDrawing('swing_arm', lengths=tuple(float(v) for v in self.params.lengths))

    def __init__(self, params: ExcavatorArmParams | None = None) -> None:
        self._init_params(params)
        p = self.params
        self.joint_names = JOINTS
        self.state_names = tuple(f'{k}/{j}' for k in ('q', 'qd', 'p1', 'p2') for j in JOINTS)
        self.input_names = tuple(f'valve/{j}' for j in JOINTS)
        self.internal_names = tuple(f'{k}/{j}' for k in ('p1', 'p2', 'x') for j in JOINTS)
        m1, m2, m3 = p.link_masses.tolist()
        l1, l2, l3 = p.lengths.tolist()
        self._m = (m1, m2, m3)
        self._l = (l1, l2, l3)
        self._m11_base = m1 * l1 * l1 / 3.0
        a, b, phi = p.mount_a, p.mount_b, p.mount_phi
        self._ell_sq = (a * a + b * b).tolist()
        self._ell_cos = (2.0 * a * b).tolist()
        self._ab = (a * b).tolist()
        self._phi = phi.tolist()
        self._ell_c = np.sqrt(a * a + b * b - 2.0 * a * b * exact.cos(p.q_centre + phi)).tolist()
        self._v1_min = (VOLUME_FLOOR * p.vh1).tolist()
        self._v2_min = (VOLUME_FLOOR * p.vh2).tolist()
        self._axes = tuple(
            zip(
                self._ell_sq,
                self._ell_cos,
                self._ab,
                self._phi,
                self._ell_c,
                p.a1.tolist(),
                p.a2.tolist(),
                p.vh1.tolist(),
                p.vh2.tolist(),
                self._v1_min,
                self._v2_min,
                p.kq1.tolist(),
                p.kq2.tolist(),
                p.damping.tolist(),
                p.coulomb.tolist(),
            )
        )
        self._rho2 = ((p.a2 * p.kq1 / (p.a1 * p.kq2)) ** 2).tolist()

    # -- rigid body (spec 8) -------------------------------------------------------------

    def _rigid_terms(self, q2: float, q3: float, m_l: float) -> tuple[float, ...]:
        """Scalar pieces of M, C, G: ``(M11, M22, M23, M33, dM11/dq2, dM11/dq3, h, G2, G3)``."""
        m1, m2, m3 = self._m
        l1, l2, l3 = self._l
        c2 = math.cos(q2)
        s2 = math.sin(q2)
        c3 = math.cos(q3)
        s3 = math.sin(q3)
        c23 = math.cos(q2 + q3)
        s23 = math.sin(q2 + q3)
        rho2 = l1 + 0.5 * l2 * c2
        rho3 = l1 + l2 * c2 + 0.5 * l3 * c23
        rho_l = l1 + l2 * c2 + l3 * c23
        m11 = (
            self._m11_base
            + m2 * (rho2 * rho2 + l2 * l2 * c2 * c2 / 12.0)
            + m3 * (rho3 * rho3 + l3 * l3 * c23 * c23 / 12.0)
            + m_l * rho_l * rho_l
        )
        l2l3c3 = l2 * l3 * c3
        m22 = m2 * l2 * l2 / 3.0 + m3 * (l2 * l2 + l2l3c3 + l3 * l3 / 3.0) + m_l * (l2 * l2 + 2.0 * l2l3c3 + l3 * l3)
        m23 = m3 * (0.5 * l2l3c3 + l3 * l3 / 3.0) + m_l * (l2l3c3 + l3 * l3)
        m33 = (m3 / 3.0 + m_l) * l3 * l3
        d2rho2 = -0.5 * l2 * s2
        d2rho3 = -l2 * s2 - 0.5 * l3 * s23
        d3rho3 = -0.5 * l3 * s23
        d2rho_l = -l2 * s2 - l3 * s23
        d3rho_l = -l3 * s23
        stick_own = l3 * l3 * c23 * s23 / 6.0
        m11_2 = (
            m2 * (2.0 * rho2 * d2rho2 - l2 * l2 * c2 * s2 / 6.0)
            + m3 * (2.0 * rho3 * d2rho3 - stick_own)
            + 2.0 * m_l * rho_l * d2rho_l
        )
        m11_3 = m3 * (2.0 * rho3 * d3rho3 - stick_own) + 2.0 * m_l * rho_l * d3rho_l
        k3 = 0.5 * m3 + m_l
        h = -k3 * l2 * l3 * s3
        g = self.params.g
        g3 = g * k3 * l3 * c23
        g2 = g * (0.5 * m2 + m3 + m_l) * l2 * c2 + g3
        return m11, m22, m23, m33, m11_2, m11_3, h, g2, g3

    def rigid_body(
        self, q: np.ndarray, qd: np.ndarray, payload: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, C, G)`` at ``q`` (3,) [rad], ``qd`` (3,) [rad/s] for payload ``m_L`` [kg].

        Returns:
            M (3, 3) [kg m^2], C (3, 3) [kg m^2/s] (Christoffel form, ``dM/dt - 2C`` skew),
            G (3,) [N m]. ``payload`` defaults to ``params.payload``.
        """
        m_l = self.params.payload if payload is None else float(payload)
        m11, m22, m23, m33, m11_2, m11_3, h, g2, g3 = self._rigid_terms(float(q[1]), float(q[2]), m_l)
        w1, w2, w3 = (float(v) for v in qd)
        mass = np.array(((m11, 0.0, 0.0), (0.0, m22, m23), (0.0, m23, m33)))
        cor = np.array(
            (
                (0.5 * (m11_2 * w2 + m11_3 * w3), 0.5 * m11_2 * w1, 0.5 * m11_3 * w1),
                (-0.5 * m11_2 * w1, h * w3, h * (w2 + w3)),
                (-0.5 * m11_3 * w1, -h * w2, 0.0),
            )
        )
        return mass, cor, np.array((0.0, g2, g3))

    def rigid_body_split(
        self, q: np.ndarray, qd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Payload-linear split ``(Mc, Cc, Gc, ML, CL, GL)`` with ``X = Xc + XL m_L`` (spec 8).

        ``Xc = X(m_L = 0)`` and ``XL = X(m_L = 1) - X(m_L = 0)``; shapes as in :meth:`rigid_body`.
        """
        mc, cc, gc = self.rigid_body(q, qd, 0.0)
        m1, c1, g1 = self.rigid_body(q, qd, 1.0)
        return mc, cc, gc, m1 - mc, c1 - cc, g1 - gc

    # -- cylinders (spec 9, 10) ----------------------------------------------------------

    def cylinder_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cylinder displacements ``x`` (3,) [m] and the diagonal of ``J = dx/dq`` (3,) [m/rad]."""
        ang = np.asarray(q, dtype=float) + self.params.mount_phi
        ell = np.sqrt(np.asarray(self._ell_sq) - np.asarray(self._ell_cos) * exact.cos(ang))
        return ell - np.asarray(self._ell_c), np.asarray(self._ab) * exact.sin(ang) / ell

    def chamber_volumes(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chamber volumes ``(V1, V2)``, each (3,) [m^3], at cylinder displacements ``x`` (3,) [m].

        ``V1 = Vh1 + A1 x``, ``V2 = Vh2 - A2 x``, each floored at ``VOLUME_FLOOR * Vh``.
        """
        p = self.params
        x = np.asarray(x, dtype=float)
        return (
            np.maximum(p.vh1 + p.a1 * x, np.asarray(self._v1_min)),
            np.maximum(p.vh2 - p.a2 * x, np.asarray(self._v2_min)),
        )

    def orifice_flows(
        self, p1: np.ndarray, p2: np.ndarray, u: np.ndarray, saturate: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Valve flows ``(Q1, Q2)``, each (3,) [m^3/s]: into chamber 1 and out of chamber 2.

        Args:
            p1: forward chamber pressures (3,) [Pa].
            p2: return chamber pressures (3,) [Pa].
            u: valve commands (3,) [V].
            saturate: apply the ``±u_max`` saturation first (as the plant does).
        """
        p = self.params
        p1 = np.asarray(p1, dtype=float)
        p2 = np.asarray(p2, dtype=float)
        u = np.asarray(u, dtype=float)
        if saturate:
            u = np.clip(u, -p.u_max, p.u_max)
        pos = u >= 0.0
        g3 = np.sqrt(np.maximum(np.where(pos, p.p_s - p1, p1 - p.p_r), 0.0))
        g4 = np.sqrt(np.maximum(np.where(pos, p2 - p.p_r, p.p_s - p2), 0.0))
        return p.kq1 * g3 * u, p.kq2 * g4 * u

    def friction(self, qd: np.ndarray) -> np.ndarray:
        """Joint friction torque ``D qd + F_c tanh(qd / w_c)``, (3,) [N m]."""
        p = self.params
        qd = np.asarray(qd, dtype=float)
        return p.damping * qd + p.coulomb * exact.tanh(qd / p.coulomb_velocity)

    # -- Plant ---------------------------------------------------------------------------

    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        """``dx/dt``, (12,); ``x`` (12,), ``u`` (3,) [V], ``d`` (3,) [N m]."""
        p = self.params
        s = x.tolist()
        us = u.tolist()
        ds = d.tolist()
        ps = p.p_s
        pr = p.p_r
        u_max = p.u_max
        beta = p.beta_e
        wc = p.coulomb_velocity
        tau = [0.0, 0.0, 0.0]
        dp1 = [0.0, 0.0, 0.0]
        dp2 = [0.0, 0.0, 0.0]
        for j in range(3):
            ell_sq, ell_cos, ab, phi, ell_c, a1, a2, vh1, vh2, v1_min, v2_min, kq1, kq2, b, fc = self._axes[j]
            ang = s[j] + phi
            ell = math.sqrt(ell_sq - ell_cos * math.cos(ang))
            jac = ab * math.sin(ang) / ell
            xc = ell - ell_c
            w = s[3 + j]
            pa = s[6 + j]
            pb = s[9 + j]
            uj = us[j]
            if uj > u_max:
                uj = u_max
            elif uj < -u_max:
                uj = -u_max
            if uj >= 0.0:
                q1 = kq1 * uj * math.sqrt(ps - pa if pa < ps else 0.0)
                q2 = kq2 * uj * math.sqrt(pb - pr if pb > pr else 0.0)
            else:
                q1 = kq1 * uj * math.sqrt(pa - pr if pa > pr else 0.0)
                q2 = kq2 * uj * math.sqrt(ps - pb if pb < ps else 0.0)
            xdot = jac * w
            v1 = vh1 + a1 * xc
            v2 = vh2 - a2 * xc
            dp1[j] = beta * (q1 - a1 * xdot) / (v1 if v1 > v1_min else v1_min)
            dp2[j] = beta * (a2 * xdot - q2) / (v2 if v2 > v2_min else v2_min)
            t_j = jac * (a1 * pa - a2 * pb) - b * w + ds[j]
            if fc > 0.0:
                t_j -= fc * math.tanh(w / wc)
            tau[j] = t_j
        w1, w2, w3 = s[3], s[4], s[5]
        m11, m22, m23, m33, m11_2, m11_3, h, g2, g3 = self._rigid_terms(s[1], s[2], p.payload)
        # r = tau - C qd - G
        r1 = tau[0] - (m11_2 * w2 + m11_3 * w3) * w1
        r2 = tau[1] + 0.5 * m11_2 * w1 * w1 - h * (2.0 * w2 + w3) * w3 - g2
        r3 = tau[2] + 0.5 * m11_3 * w1 * w1 + h * w2 * w2 - g3
        inv_det = 1.0 / (m22 * m33 - m23 * m23)
        return np.array(
            (
                w1,
                w2,
                w3,
                r1 / m11,
                (m33 * r2 - m23 * r3) * inv_det,
                (m22 * r3 - m23 * r2) * inv_det,
                dp1[0],
                dp1[1],
                dp1[2],
                dp2[0],
                dp2[1],
                dp2[2],
            )
        )

    @property
    def input_range(self) -> float:
        """``u_max`` [V]: the valve driver's command range."""
        return float(self.params.u_max)

    def project(self, x: np.ndarray) -> np.ndarray:
        """Clamp the six chamber pressures to ``[Pr, Ps]`` (``x`` itself when already inside)."""
        p = self.params
        pressures = x[6:].tolist()
        if min(pressures) >= p.p_r and max(pressures) <= p.p_s:
            return x
        out = x.copy()
        np.clip(out[6:], p.p_r, p.p_s, out=out[6:])
        return out

    def internals(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``[P1 (3), P2 (3), x_cyl (3)]`` [Pa, Pa, m] in ``internal_names`` order."""
        xc, _ = self.cylinder_kinematics(x[:3])
        return np.concatenate((x[6:12], xc))

    # -- set-up --------------------------------------------------------------------------

    def balanced_pressures(self, load: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pressures ``(P1, P2)``, each (3,) [Pa], with ``A1 P1 - A2 P2 = load`` [N] that are
        steady-flow compatible for a valve opening of sign ``direction`` (spec 10.1).

        For ``direction >= 0``: ``P2 - Pr = rho^2 (Ps - P1)`` (the spec formula); for
        ``direction < 0`` the mirrored ``Ps - P2 = rho^2 (P1 - Pr)``; ``rho = A2 kq1 / (A1 kq2)``.
        Where that split leaves ``[Pr, Ps]``, the force balance wins: the pressure out of range
        is clamped and the other one solved from ``A1 P1 - A2 P2 = load`` (then clamped too; only
        a load beyond the cylinder's force range stays unbalanced).
        """
        p = self.params
        r2 = np.asarray(self._rho2)
        load = np.asarray(load, dtype=float)
        fwd = np.asarray(direction, dtype=float) >= 0.0
        den = p.a1 + p.a2 * r2
        p1_f = (load + p.a2 * (p.p_r + r2 * p.p_s)) / den
        p1_b = (load + p.a2 * (p.p_s + r2 * p.p_r)) / den
        p1 = np.where(fwd, p1_f, p1_b)
        p2 = np.where(fwd, p.p_r + r2 * (p.p_s - p1), p.p_s - r2 * (p1 - p.p_r))
        p1_out = (p1 < p.p_r) | (p1 > p.p_s)
        p2_out = ~p1_out & ((p2 < p.p_r) | (p2 > p.p_s))
        p1 = np.clip(p1, p.p_r, p.p_s)
        p2 = np.where(p1_out, (p.a1 * p1 - load) / p.a2, p2)
        p2 = np.clip(p2, p.p_r, p.p_s)
        p1 = np.where(p2_out, (load + p.a2 * p2) / p.a1, p1)
        return np.clip(p1, p.p_r, p.p_s), p2

    def initial_state(self, positions: Any, velocities: Any) -> np.ndarray:
        """``[q, qd, P1, P2]`` with load-balanced pressures (spec 10.1).

        ``P_L0 = J^-1 (C qd + G + friction(qd))`` so that ``qdd = 0`` at start, split into
        ``P1, P2`` by :meth:`balanced_pressures` in the direction of ``J qd``.
        """
        q = as_joint_vector('positions', positions, 3)
        qd = as_joint_vector('velocities', velocities, 3)
        _, cor, grav = self.rigid_body(q, qd)
        _, jac = self.cylinder_kinematics(q)
        if np.any(np.abs(jac) < 1e-9):
            raise ConfigError(f'initial pose {q.tolist()} rad puts a cylinder at a dead centre (J = 0)')
        load = (exact.matvec(cor, qd) + grav + self.friction(qd)) / jac
        p1, p2 = self.balanced_pressures(load, jac * qd)
        return np.concatenate((q, qd, p1, p2))

    def perturbed(self, mass: float = 1.0, damping: float = 1.0) -> ExcavatorArm:
        """Copy with ``link_masses`` and ``payload`` scaled by ``mass`` and the joint friction
        ``damping`` and ``coulomb`` scaled by ``damping`` (a no-op while both are 0)."""
        km = check_scale('mass', mass)
        kc = check_scale('damping', damping)
        p = self.params
        return ExcavatorArm(
            dataclasses.replace(
                p,
                link_masses=p.link_masses * km,
                payload=p.payload * km,
                damping=p.damping * kc,
                coulomb=p.coulomb * kc,
            )
        )
