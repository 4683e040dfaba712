"""Machinery shared by the baseline laws of spec 4 (SMC, ETASMC, PID, fixed-time SMC, DOBC, ASMC).

Every baseline works per joint on one sliding variable ``s = e_v + lam e_p`` built from

* the original tracking errors ``e_p = x_i - x_0``, ``e_v = v_i - v_0`` (``error='tracking'``,
  spec 4, the default; the follower must then be pinned to the leader), or
* the consensus errors of spec 1.2 normalized by the effective degree, ``e_p = eps_i / d_i``,
  ``e_v = deps_i / d_i`` with reference acceleration ``(sum_j a_ij a_j + b_i a_0) / d_i``
  (``error='consensus'``; no leader needed, missing neighbours are left out).

The command is the model feedforward of spec 4 minus a robust term ``w`` (one per joint):

* position stage: ``u = (m_hat (a_ref - lam e_v) + c_hat v) / b - w``, ``w`` in valve units;
* angle stage: ``tau = M(q) (a_ref - lam e_v - w) + C(q, qd) qd + G(q)``, ``w`` a joint
  acceleration [rad/s^2] mapped through the nominal inertia;

and with ``feedforward=False`` only ``-w`` (position) or ``-M(q) w`` (angle) remains.

When a follower has no usable data (tracking mode without a leader sample, or consensus mode
with every neighbour missing and no leader) the reference becomes "stop where you are"
(``e_p = 0``, ``e_v = v``, ``a_ref = 0``) and adaptive laws freeze.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from .. import exact, lanes
from ..errors import ConfigError
from ..models import ControlModel
from ..nonideal import Actuator
from ..types import ControlInput, LocalGraph
from .base import Controller
from .common import local_errors

__all__ = ['BaselineController']


class BaselineController(Controller):
    """Base of the per-joint baseline laws (position and angle stage).

    Only ``error: tracking`` needs the leader; :meth:`leader_required` gives the answer for a
    parameter set and stage, and each instance sets ``self.needs_leader`` accordingly.
    """

    stages = ('position', 'angle')
    pinning_hint = ' (with tracking errors; use error: auto or consensus)'

    @classmethod
    def error_mode(cls, params: Any, stage: str | None) -> str:
        """Error definition the law uses on ``stage`` (``auto``, ``tracking`` or ``consensus``)."""
        return params.error

    @classmethod
    def leader_required(cls, params: Any, stage: str) -> bool:
        return cls.error_mode(params, stage) == 'tracking'

    def __init__(self, params: Any, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        stage = self.stage
        mode = self.error_mode(params, stage)
        self.mode: str = ('tracking' if local.pinned else 'consensus') if mode == 'auto' else mode
        self.needs_leader = self.mode == 'tracking'
        self.joints: tuple[str, ...] = tuple(model.joint_names)
        self.n: int = len(self.joints)
        self.feedforward: bool = bool(getattr(params, 'feedforward', True))
        if stage == 'position':
            pm = model.position_model()
            self._m = float(pm.mass)
            self._c = float(pm.damping)
            self._b = float(pm.gain)
            if not (self._m > 0.0 and self._b != 0.0):
                raise ConfigError(f'controller {self.name!r} needs a nominal mass > 0 and a non-zero input gain')
            self._inv_b = 1.0 / self._b

    # ------------------------------------------------------------------ helpers for subclasses

    def _errors(self, inp: ControlInput) -> tuple[list[float], list[float], list[float], bool]:
        """``(e_p, e_v, a_ref, informed)`` per joint (see the module docstring)."""
        e_p, e_v, acc, degree = local_errors(inp, self.local, self.mode, getattr(self.params, 'accel_source', 'leader'))
        if degree > 0.0:
            if degree != 1.0:
                inv = 1.0 / degree
                e_p = [e * inv for e in e_p]
                e_v = [e * inv for e in e_v]
                acc = [a * inv for a in acc]
            return e_p, e_v, acc, True
        return [0.0] * self.n, lanes.rows(inp.own.velocity), [0.0] * self.n, False

    def _command(
        self, inp: ControlInput, a_eq: list[float], w: list[float], extra: list[float] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(u, acceleration)`` from the equivalent acceleration ``a_eq``, the robust term ``w`` and an
        optional input-level compensation ``extra`` (subtracted from ``u``; valve units or N m).

        The returned acceleration is the one the nominal model predicts for the command without
        ``extra`` (the disturbance-free acceleration the law asks for).
        """
        if self.stage == 'position':
            v = lanes.rows(inp.own.velocity)[0]
            u = -w[0]
            if self.feedforward:
                u += (self._m * a_eq[0] + self._c * v) * self._inv_b
            acc = (self._b * u - self._c * v) / self._m
            if extra is not None:
                u -= extra[0]
            return np.array((u,)), np.array((acc,))
        q, qd = inp.own.position, inp.own.velocity
        mm = self.model.mass_matrix(q)
        if self.feedforward:
            acc = np.array([a_eq[k] - w[k] for k in range(self.n)])
            tau = exact.matvec(mm, acc) + exact.matvec(self.model.coriolis_matrix(q, qd), qd) + self.model.gravity(q)
        else:
            tau = exact.matvec(mm, -np.array(w, dtype=float))
            acc = exact.solve(mm, tau - exact.matvec(self.model.coriolis_matrix(q, qd), qd) - self.model.gravity(q))
        if extra is not None:
            tau = tau - np.array(extra, dtype=float)
        return tau, acc
