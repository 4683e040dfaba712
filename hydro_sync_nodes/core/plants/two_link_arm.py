"""Two-link Euler-Lagrange arm for paper A's angle stage (spec 2.2).

    M(q) qdd + C(q, qd) qd + G(q) + D qd = tau + d

with the Liu two-link benchmark matrices (angles from the horizontal, ``c2 = cos q2``,
``s2 = sin q2``, ``c1 = cos q1``, ``c12 = cos(q1 + q2)``):

    M = [[p1 + p2 + 2 p3 c2, p2 + p3 c2], [p2 + p3 c2, p2]]
    C = [[-p3 qd2 s2, -p3 (qd1 + qd2) s2], [p3 qd1 s2, 0]]
    G = [p4 g c1 + p5 g c12, p5 g c12]

and an optional viscous joint damping ``D = diag(damping)`` (default 0, i.e. the spec model).
``G`` is the gradient of the potential energy ``U = g (p4 sin q1 + p5 sin(q1 + q2))``.

State ``[q1, q2, qd1, qd2]`` [rad, rad/s], input ``tau`` [N m], joints ``'primary_swing'`` (1)
and ``'foot_swing'`` (2).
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

__all__ = ['TwoLinkArm', 'TwoLinkArmParams']

JOINTS = ('primary_swing', 'foot_swing')


def _default_p() -> np.ndarray:
    return np.array([2.90, 0.76, 0.87, 3.04, 0.87])


def _zeros2() -> np.ndarray:
    return np.zeros(2)


@dataclass(frozen=True, eq=False)
class TwoLinkArmParams(PlantParams):
    """Parameters of :class:`TwoLinkArm` (spec 2.2, [R] Liu benchmark).

    Attributes:
        p: lumped inertial parameters ``[p1, p2, p3, p4, p5]``, (5,) [kg m^2 for p1..p3,
            kg m for p4, p5]; ``p1, p2, p4, p5 > 0``, ``p3 >= 0`` and ``p1 p2 > p3^2`` so that
            ``M`` is positive definite for every ``q2``.
        g: gravitational acceleration [m/s^2], >= 0.
        damping: viscous joint damping, (2,) [N m s/rad], >= 0; 0 reproduces the spec model.
    """

    p: np.ndarray = field(default_factory=_default_p)
    g: float = 9.8
    damping: np.ndarray = field(default_factory=_zeros2)

    def validate(self) -> None:
        p = self.p
        for k in (0, 1, 3, 4):
            check_positive(f'p[{k}]', float(p[k]))
        check_nonnegative('p[2]', float(p[2]))
        # det M = p1 p2 - p3^2 cos^2(q2) >= p1 p2 - p3^2
        if p[0] * p[1] <= p[2] ** 2:
            raise ConfigError(
                f"parameter 'p' must satisfy p1*p2 > p3^2 (positive definite M), got {p.tolist()}"
            )
        check_nonnegative('g', self.g)
        check_nonnegative('damping', self.damping)


class TwoLinkArm(ConfiguredPlant):
    """Liu two-link arm, torque-driven (spec 2.2).

    ``mass_matrix``, ``coriolis_matrix`` and ``gravity`` are public: angle-stage controllers use
    them as their nominal model.

    Args:
        params: parameters; defaults to :class:`TwoLinkArmParams` ().
    """

    kind: ClassVar[str] = 'two_link_arm'
    stage: ClassVar[str] = 'angle'
    position_unit: ClassVar[str] = 'rad'
    input_label: ClassVar[str] = 'joint torque [N m]'
    run_cost: ClassVar[float] = 1.5
    Params: ClassVar[type[TwoLinkArmParams]] = TwoLinkArmParams
    params: TwoLinkArmParams

    def drawing(self) -> PlantDrawing:
        """Two links of 1 m and 0.8 m (a sketch: the model has no link lengths)."""
        return PlantDrawing('links', lengths=(1.0, 0.8))

    def __init__(self, params: TwoLinkArmParams | None = None) -> None:
        self._init_params(params)
        p = self.params
        self.joint_names = JOINTS
        self.state_names = tuple(f'q/{j}' for j in JOINTS) + tuple(f'qd/{j}' for j in JOINTS)
        self.input_names = JOINTS
        self.internal_names = ()
        p1, p2, p3, p4, p5 = (float(v) for v in p.p)
        self._p12 = p1 + p2
        self._p2 = p2
        self._p3 = p3
        self._g4 = p4 * p.g
        self._g5 = p5 * p.g
        self._b1 = float(p.damping[0])
        self._b2 = float(p.damping[1])

    # -- nominal model -------------------------------------------------------------------

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(q)``, (2, 2) [kg m^2]; ``q`` (2,) [rad]."""
        c2 = math.cos(q[1])
        m12 = self._p2 + self._p3 * c2
        return np.array(((self._p12 + 2.0 * self._p3 * c2, m12), (m12, self._p2)))

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix ``C(q, qd)``, (2, 2) [kg m^2/s], with ``dM/dt - 2C`` skew."""
        h = self._p3 * math.sin(q[1])
        return np.array(((-h * qd[1], -h * (qd[0] + qd[1])), (h * qd[0], 0.0)))

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque ``G(q)``, (2,) [N m]."""
        c12 = math.cos(q[0] + q[1])
        return np.array((self._g4 * math.cos(q[0]) + self._g5 * c12, self._g5 * c12))

    def potential_energy(self, q: np.ndarray) -> float:
        """``U(q) = g (p4 sin q1 + p5 sin(q1 + q2))`` [J], with ``G = dU/dq``."""
        return self._g4 * math.sin(q[0]) + self._g5 * math.sin(q[0] + q[1])

    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """``0.5 qd^T M(q) qd`` [J]."""
        qd = np.asarray(qd, dtype=float)
        return 0.5 * exact.dot(qd, exact.matvec(self.mass_matrix(q), qd))

    # -- Plant ---------------------------------------------------------------------------

    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        """``[qd, M^-1 (tau + d - C qd - G - D qd)]``; ``x`` (4,), ``u`` (2,) [N m], ``d`` (2,) [N m]."""
        q1, q2, w1, w2 = x.tolist()
        tau1, tau2 = u.tolist()
        d1, d2 = d.tolist()
        c2 = math.cos(q2)
        h = self._p3 * math.sin(q2)
        c12 = math.cos(q1 + q2)
        m11 = self._p12 + 2.0 * self._p3 * c2
        m12 = self._p2 + self._p3 * c2
        m22 = self._p2
        g2 = self._g5 * c12
        # r = tau + d - C qd - G - D qd
        r1 = tau1 + d1 + h * (2.0 * w1 + w2) * w2 - self._g4 * math.cos(q1) - g2 - self._b1 * w1
        r2 = tau2 + d2 - h * w1 * w1 - g2 - self._b2 * w2
        inv_det = 1.0 / (m11 * m22 - m12 * m12)
        return np.array((w1, w2, (m22 * r1 - m12 * r2) * inv_det, (m11 * r2 - m12 * r1) * inv_det))

    def perturbed(self, mass: float = 1.0, damping: float = 1.0) -> TwoLinkArm:
        """Copy with all of ``p`` (inertias and gravity moments) scaled by ``mass`` and the
        joint ``damping`` scaled by ``damping`` (a no-op while damping is 0)."""
        km = check_scale('mass', mass)
        kc = check_scale('damping', damping)
        p = self.params
        return TwoLinkArm(dataclasses.replace(p, p=p.p * km, damping=p.damping * kc))

    def initial_state(self, positions: Any, velocities: Any) -> np.ndarray:
        """``[q, qd]`` from joint angles (2,) [rad] and rates (2,) [rad/s]."""
        q = as_joint_vector('positions', positions, 2)
        qd = as_joint_vector('velocities', velocities, 2)
        return np.concatenate((q, qd))
