"""An example follower law for hydro_sync_nodes: PD on the tracking or consensus error with model
feed-forward, declared once and found through the ``hydro_sync_nodes.controllers`` entry point.

Per joint, with ``e_p, e_v`` the follower's errors and ``a_ref`` the reference acceleration
(tracking: against the leader, or the follower's leader estimate where it is not pinned;
consensus: the local consensus errors over its neighbours, normalised by its degree):

    a_cmd = a_ref - kp e_p - kd e_v,     u = (m_hat a_cmd + c_hat v) / b_hat    (position stage)
    tau = M(q) a_cmd + C(q, qd) qd + G(q)                                       (angle stage)

The helpers of ``BaselineController`` work on floats and on lane arrays alike, so the law has a
lane form: batch mode runs many runs of it at once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hydro_sync_nodes.core.controllers.baseline import BaselineController
from hydro_sync_nodes.core.controllers.common import ACCEL_SOURCES, ERROR_MODES
from hydro_sync_nodes.core.schema import param
from hydro_sync_nodes.core.types import ControlInput, ControlOutput

__all__ = ['ExamplePdController', 'ExamplePdParams']


@dataclass(frozen=True)
class ExamplePdParams:
    """Gains of the example PD law."""

    kp: float = param(25.0, 'position gain', unit='1/s^2', ge=0.0)
    kd: float = param(10.0, 'velocity gain', unit='1/s', ge=0.0)
    error: str = param('auto', 'error definition (auto: tracking where pinned, else consensus)', choices=ERROR_MODES)
    accel_source: str = param('leader', "source of the neighbours' accelerations (leader: a_0 where pinned)",
                              choices=ACCEL_SOURCES)

    def validate(self) -> None:
        """Rules that tie parameters together: none here (each range is declared above)."""


class ExamplePdController(BaselineController):
    """PD with model feed-forward (the example plugin law)."""

    name = 'example_pd'
    label = 'PD (example)'
    stages = ('position', 'angle')
    Params = ExamplePdParams
    lane_form = True
    tuned_gains = ('kp', 'kd')
    gain_file = 'tuned_gains.yaml'

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.diagnostic_names = tuple(f'a_cmd/{j}' for j in self.joints)

    def reset(self) -> None:
        """The law keeps no state."""

    def step(self, inp: ControlInput) -> ControlOutput:
        e_p, e_v, a_ref, _ = self._errors(inp)
        p = self.params
        a_cmd = [a_ref[k] - p.kp * e_p[k] - p.kd * e_v[k] for k in range(self.n)]
        u, acc = self._command(inp, a_cmd, [0.0] * self.n)
        return ControlOutput(u=u, acceleration=acc, diagnostics=dict(zip(self.diagnostic_names, a_cmd)))
