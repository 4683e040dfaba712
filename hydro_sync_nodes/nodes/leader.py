"""Leader node: publishes ``/leader/reference``, a thin adapter around :class:`~hydro_sync_nodes.engine.agents.Leader`.

The reference of step k is the scenario's reference sampled at ``t_k = k dt`` (one point:
position, velocity, acceleration; stamp t_k). The node follows sim time on ``/clock``: when the
clock reaches t_k it has published every step up to ``k + lookahead_steps`` (never beyond the
last step of the run). The reference is known in advance, so publishing it a step early keeps
the leader off the critical path of a step; the first ``lookahead_steps + 1`` steps go out as
soon as the node is ready. Followers use the reference of exactly their step (buffered by
stamp), so the lookahead changes no value.
"""
from __future__ import annotations

import sys
from typing import Any

from ..contract import TOPIC_CLOCK, TOPIC_REFERENCE, leader_joint_name
from ..core.errors import ConfigError
from ..engine.agents import Leader
from .base import RunNode, main_for
from .wire import stamp_ns, trajectory_wire

__all__ = ['LeaderNode', 'main']


class LeaderNode(RunNode):
    kind = 'leader'

    def __init__(self) -> None:
        super().__init__()
        self.leader = Leader(self.scenario)
        nj = len(self.leader.joint_names)
        self.lookahead = int(self.param['lookahead_steps'])
        if self.lookahead < 0:
            raise ConfigError(f'leader: parameter lookahead_steps must be >= 0, got {self.lookahead}')
        self.wire = trajectory_wire([leader_joint_name(j) for j in self.leader.joint_names], nj, nj, nj)
        self._f = self.wire.fields
        self.next_step = 0
        self.pub = self.publisher(TOPIC_REFERENCE)
        self.subscription(TOPIC_CLOCK, self._on_clock, liveliness=self._on_plant_liveliness)
        self.endpoints_done()

    def publish_upto(self, last: int) -> None:
        last = min(last, self.n_steps - 1)
        f = self._f
        while self.next_step <= last:
            k = self.next_step
            s = self.leader.sample(k)
            f['positions'][:] = s.position
            f['velocities'][:] = s.velocity
            f['accelerations'][:] = s.acceleration
            self.wire.set_stamp(k * self.dt_ns)
            self.pub.publish(self.wire.pack())
            self.next_step = k + 1
            self.progress()
        if self.next_step >= self.n_steps:
            self._report_done()

    def _report_done(self) -> None:
        if self.state not in ('done', 'failed'):
            self.publish_status('done', steps=self.next_step, published={TOPIC_REFERENCE: self.next_step})

    def on_plant_status(self, st: dict[str, Any]) -> None:
        if self.run_over:
            self._report_done()

    def _on_clock(self, data: bytes) -> None:
        self.progress()
        self.publish_upto(stamp_ns(data) // self.dt_ns + self.lookahead)

    def _on_plant_liveliness(self, ev: Any) -> None:
        self.plant_liveliness(ev, f'after publishing {self.next_step} steps')

    def on_ready(self) -> None:
        self.publish_upto(self.lookahead)

    def sim_time_ns(self) -> int:
        return max(0, self.next_step - 1) * self.dt_ns

    def hardware_id(self) -> str:
        return 'leader'

    def diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        level, message, values = super().diagnostics()
        values.update(published=self.next_step, n_steps=self.n_steps)
        return level, message, values



def main(args: list[str] | None = None) -> int:
    return main_for(LeaderNode, args)


if __name__ == '__main__':
    sys.exit(main())
