"""Disturbance-observer-based control, paper A's DOBC baseline (spec 4.6).

Both observers are acceleration-free (auxiliary variable ``z = d_hat - p``) and give exactly
``d e_d/dt = d(d)/dt - L e_d`` for the nominal model, so a constant disturbance is estimated
with rate ``L``. Discretized with forward Euler over the control period, the error of a constant
disturbance shrinks by ``(1 - L dt)`` per step.

*Position stage* (``m dv/dt = -c v + b u + d``), ``p = L m_hat v``:

    dz/dt = -L z + L (c_hat v - b u - L m_hat v),   d_hat = z + L m_hat v,
    u = u_eq - k_s s / b - d_hat / b,   s = e_v + lam e_p.

*Angle stage* (``d = M qdd + C qd + G - tau``), ``p = L M(q) qd`` and ``dM/dt = C + C^T``:

    dz/dt = -L (z + L M qd) + L (G - C^T qd - tau),   d_hat = z + L M qd,
    tau = M (a_ref - lam e_v - k_s s) + C qd + G - d_hat

i.e. the Section 2.3 law with ``k0 = theta_hat = 0`` (consensus errors by default,
``angle_error``), minus the estimate. ``d_hat`` starts at 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import exact, lanes
from ..models import AngleStageModel, ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .baseline import BaselineController
from .common import ACCEL_SOURCES, ERROR_MODES, check_dt

__all__ = ['OBSERVER_INPUTS', 'DobcController', 'DobcParams', 'ElDisturbanceObserver', 'ScalarDisturbanceObserver']

OBSERVER_INPUTS = ('applied', 'commanded')


class ScalarDisturbanceObserver:
    """Acceleration-free observer of ``d`` in ``m dv/dt = -c v + b u + d`` (floats or lanes).

    Call :meth:`estimate` with the measured velocity, then :meth:`update` with the command that is
    applied over the next ``h`` seconds.
    """

    def __init__(self, gain: float, mass: float, damping: float, input_gain: float) -> None:
        self.L = lanes.value(gain)
        self._lm = self.L * float(mass)
        self._c = float(damping)
        self._b = float(input_gain)
        self.reset()

    def reset(self) -> None:
        self._z: float | None = None
        self.d_hat = 0.0

    def estimate(self, v: float) -> float:
        """``d_hat = z + L m_hat v`` (the first call sets ``z`` so that ``d_hat = 0``)."""
        if self._z is None:
            self._z = -self._lm * v
        self.d_hat = self._z + self._lm * v
        return self.d_hat

    def update(self, v: float, u: float, h: float) -> None:
        """Advance ``z`` over ``h`` seconds with velocity ``v`` and applied command ``u``."""
        L = self.L
        self._z += h * (-L * self._z + L * (self._c * v - self._b * u - self._lm * v))


class ElDisturbanceObserver:
    """Acceleration-free observer of ``d`` in ``M qdd + C qd + G = tau + d`` (needs ``dM/dt = C + C^T``)."""

    def __init__(self, gain: float, model: AngleStageModel) -> None:
        self.L = float(gain)
        self.model = model
        self.reset()

    def reset(self) -> None:
        self._z: np.ndarray | None = None
        self.d_hat = np.zeros(len(self.model.joint_names))

    def estimate(self, q: np.ndarray, qd: np.ndarray, mm: np.ndarray) -> np.ndarray:
        """``d_hat = z + L M(q) qd``; ``mm`` is ``M(q)`` (the first call sets ``d_hat = 0``)."""
        p = self.L * exact.matvec(mm, qd)
        if self._z is None:
            self._z = -p
        self.d_hat = self._z + p
        return self.d_hat

    def update(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, h: float,
               cc: np.ndarray | None = None, g: np.ndarray | None = None) -> None:
        """Advance ``z`` over ``h`` seconds with the applied torque ``tau`` (after :meth:`estimate`).

        ``cc = C(q, qd)`` and ``g = G(q)`` may be passed in when the caller already has them.
        """
        L = self.L
        if cc is None:
            cc = self.model.coriolis_matrix(q, qd)
        if g is None:
            g = self.model.gravity(q)
        self._z = self._z + h * (-L * self.d_hat + L * (g - exact.matvec(cc.T, qd) - tau))


@dataclass(frozen=True)
class DobcParams:
    """Gains of the DOBC baseline.

    Attributes:
        lam: sliding-surface slope on the position stage [1/s], > 0 (spec 4: 0.8).
        k_s: linear sliding gain on the position stage [valve units per unit of s], >= 0.
        L: observer gain (both stages) [1/s], > 0.
        feedforward: use the model feedforward.
        error: position-stage errors, ``'auto'`` (tracking where pinned, as spec 4; consensus
            otherwise), ``'tracking'`` or ``'consensus'``.
        accel_source: neighbours' accelerations: ``'leader'`` (``a_0`` where the follower is
            pinned, else its local estimate, :mod:`~hydro_sync_nodes.core.neighbours`) or ``'estimate'``.
        angle_lam: sliding-surface slope on the angle stage [1/s], > 0 (spec 2.3: 5).
        angle_k_s: linear sliding gain on the angle stage [1/s], >= 0 (spec 2.3: 20).
        angle_error: angle-stage errors, ``'consensus'`` (spec 2.3/4.6) or ``'tracking'``.
        observer_input: what the observer integrates as the input, ``'applied'`` (the command
            after the follower's actuator model, saturation and rate limit, where the law knows it:
            the input the plant receives, so ``d_hat`` does not absorb the saturation) or
            ``'commanded'``.
    """

    lam: float = param(0.8, 'sliding-surface slope on the position stage (spec 4: 0.8)', unit='1/s', gt=0.0)
    k_s: float = param(5.0, 'linear sliding gain on the position stage', unit='valve units per unit of s', ge=0.0)
    L: float = param(20.0, 'observer gain (both stages)', unit='1/s', gt=0.0)
    feedforward: bool = param(True, 'use the model feedforward')
    error: str = param('auto', 'position-stage errors (auto: tracking where pinned, else consensus)',
                       choices=ERROR_MODES)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)
    angle_lam: float = param(5.0, 'sliding-surface slope on the angle stage (spec 2.3: 5)', unit='1/s', gt=0.0)
    angle_k_s: float = param(20.0, 'linear sliding gain on the angle stage (spec 2.3: 20)', unit='1/s', ge=0.0)
    angle_error: str = param('consensus', 'angle-stage errors (spec 2.3/4.6: consensus)', choices=ERROR_MODES)
    observer_input: str = param('applied', 'input the observer integrates (applied: after the actuator model)',
                                choices=OBSERVER_INPUTS)


class DobcController(BaselineController):
    """Sliding-surface law with a linear gain plus disturbance-observer compensation."""

    name = 'dobc'
    label = 'DOBC'
    lane_form = True
    tuned_gains = ('lam', 'k_s', 'L')
    Params = DobcParams

    @classmethod
    def error_mode(cls, params: DobcParams, stage: str | None) -> str:
        return params.angle_error if stage == 'angle' else params.error

    def __init__(self, params: DobcParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        if self.stage == 'position':
            self._lam, self._ks = params.lam, params.k_s
            self.observer: ScalarDisturbanceObserver | ElDisturbanceObserver = ScalarDisturbanceObserver(
                params.L, self._m, self._c, self._b
            )
        else:
            self._lam, self._ks = params.angle_lam, params.angle_k_s
            self.observer = ElDisturbanceObserver(params.L, model)
        self.diagnostic_names = tuple(f's/{j}' for j in self.joints) + tuple(f'd_hat/{j}' for j in self.joints)

    def reset(self) -> None:
        """Observer back to ``d_hat = 0`` (re-initialized at the next step), actuator model at rest."""
        self.observer.reset()
        if self.actuator is not None:
            self.actuator.reset()

    def _applied(self, u: np.ndarray, dt: float) -> np.ndarray:
        """The input the observer integrates: ``u`` through the actuator model, or ``u`` itself."""
        return self.applied_input(u, dt) if self.params.observer_input == 'applied' else u

    def step(self, inp: ControlInput) -> ControlOutput:
        dt = check_dt(inp.dt)
        lam, ks, n = self._lam, self._ks, self.n
        e_p, e_v, a_ref, _ = self._errors(inp)
        s = [e_v[k] + lam * e_p[k] for k in range(n)]
        a_eq = [a_ref[k] - lam * e_v[k] for k in range(n)]
        obs = self.observer
        if self.stage == 'position':
            v = lanes.rows(inp.own.velocity)[0]
            d_hat = obs.estimate(v)
            inv_b = self._inv_b
            u, acc = self._command(inp, a_eq, [ks * s[0] * inv_b], [d_hat * inv_b])
            obs.update(v, lanes.rows(self._applied(u, dt))[0], dt)
            d_list = [d_hat]
        else:
            q, qd = inp.own.position, inp.own.velocity
            model = self.model
            mm = model.mass_matrix(q)
            cc = model.coriolis_matrix(q, qd)
            g = model.gravity(q)
            d_vec = obs.estimate(q, qd, mm)
            d_list = d_vec.tolist()
            if self.feedforward:
                acc = np.array([a_eq[k] - ks * s[k] for k in range(n)])
                u = exact.matvec(mm, acc) + exact.matvec(cc, qd) + g - d_vec
            else:
                u = exact.matvec(mm, [-ks * sk for sk in s]) - d_vec
                acc = exact.solve(mm, u + d_vec - exact.matvec(cc, qd) - g)
            obs.update(q, qd, self._applied(u, dt), dt, cc, g)
        return ControlOutput(u=u, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, s + d_list)))
