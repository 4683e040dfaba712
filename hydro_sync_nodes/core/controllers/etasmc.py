"""Event-triggered adaptive sliding-mode control, paper A's ETASMC baseline (spec 4.2).

The ASMC law of :mod:`.asmc` is evaluated only at triggering instants ``t_k`` and its command
is held in between (zero-order hold). The trigger is checked every sample:

    event  <=>  max_j |s_j(t) - s_j(t_k)| >= delta_s   (and t - t_k >= min_inter_event)
            or  t - t_k >= max_hold                      (if max_hold > 0)

and the first sample is always an event. At an event the gains are updated with the held time,
``K_hat_{k+1} = K_hat_k + gamma_K |s(t_k)| (t_k - t_{k-1})`` (same options as ASMC), where the
held time is the sum of the control periods since the previous event (the first event uses the
first period). With ``delta_s = 0`` every sample is an event and the law is ASMC exactly.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import lanes
from ..errors import ConfigError
from ..models import ControlModel
from ..nonideal import Actuator
from ..schema import param
from ..types import ControlInput, ControlOutput, LocalGraph
from .asmc import AsmcController, AsmcParams
from .common import check_dt

__all__ = ['EtasmcController', 'EtasmcParams']

_TIME_TOL = 1e-12  # [s] tolerance of the inter-event time comparisons against summed periods


@dataclass(frozen=True)
class EtasmcParams(AsmcParams):
    """Gains of the ETASMC baseline: the ASMC gains plus the trigger.

    Attributes:
        delta_s: trigger threshold on the change of ``s`` since the last event, >= 0.
        min_inter_event: minimum time between events [s], >= 0 (0: none).
        max_hold: maximum time between events [s], >= 0 (0: unbounded).
    """

    delta_s: float = param(0.02, 'trigger threshold on the change of s since the last event', ge=0.0)
    min_inter_event: float = param(0.0, 'minimum time between events (0: none)', unit='s', ge=0.0)
    max_hold: float = param(0.0, 'maximum time between events (0: unbounded)', unit='s', ge=0.0)

    def validate(self) -> None:
        super().validate()  # the ASMC rules
        if self.max_hold > 0.0 and self.max_hold < self.min_inter_event:
            raise ConfigError(
                f'max_hold must be >= min_inter_event = {self.min_inter_event}, got {self.max_hold}'
            )


class EtasmcController(AsmcController):
    """ASMC recomputed at events, held in between; counts events."""

    name = 'etasmc'
    label = 'ETASMC'
    lane_form = True
    tuned_gains = ('K0', 'gamma_K', 'lam')
    Params = EtasmcParams

    def __init__(self, params: EtasmcParams, local: LocalGraph, model: ControlModel,
                 actuator: Actuator | None = None) -> None:
        super().__init__(params, local, model, actuator)
        self.diagnostic_names = self.diagnostic_names + ('event', 'events')

    def reset(self) -> None:
        """Gains back to ``K0``, no event memory, event count 0."""
        super().reset()
        self._s_k: list[float] | None = None
        self._held: tuple[np.ndarray, np.ndarray] | None = None
        self._elapsed = 0.0
        self.events = 0

    def step(self, inp: ControlInput) -> ControlOutput:
        dt = check_dt(inp.dt)
        p = self.params
        lam = p.lam
        e_p, e_v, a_ref, informed = self._errors(inp)
        s = [e_v[k] + lam * e_p[k] for k in range(self.n)]
        self._elapsed += dt
        s_k = self._s_k
        if s_k is None or self._held is None:
            fire = True
        else:
            fire = ((lanes.maximum([abs(s[k] - s_k[k]) for k in range(self.n)]) >= p.delta_s)
                    & (self._elapsed >= p.min_inter_event - _TIME_TOL))
            if lanes.any_true(p.max_hold > 0.0):
                fire = fire | ((p.max_hold > 0.0) & (self._elapsed >= p.max_hold - _TIME_TOL))
        k_used = list(self.K_hat)
        if lanes.any_true(fire):
            u, acc = self._law(inp, e_v, a_ref, s, self._elapsed, informed)
            if isinstance(fire, np.ndarray) and not fire.all():  # lanes without an event keep what they hold
                self.K_hat = [np.where(fire, new, old) for new, old in zip(self.K_hat, k_used)]
                u, acc = np.where(fire, u, self._held[0]), np.where(fire, acc, self._held[1])
                self._s_k = [np.where(fire, new, old) for new, old in zip(s, s_k)]
                self._elapsed = np.where(fire, 0.0, self._elapsed)
            else:
                self._s_k = s
                self._elapsed = 0.0
            self._held = (u, acc)
            self.events = self.events + fire
        else:  # fresh arrays, so that a caller modifying an output cannot alter the held command
            u, acc = self._held[0].copy(), self._held[1].copy()
        values = s + k_used + [lanes.where(fire, 1.0, 0.0), self.events * 1.0]
        return ControlOutput(u=u, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, values)))
