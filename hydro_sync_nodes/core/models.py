"""What a control law reads of its follower's nominal model, one protocol per plant stage.

A controller is built with the nominal model of its own arm (``Controller(params, local,
model)``). What it may call on that model depends on the stage the law runs on, and each plant
declares its stage (``stage`` class attribute) and provides the methods of that stage's
protocol (checked for every registered plant in ``test/core/plants/test_plant_registry.py``):

=========  ===========================  ==================================================
stage      protocol                     what the laws read
=========  ===========================  ==================================================
position   :class:`PositionStageModel`  ``position_model()``: nominal mass, damping, gain
angle      :class:`AngleStageModel`     ``M(q)``, ``C(q, qd)``, ``G(q)``
arm3       :class:`ArmStageModel`       rigid body split by payload, cylinder kinematics,
                                        chamber volumes, orifice flows, hydraulic ``params``
=========  ===========================  ==================================================
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from .errors import ConfigError
from .types import PositionModel

__all__ = ['AngleStageModel', 'ArmStageModel', 'ControlModel', 'PositionStageModel', 'STAGE_MODELS', 'model_stage']


@runtime_checkable
class ControlModel(Protocol):
    """Every stage: the plant family and the joints (in the order of every per-joint vector)."""

    stage: str
    joint_names: tuple[str, ...]


@runtime_checkable
class PositionStageModel(ControlModel, Protocol):
    def position_model(self) -> PositionModel:
        """Nominal ``m x'' + c x' = b u`` of the joint."""


@runtime_checkable
class AngleStageModel(ControlModel, Protocol):
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)``, (n, n)."""

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``C(q, qd)``, (n, n), with ``C qd`` the Coriolis and centrifugal torques."""

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G(q)``, (n,)."""


@runtime_checkable
class ArmStageModel(ControlModel, Protocol):
    params: Any
    """Hydraulic parameters (piston areas ``a1``, ``a2``, supply and tank pressures, ...)."""

    def rigid_body(self, q: np.ndarray, qd: np.ndarray, m_l: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, C, G)`` with payload ``m_l`` [kg]."""

    def rigid_body_split(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(Mc, Cc, Gc, ML, CL, GL)``: the rigid body is linear in the payload."""

    def cylinder_kinematics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cylinder displacements [m] and ``J = dx/dq`` [m/rad]."""

    def chamber_volumes(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chamber volumes ``(V1, V2)`` [m^3] at cylinder displacements ``x``."""

    def orifice_flows(self, p1: np.ndarray, p2: np.ndarray, u: np.ndarray,
                      saturate: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Valve flows ``(Q1, Q2)`` [m^3/s]."""


STAGE_MODELS: dict[str, type] = {'position': PositionStageModel, 'angle': AngleStageModel, 'arm3': ArmStageModel}
"""Plant stage -> the protocol its models provide; a stage of a plugin plant that is not listed
provides :class:`ControlModel` only, and the laws that declare that stage agree with it on the rest."""


def model_stage(model: Any, name: str, stages: tuple[str, ...]) -> str:
    """The stage of ``model`` if controller ``name`` (for ``stages``) can run on it, else ConfigError."""
    stage = getattr(model, 'stage', None)
    if stage not in stages:
        raise ConfigError(f'controller {name!r} does not apply to plant stage {stage!r}; it supports {stages}')
    protocol = STAGE_MODELS.get(stage, ControlModel)
    if not isinstance(model, protocol):
        missing = [m for m in dir(protocol) if not m.startswith('_') and not hasattr(model, m)]
        raise ConfigError(f'model {type(model).__name__} declares stage {stage!r} but lacks {", ".join(missing)}')
    return stage
