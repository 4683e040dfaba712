"""Valve-controlled single-rod cylinder driving a mass: a physical position-stage plant.

One axis of the spec 10 actuator model (no leakage), moving a rigid mass:

    dx/dt = v
    m dv/dt = A1 P1 - A2 P2 - F_L - c v - F_c tanh(v / v_c) + d
    V1(x) dP1/dt / beta_e = -A1 v + Q1,    V1 = Vh1 + A1 x
    V2(x) dP2/dt / beta_e =  A2 v - Q2,    V2 = Vh2 - A2 x
    Q1 = kq1 g3(P1, sign u) u,    Q2 = kq2 g4(P2, sign u) u

with the critically-centred orifice functions of spec 10 (``g3 = sqrt(Ps - P1)``,
``g4 = sqrt(P2 - Pr)`` for ``u >= 0``; ``g3 = sqrt(P1 - Pr)``, ``g4 = sqrt(Ps - P2)`` for
``u < 0``; square-root arguments clamped at 0). The valve command ``u`` [V] is saturated to
``±u_max``. ``F_L`` is a constant load force opposing extension (for example ``m g`` when the
cylinder lifts vertically; default 0) and ``d`` [N] the external disturbance force.

Defaults: the boom axis of spec 10.1 (areas, volumes, flow gains, ``Ps``, ``beta_e``, ``Pr = 0``)
moving a 200 kg mass with 2000 N s/m viscous friction and a ±0.2 m stroke [A].

End stops: the rod is confined to ``[x_min, x_max]``. :meth:`SingleRodCylinder.project` clamps
the position and removes any velocity into the stop (an inelastic, non-bouncing stop); while
the rod rests on a stop, :meth:`SingleRodCylinder.derivatives` drops the acceleration into the
stop (the stop takes that force) and uses zero rod velocity in the chamber equations, so the
driving chamber pressurizes towards ``Ps`` as in a real cylinder bottoming out. Pressures are
clamped to ``[Pr, Ps]`` after every step (cavitation guard below, relief at supply above).

The valve is critically centred and the cylinder asymmetric, so the steady velocity per volt
differs between extension and retraction (about 0.090 and 0.065 m/(s V) with the defaults); see
:class:`CylinderLinearization`.

Stiffness: the hydraulic natural frequency is about 110 rad/s with the defaults and lightly
damped. Integrate with ``rk4`` (1e-3 s steps already resolve it; spec 11.7 uses 1e-4 s);
semi-implicit Euler needs about 10 sub-steps per millisecond.

State ``[x, v, P1, P2]`` [m, m/s, Pa, Pa], input ``[u]`` [V], joint ``'cylinder'``.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError
from ..types import PositionModel
from ._common import (
    ConfiguredPlant, PlantDrawing, PlantParams, as_joint_vector, check_nonnegative, check_positive, check_scale,
)

__all__ = ['CylinderLinearization', 'SingleRodCylinder', 'SingleRodCylinderParams']


@dataclass(frozen=True, eq=False)
class SingleRodCylinderParams(PlantParams):
    """Parameters of :class:`SingleRodCylinder`.

    Hydraulic defaults are the boom axis of spec 10.1 [S/S*]; load, friction and stroke are [A].

    Attributes:
        mass: moving mass (rod, piston and load) [kg], > 0.
        damping: viscous friction coefficient ``c`` [N s/m], >= 0.
        coulomb: Coulomb friction level ``F_c`` [N], >= 0 (smoothed with tanh).
        coulomb_velocity: tanh smoothing velocity ``v_c`` [m/s], > 0.
        load_force: constant external force opposing extension ``F_L`` [N].
        a1: forward (cap-side) piston area ``A1`` [m^2], > 0.
        a2: return (rod-side) annulus area ``A2`` [m^2], > 0.
        vh1: forward chamber plus hose volume at ``x = 0``, ``Vh1`` [m^3], > 0.
        vh2: return chamber plus hose volume at ``x = 0``, ``Vh2`` [m^3], > 0.
        kq1: forward orifice flow gain ``kq1`` [m^3/(s V sqrt(Pa))], > 0.
        kq2: return orifice flow gain ``kq2`` [m^3/(s V sqrt(Pa))], > 0.
        p_s: supply pressure ``Ps`` [Pa], > ``p_r``.
        p_r: tank pressure ``Pr`` [Pa] (gauge).
        beta_e: effective bulk modulus ``beta_e`` [Pa], > 0.
        u_max: valve command saturation [V], > 0.
        x_min: lower stroke limit (fully retracted) [m], < 0 with ``V1(x_min) > 0``.
        x_max: upper stroke limit (fully extended) [m], > 0 with ``V2(x_max) > 0``.
    """

    mass: float = 200.0
    damping: float = 2000.0
    coulomb: float = 0.0
    coulomb_velocity: float = 0.01
    load_force: float = 0.0
    a1: float = 2.0268e-3
    a2: float = 1.0688e-3
    vh1: float = 5.2125e-4
    vh2: float = 8.7237e-4
    kq1: float = 7.4965e-8
    kq2: float = 6.9047e-8
    p_s: float = 6.9e6
    p_r: float = 0.0
    beta_e: float = 2.7148e8
    u_max: float = 10.0
    x_min: float = -0.2
    x_max: float = 0.2

    def validate(self) -> None:
        check_positive('mass', self.mass)
        check_nonnegative('damping', self.damping)
        check_nonnegative('coulomb', self.coulomb)
        check_positive('coulomb_velocity', self.coulomb_velocity)
        for name in ('a1', 'a2', 'vh1', 'vh2', 'kq1', 'kq2', 'beta_e', 'u_max'):
            check_positive(name, getattr(self, name))
        if self.p_s <= self.p_r:
            raise ConfigError(f"parameter 'p_s' must exceed p_r = {self.p_r}, got {self.p_s}")
        if not self.x_min < 0.0:
            raise ConfigError(f"parameter 'x_min' must be < 0 (the centre x = 0 lies in the stroke), got {self.x_min}")
        if not self.x_max > 0.0:
            raise ConfigError(f"parameter 'x_max' must be > 0 (the centre x = 0 lies in the stroke), got {self.x_max}")
        if self.vh1 + self.a1 * self.x_min <= 0.0:
            raise ConfigError(
                f"parameter 'x_min' must exceed -vh1/a1 = {-self.vh1 / self.a1:.6g} m (positive V1), got {self.x_min}"
            )
        if self.vh2 - self.a2 * self.x_max <= 0.0:
            raise ConfigError(
                f"parameter 'x_max' must be below vh2/a2 = {self.vh2 / self.a2:.6g} m (positive V2), got {self.x_max}"
            )
        f_hi = self.a1 * self.p_s - self.a2 * self.p_r
        f_lo = self.a1 * self.p_r - self.a2 * self.p_s
        if not f_lo < self.load_force < f_hi:
            raise ConfigError(
                f"parameter 'load_force' must lie in ({f_lo:.6g}, {f_hi:.6g}) N (holdable by the pressures), "
                f'got {self.load_force}'
            )


@dataclass(frozen=True)
class CylinderLinearization:
    """Small-signal model of the cylinder about the centre ``x = 0, v = 0, u = 0``.

    With the chambers at the load-balanced pressures, the force ``F = A1 P1 - A2 P2`` obeys
    ``dF/dt = k_h (K_v u - v)`` and ``m dv/dt = F - F_L - c v + d``, so
    ``v/u = K_v w_h^2 / (s^2 + 2 zeta w_h s + w_h^2)``.

    The critically-centred valve makes the velocity gain direction dependent: extending
    (``u > 0``) and retracting (``u < 0``) use different orifice pairs, so both gains are given,
    each at the pressures balanced for that direction (spec 10.1 formula and its mirror).

    Attributes:
        p1: load-balanced forward pressure ``P1_0`` for extension [Pa].
        p2: load-balanced return pressure ``P2_0`` for extension [Pa].
        velocity_gain: extension gain ``K_v = kq1 sqrt(Ps - P1_0) / A1``
            (= ``kq2 sqrt(P2_0 - Pr) / A2``) [m/(s V)], the steady rod velocity per volt.
        velocity_gain_retract: retraction gain ``kq1 sqrt(P1_0' - Pr) / A1`` [m/(s V)] at the
            pressures balanced for retraction (smaller than ``velocity_gain`` for ``A1 > A2``
            with the defaults).
        stiffness: hydraulic stiffness ``k_h = beta_e (A1^2/Vh1 + A2^2/Vh2)`` [N/m].
        natural_frequency: ``w_h = sqrt(k_h / m)`` [rad/s].
        damping_ratio: ``zeta = c / (2 sqrt(k_h m))`` [-] (the valve adds none at ``u = 0``).
        time_constant: equivalent first-order time constant ``1 / w_h`` [s] used by
            :meth:`SingleRodCylinder.position_model`.
    """

    p1: float
    p2: float
    velocity_gain: float
    velocity_gain_retract: float
    stiffness: float
    natural_frequency: float
    damping_ratio: float
    time_constant: float


class SingleRodCylinder(ConfiguredPlant):
    """Valve-controlled single-rod cylinder with two chamber pressures (module docstring).

    Args:
        params: parameters; defaults to :class:`SingleRodCylinderParams` ().
    """

    kind: ClassVar[str] = 'single_rod_cylinder'
    stage: ClassVar[str] = 'position'
    position_unit: ClassVar[str] = 'm'
    input_label: ClassVar[str] = 'valve command [V]'
    pressure_internals: ClassVar[tuple[str, ...]] = ('p1', 'p2')
    run_cost: ClassVar[float] = 2.0
    Params: ClassVar[type[SingleRodCylinderParams]] = SingleRodCylinderParams
    params: SingleRodCylinderParams

    def drawing(self) -> PlantDrawing:
        """A cylinder along its stroke [x_min, x_max]."""
        return PlantDrawing('stroke', stroke=(float(self.params.x_min), float(self.params.x_max)))

    def __init__(self, params: SingleRodCylinderParams | None = None) -> None:
        self._init_params(params)
        p = self.params
        self.joint_names = ('cylinder',)
        self.state_names = ('x', 'v', 'p1', 'p2')
        self.input_names = ('valve',)
        self.internal_names = ('p1', 'p2', 'q1', 'q2')
        self._rho2 = (p.a2 * p.kq1 / (p.a1 * p.kq2)) ** 2
        self._inv_mass = 1.0 / p.mass

    # -- hydraulics ----------------------------------------------------------------------

    def orifice_flows(self, p1: float, p2: float, u: float) -> tuple[float, float]:
        """Valve flows ``(Q1, Q2)`` [m^3/s] into chamber 1 and out of chamber 2.

        Args:
            p1: forward chamber pressure [Pa].
            p2: return chamber pressure [Pa].
            u: valve command [V]; saturated to ``±u_max``.
        """
        p = self.params
        u = min(max(float(u), -p.u_max), p.u_max)
        if u >= 0.0:
            g3 = math.sqrt(max(p.p_s - p1, 0.0))
            g4 = math.sqrt(max(p2 - p.p_r, 0.0))
        else:
            g3 = math.sqrt(max(p1 - p.p_r, 0.0))
            g4 = math.sqrt(max(p.p_s - p2, 0.0))
        return p.kq1 * g3 * u, p.kq2 * g4 * u

    def chamber_volumes(self, x: float) -> tuple[float, float]:
        """Chamber volumes ``(V1, V2)`` [m^3] at rod position ``x`` [m] (clamped to the stroke)."""
        p = self.params
        xs = min(max(float(x), p.x_min), p.x_max)
        return p.vh1 + p.a1 * xs, p.vh2 - p.a2 * xs

    def balanced_pressures(self, force: float, velocity: float = 0.0) -> tuple[float, float]:
        """Chamber pressures ``(P1, P2)`` [Pa] with ``A1 P1 - A2 P2 = force`` that are steady-flow
        compatible for a valve opening in the direction of ``velocity`` (spec 10.1, one axis).

        For ``velocity >= 0``: ``P2 - Pr = rho^2 (Ps - P1)``; for ``velocity < 0`` the mirrored
        ``Ps - P2 = rho^2 (P1 - Pr)``; ``rho = A2 kq1 / (A1 kq2)``. Clamped to ``[Pr, Ps]``.
        """
        p = self.params
        r2 = self._rho2
        if velocity >= 0.0:
            p1 = (force + p.a2 * (p.p_r + r2 * p.p_s)) / (p.a1 + p.a2 * r2)
            p2 = p.p_r + r2 * (p.p_s - p1)
        else:
            p1 = (force + p.a2 * (p.p_s + r2 * p.p_r)) / (p.a1 + p.a2 * r2)
            p2 = p.p_s - r2 * (p1 - p.p_r)
        return min(max(p1, p.p_r), p.p_s), min(max(p2, p.p_r), p.p_s)

    def friction(self, v: float) -> float:
        """Friction force ``c v + F_c tanh(v / v_c)`` [N] at rod velocity ``v`` [m/s]."""
        p = self.params
        return p.damping * v + p.coulomb * math.tanh(v / p.coulomb_velocity)

    # -- Plant ---------------------------------------------------------------------------

    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        """``[v, dv/dt, dP1/dt, dP2/dt]``; ``x`` (4,), ``u`` (1,) [V], ``d`` (1,) [N]."""
        p = self.params
        xp, v, p1, p2 = x.tolist()
        uv = u.item(0)
        u_max = p.u_max
        if uv > u_max:
            uv = u_max
        elif uv < -u_max:
            uv = -u_max
        ps = p.p_s
        pr = p.p_r
        if uv >= 0.0:
            q1 = p.kq1 * uv * math.sqrt(ps - p1 if p1 < ps else 0.0)
            q2 = p.kq2 * uv * math.sqrt(p2 - pr if p2 > pr else 0.0)
        else:
            q1 = p.kq1 * uv * math.sqrt(p1 - pr if p1 > pr else 0.0)
            q2 = p.kq2 * uv * math.sqrt(ps - p2 if p2 < ps else 0.0)
        a1 = p.a1
        a2 = p.a2
        force = a1 * p1 - a2 * p2 - p.load_force - p.damping * v + d.item(0)
        if p.coulomb > 0.0:
            force -= p.coulomb * math.tanh(v / p.coulomb_velocity)
        acc = force * self._inv_mass
        vx = v
        if xp <= p.x_min:
            xp = p.x_min
            if v <= 0.0:
                vx = 0.0
                if acc < 0.0:
                    acc = 0.0
        elif xp >= p.x_max:
            xp = p.x_max
            if v >= 0.0:
                vx = 0.0
                if acc > 0.0:
                    acc = 0.0
        beta = p.beta_e
        dp1 = beta * (q1 - a1 * vx) / (p.vh1 + a1 * xp)
        dp2 = beta * (a2 * vx - q2) / (p.vh2 - a2 * xp)
        return np.array((vx, acc, dp1, dp2))

    @property
    def input_range(self) -> float:
        """``u_max`` [V]: the valve driver's command range."""
        return float(self.params.u_max)

    def project(self, x: np.ndarray) -> np.ndarray:
        """Clamp the rod into the stroke (velocity into a stop set to 0) and pressures to ``[Pr, Ps]``."""
        p = self.params
        xp, v, p1, p2 = x.tolist()
        ps = p.p_s
        pr = p.p_r
        if p.x_min < xp < p.x_max and pr <= p1 <= ps and pr <= p2 <= ps:
            return x
        if xp <= p.x_min:
            xp = p.x_min
            v = max(v, 0.0)
        elif xp >= p.x_max:
            xp = p.x_max
            v = min(v, 0.0)
        return np.array((xp, v, min(max(p1, pr), ps), min(max(p2, pr), ps)))

    def internals(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``[P1, P2, Q1, Q2]`` [Pa, Pa, m^3/s, m^3/s] with the saturated command."""
        q1, q2 = self.orifice_flows(float(x[2]), float(x[3]), float(u[0]))
        return np.array((x[2], x[3], q1, q2))

    # -- models and set-up ---------------------------------------------------------------

    def linearization(self) -> CylinderLinearization:
        """The small-signal model about the centre with the load force ``F_L`` balanced."""
        p = self.params
        p1, p2 = self.balanced_pressures(p.load_force, 0.0)
        k_v = p.kq1 * math.sqrt(max(p.p_s - p1, 0.0)) / p.a1
        p1_back, _ = self.balanced_pressures(p.load_force, -1.0)
        k_v_back = p.kq1 * math.sqrt(max(p1_back - p.p_r, 0.0)) / p.a1
        k_h = p.beta_e * (p.a1**2 / p.vh1 + p.a2**2 / p.vh2)
        w_h = math.sqrt(k_h / p.mass)
        zeta = p.damping / (2.0 * math.sqrt(k_h * p.mass))
        return CylinderLinearization(
            p1=p1,
            p2=p2,
            velocity_gain=k_v,
            velocity_gain_retract=k_v_back,
            stiffness=k_h,
            natural_frequency=w_h,
            damping_ratio=zeta,
            time_constant=1.0 / w_h,
        )

    def position_model(self, direction: str = 'extend') -> PositionModel:
        """Equivalent linear position-stage model ``mass dv/dt = -damping v + gain u + d``.

        A linearization about the centre (see :class:`CylinderLinearization`): the DC gain
        ``gain / damping`` equals the valve velocity gain from the orifice equation at the
        load-balanced pressures, ``mass`` is the physical moving mass [kg], and the time constant
        ``mass / damping`` is ``1 / w_h``, the corner of the hydraulic resonance. The
        low-frequency moment match ``2 zeta / w_h`` was not used because it vanishes for a
        frictionless load. Units: mass [kg], damping [N s/m], gain [N/V].

        The cylinder is flow-controlled (third order from ``u`` to ``x``), so this first-order
        velocity model is approximate. The extension gain is the default because it is the larger
        one: a law that cancels ``damping * v`` with it under-compensates (adds damping) when
        retracting instead of over-compensating (removing damping) in either direction.

        Args:
            direction: which velocity gain to use: ``'extend'`` (``K_v``, the spec 10.1
                operating point, default), ``'retract'``, or ``'mean'`` (their average).
        """
        lin = self.linearization()
        gains = {
            'extend': lin.velocity_gain,
            'retract': lin.velocity_gain_retract,
            'mean': 0.5 * (lin.velocity_gain + lin.velocity_gain_retract),
        }
        try:
            k_v = gains[direction]
        except KeyError:
            raise ConfigError(
                f"position_model direction must be one of 'extend', 'retract', 'mean', got {direction!r}"
            ) from None
        mass = self.params.mass
        damping = mass / lin.time_constant
        return PositionModel(mass=mass, damping=damping, gain=damping * k_v)

    def perturbed(self, mass: float = 1.0, damping: float = 1.0) -> SingleRodCylinder:
        """Copy with ``mass`` scaled by ``mass`` and the viscous ``damping`` and Coulomb
        ``coulomb`` friction scaled by ``damping``. ``load_force`` is kept (set it explicitly
        when it stands for the weight of the mass)."""
        km = check_scale('mass', mass)
        kc = check_scale('damping', damping)
        p = self.params
        return SingleRodCylinder(
            dataclasses.replace(p, mass=p.mass * km, damping=p.damping * kc, coulomb=p.coulomb * kc)
        )

    def initial_state(self, positions: Any, velocities: Any) -> np.ndarray:
        """``[x, v, P1, P2]`` with pressures that hold the load at zero acceleration.

        ``A1 P1 - A2 P2 = F_L + c v + F_c tanh(v / v_c)``, steady-flow compatible
        (:meth:`balanced_pressures`). ``positions`` [m] must lie in the stroke.
        """
        p = self.params
        x0 = float(as_joint_vector('positions', positions, 1)[0])
        v0 = float(as_joint_vector('velocities', velocities, 1)[0])
        if not p.x_min <= x0 <= p.x_max:
            raise ConfigError(f'initial position {x0} m lies outside the stroke [{p.x_min}, {p.x_max}] m')
        p1, p2 = self.balanced_pressures(p.load_force + self.friction(v0), v0)
        return np.array((x0, v0, p1, p2))
