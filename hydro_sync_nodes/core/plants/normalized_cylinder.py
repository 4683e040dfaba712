"""Normalized position-stage cylinder (spec 3.2).

One follower cylinder of paper A's height-synchronization stage:

    dx/dt = v,    m dv/dt = -c v + b_u sigma(P_v) u + d,    sigma(P) = sqrt(max(P_s - P, 0) / P_s).

All quantities are normalized (positions may be read as metres). ``u`` is the valve opening
ratio and ``d`` the lumped disturbance force. The virtual chamber pressure ``P_v`` is a constant
parameter here, so ``sigma`` is a constant gain; a scheduled ``P_v(t)`` (spec 3.2 option) belongs
to the caller, which can rebuild the plant or fold the change into ``d``.

State ``[x, v]``, input ``[u]``, joint ``'cylinder'``.
"""
from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import ConfigError
from ..types import PositionModel
from .base import Plant
from ._common import (
    ConfiguredPlant, PlantDrawing, PlantParams, as_joint_vector, check_nonnegative, check_positive, check_scale,
)

__all__ = ['NormalizedCylinder', 'NormalizedCylinderParams']


@dataclass(frozen=True, eq=False)
class NormalizedCylinderParams(PlantParams):
    """Parameters of :class:`NormalizedCylinder` (spec 3.2 defaults, all [A]).

    Attributes:
        mass: normalized moving mass ``m`` [-], > 0.
        damping: normalized viscous damping ``c`` [-], >= 0.
        b_u: valve force gain ``b_u`` [-], > 0.
        p_v: virtual chamber pressure ``P_v`` [-], < ``p_s``.
        p_s: supply pressure ``P_s`` [-], > 0.
    """

    mass: float = 1.0
    damping: float = 0.5
    b_u: float = 1.0
    p_v: float = 0.0
    p_s: float = 1.0

    def validate(self) -> None:
        check_positive('mass', self.mass)
        check_nonnegative('damping', self.damping)
        check_positive('b_u', self.b_u)
        check_positive('p_s', self.p_s)
        if self.p_v >= self.p_s:
            raise ConfigError(
                f"parameter 'p_v' must be below p_s = {self.p_s} (no valve authority otherwise), got {self.p_v}"
            )


class NormalizedCylinder(ConfiguredPlant):
    """Second-order normalized cylinder ``m dv/dt = -c v + b_u sigma u + d`` (spec 3.2).

    Args:
        params: parameters; defaults to :class:`NormalizedCylinderParams` ().
    """

    kind: ClassVar[str] = 'normalized_cylinder'
    lane_form: ClassVar[bool] = True
    stage: ClassVar[str] = 'position'
    position_unit: ClassVar[str] = 'm, normalized'
    input_label: ClassVar[str] = 'valve command [-]'
    Params: ClassVar[type[NormalizedCylinderParams]] = NormalizedCylinderParams
    params: NormalizedCylinderParams

    def drawing(self) -> PlantDrawing:
        """A cylinder along the normalized stroke [-1.5, 1.5]."""
        return PlantDrawing('stroke', stroke=(-1.5, 1.5))

    def __init__(self, params: NormalizedCylinderParams | None = None) -> None:
        self._init_params(params)
        p = self.params
        self.joint_names = ('cylinder',)
        self.state_names = ('x', 'v')
        self.input_names = ('valve',)
        self.internal_names = ()
        self.sigma: float = math.sqrt(max(p.p_s - p.p_v, 0.0) / p.p_s)
        """Valve pressure factor ``sigma(P_v)`` [-]."""
        self._gain = p.b_u * self.sigma
        self._damping = p.damping
        self._inv_mass = 1.0 / p.mass

    def derivatives(self, t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> np.ndarray:
        """``[v, (-c v + b_u sigma u + d) / m]``; ``x`` (2,), ``u`` (1,), ``d`` (1,)."""
        v = x[1]
        return np.array((v, (self._gain * u[0] + d[0] - self._damping * v) * self._inv_mass))

    @classmethod
    def lanes(cls, plants: list[Plant]) -> NormalizedCylinder:  # type: ignore[override]
        """The plants' gains, dampings and inverse masses as lane arrays (``params`` stays the first's)."""
        if not plants or any(type(p) is not cls for p in plants):
            raise ConfigError('lanes of a normalized_cylinder batch must all be normalized_cylinder plants')
        out = copy.copy(plants[0])
        out._gain = np.array([p._gain for p in plants])
        out._damping = np.array([p._damping for p in plants])
        out._inv_mass = np.array([p._inv_mass for p in plants])
        return out

    def position_model(self) -> PositionModel:
        """The exact model ``PositionModel(mass=m, damping=c, gain=b_u sigma)``."""
        p = self.params
        return PositionModel(mass=p.mass, damping=p.damping, gain=self._gain)

    def perturbed(self, mass: float = 1.0, damping: float = 1.0) -> NormalizedCylinder:
        """Copy with ``mass`` scaled by ``mass`` and ``damping`` scaled by ``damping``."""
        km = check_scale('mass', mass)
        kc = check_scale('damping', damping)
        p = self.params
        return NormalizedCylinder(dataclasses.replace(p, mass=p.mass * km, damping=p.damping * kc))

    def initial_state(self, positions: Any, velocities: Any) -> np.ndarray:
        """``[x, v]`` from a position and a velocity (scalars or 1-element sequences)."""
        x = as_joint_vector('positions', positions, 1)
        v = as_joint_vector('velocities', velocities, 1)
        return np.concatenate((x, v))
