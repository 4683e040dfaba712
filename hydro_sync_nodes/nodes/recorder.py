"""Recorder node: writes the run's rosbag2/MCAP bag, with the same contract as the offline engine.

It records every topic of :func:`hydro_sync_nodes.contract.run_topics`, in one of two ways
(:data:`~hydro_sync_nodes.nodes.graph_spec.RECORDING_MODES`): with ``record_socket`` set (direct
recording, what ``hydrosync run`` does) every node hands it the bytes of the messages it publishes
on those topics over a local socket (:mod:`~hydro_sync_nodes.nodes.record_link`), read by one
thread in bulk; without it, it subscribes raw (serialized bytes, no deserialization) to each
topic, as a recorder of nodes on other hosts must. Either way it writes each message with its
header stamp (sim time, parsed from the CDR bytes) as MCAP log time and publish time, so bags of the
offline engine and of the distributed system compare directly (``read_run`` of both). Topics
are registered in the contract order with the QoS their publishers offer, under their resolved
names (``/cell_a/arm_1/command`` in namespace ``/cell_a``). It also records ``/diagnostics``
(under the namespace with ``global_topics`` namespaced; only the statuses of this run's nodes:
every node's ``DiagnosticArray``, stamped with that node's sim time; the log time is the stamp,
held back from going backwards, so it stays in the run's timeline); that topic is status data
of the distributed system and not part of the offline bag.

Crash safety comes from :class:`~hydro_sync_nodes.bag.writer.BagWriter`: small chunks
(``chunk_size``), each handed to the OS when complete, and a flush at least every
``flush_period`` s, so a crash of any node, this one included, loses at most the open chunk.

A provisional ``hydro_sync`` record (the run's config, ``status: unknown: ...``) is written when the
bag opens, so even a bag left by a killed recorder says what run it holds; readers take the last
record. The bag is closed (summary, ``metadata.yaml``) when the run is over: once the plant reported
its end state and every other node its final state with the messages it sent (``published``),
as soon as every topic holds that many (or 3 s after the last message, for publishers that
died); 3 s after the last message once the plant was lost; on SIGINT/SIGTERM; or when nothing
arrives for twice ``stall_timeout`` while the plant runs. The ``hydro_sync`` metadata record
(:func:`~hydro_sync_nodes.engine.simulate.run_metadata` with ``engine: distributed``) is
written then, with ``status``, ``mode``, ``run_stats`` (the plant's counts and latencies, the
followers' substitution counts, messages per topic) and ``faults``. While recording, the node
status carries ``steps``, the number of steps every topic holds (the lockstep plant's flow
control).
"""
from __future__ import annotations

import json
import sys
import threading
import time
from functools import partial
from pathlib import Path
from typing import Any

from ..bag.typestore import jazzy_typestore
from ..bag.writer import BagWriter
from ..contract import (MEASURED_LEAVES, METADATA_NAME, MSG_DIAGNOSTIC_ARRAY, TOPIC_DIAGNOSTICS, TOPIC_REFERENCE,
                        TOPIC_VIZ, joint_name, leader_estimate_name, leader_joint_name, parse_arm_topic, run_topics)
from ..core.errors import ConfigError
from ..core.metrics.leader_estimation import ConvergenceWatch, estimate_record
from ..engine.agents import held_estimate_line
from ..engine.simulate import finite_time_json, run_metadata
from . import graph_spec
from .base import ERROR, EXIT_FAILURE, EXIT_OK, OK, RUN_TERMINAL, WARN, RunNode, main_for
from .qos import profile, to_rosbags
from .record_link import RecordServer
from .wire import marker_array_stamp_ns, stamp_ns, trajectory_wire

__all__ = ['RecorderNode', 'main']

_STATUS_PERIOD = 0.05  # progress report [s]
_DRAIN = 3.0  # after the run, wait this long for missing messages (DDS repairs take one 0.1 s heartbeat) [s]


class RecorderNode(RunNode):
    kind = 'recorder'

    def __init__(self) -> None:
        super().__init__()
        sc = self.scenario
        compression = self.param['compression']
        if compression not in ('zstd', 'lz4', 'none'):
            raise ConfigError(f'recorder: parameter compression must be zstd, lz4 or none, got {compression!r}')
        chunk = int(self.param['chunk_size'])
        if chunk < 1024:
            raise ConfigError(f'recorder: parameter chunk_size must be >= 1024 B, got {chunk}')
        self.out = Path(self.param['out'])
        self.bag = BagWriter(self.out, typestore=jazzy_typestore(), chunk_size=chunk, compression=compression)
        self.bag.open()
        self._bag_open = True
        # provisional record, in the file at once: a recorder killed later leaves the run's config in the bag
        provisional = run_metadata(sc, 'distributed')
        provisional.update(status='unknown: the recorder did not close the bag', mode=self.mode, **self._shape())
        self.bag.set_metadata(METADATA_NAME, provisional)
        self.bag.flush()
        self.topics = list(run_topics(sc.n_followers, self.plant, self.actuators).items())
        self.counts = [0] * len(self.topics)
        external = self.plant == 'external'
        # an external plant's joint_states (and actuator_states) come at the hardware's rate, not one per step
        self._per_step = [topic != TOPIC_VIZ and not (external and _from_hardware(topic)) for topic, _ in self.topics]
        self.start_time_ns = 0  # external plant: ROS system time of step 0 (from the conductor)
        self._write = self.bag.write
        self._bag_lock = threading.Lock()  # the link's reader thread writes too
        self._plant_topics = {f'/arm_{i + 1}/plant_state' for i in range(sc.n_followers)} | {TOPIC_VIZ}
        ns = self.namespace
        self._cids: list[int] = []
        self._stamps: list[Any] = []
        for pos, (topic, msgtype) in enumerate(self.topics):
            qos = to_rosbags(profile('viz' if topic == TOPIC_VIZ else 'stream', self.mode, sc.dt))
            cid = self.bag.add_topic(ns + topic, msgtype, qos)
            stamp = marker_array_stamp_ns if topic == TOPIC_VIZ else stamp_ns
            self._cids.append(cid)
            self._stamps.append(stamp)
            if external and _from_hardware(topic):  # from the hardware, over DDS with either recording
                self.subscription(topic, partial(self._on_hardware_message, cid, pos))
            elif self.recording == 'topics':
                live = partial(self._on_liveliness, topic in self._plant_topics, topic)
                self.subscription(topic, partial(self._on_message, cid, pos, stamp), liveliness=live)
        recorded = {topic for topic, _ in self.topics}
        self._published_by = {node: ['/' + e.topic for e in eps if e.direction == 'pub' and '/' + e.topic in recorded]
                              for node, eps in graph_spec.system_endpoints(
                                  sc.topology, self.recording, plant=self.plant,
                                  interface=self.command_interface, actuators=self.actuators).items()}
        self.n_bad_frames = 0
        self._server: RecordServer | None = None
        if self.recording == 'direct':
            try:
                self._server = RecordServer(self.record_socket, self._on_frames)
            except OSError as exc:
                raise ConfigError(f'recorder: {exc}') from None
        self._watch = self._watch_wires = None
        if sc.estimates_leader:  # the finite-time record's leader_estimate entry, from what is recorded
            self._watch = ConvergenceWatch(sc.n_followers, sc.leader_estimator.tolerance)
            self._watch_wires = self._estimate_wires()
        diagnostics = TOPIC_DIAGNOSTICS if self.wire_name(graph_spec.DIAGNOSTICS).startswith('/') \
            else ns + TOPIC_DIAGNOSTICS  # recorded under the name it travels on
        self._diag_cid = self.bag.add_topic(diagnostics, MSG_DIAGNOSTIC_ARRAY,
                                            to_rosbags(profile('diagnostics', self.mode, sc.dt)))
        self._diag_log = 0
        self.n_diagnostics = 0
        self._latest = 0
        prefix = ns.lstrip('/') + '/' if ns else ''
        self._own_statuses = {prefix + n for n in graph_spec.node_names(sc.n_followers, self.plant)}
        self._typestore = jazzy_typestore()
        self.n_foreign_diagnostics = 0
        self._diag_states: dict[str, str] = {}  # status name -> the state its last recorded diagnostics gave
        self.subscription(TOPIC_DIAGNOSTICS, self._on_diagnostics)
        self.endpoints_done()
        self.reason = ''  # why the recorder itself ended the run, if it did
        self.final_status = ''
        self._steps_reported = -1
        self._last_message = time.monotonic()
        self._last_total = 0
        self._run_seen = False
        self._dead_topics: set[str] = set()
        self._leader_lost_after: int | None = None  # complete steps when the leader was lost mid-run
        self.gaps = 0
        self._lost_plant_at: float | None = None
        self._last_flush = time.monotonic()
        self._written_since_flush = False
        self.create_timer(_STATUS_PERIOD, self._on_status_timer, clock=self.steady)
        self.get_logger().info(f'recording {len(self.topics)} topics to {self.out}')

    def _estimate_wires(self) -> dict[int, tuple[int, Any]]:
        """Topic position -> (follower index or -1 for the reference, the layout to read it with)."""
        sc = self.scenario
        joints = sc.nominal_plant(0).joint_names
        nj = len(joints)
        out: dict[int, tuple[int, Any]] = {}
        for pos, (topic, _) in enumerate(self.topics):
            if topic == TOPIC_REFERENCE:
                ref_joints = [leader_joint_name(j) for j in sc.build_reference().joint_names]
                out[pos] = (-1, trajectory_wire(ref_joints, nj, nj, nj))
            parsed = parse_arm_topic(topic)
            if parsed is not None and parsed[1] == 'shared_state':
                i = parsed[0]
                names = [joint_name(i, j) for j in joints] + [leader_estimate_name(i, j) for j in joints]
                out[pos] = (i, trajectory_wire(names, 2 * nj, 2 * nj, 0))
        return out

    def _watch_message(self, pos: int, stamp: int, data: bytes) -> None:
        entry = self._watch_wires.get(pos)
        if entry is None:
            return
        i, wire = entry
        k, rest = divmod(stamp, self.dt_ns)
        if rest or not wire.matches(data):
            return
        p, v = wire.read(data, 'positions'), wire.read(data, 'velocities')
        if i < 0:
            self._watch.reference(k, p, v)
        else:
            nj = len(p) // 2
            self._watch.estimate(i, k, p[nj:], v[nj:])

    def _on_message(self, cid: int, pos: int, stamp_of: Any, data: bytes) -> None:
        self.counts[pos] += 1
        stamp = stamp_of(data)
        if self._watch is not None:
            self._watch_message(pos, stamp, data)
        with self._bag_lock:
            self._write(cid, stamp, data)
        self._latest = stamp if stamp > self._latest else self._latest
        self._written_since_flush = True

    def _on_hardware_message(self, cid: int, pos: int, data: bytes) -> None:
        """An external plant's ``joint_states`` or ``actuator_states`` (stamped by the hardware's clock): logged at
        its arrival in the run's time (ROS system time since step 0), and only while the run is on."""
        if not self.start_time_ns or self.run_over or not self._bag_open:
            return
        log = time.time_ns() - self.start_time_ns
        if log < 0:
            return
        self.counts[pos] += 1
        with self._bag_lock:
            self._write(cid, log, data)
        self._latest = log if log > self._latest else self._latest
        self._written_since_flush = True

    def _shape(self) -> dict[str, str]:
        """The metadata keys of a run against an external plant (none for a simulated one)."""
        if self.plant == 'sim':
            return {}
        return {'plant': self.plant, 'command_interface': self.command_interface}

    def _on_frames(self, frames: list[tuple[int, bytes]]) -> None:
        """Messages from the nodes' record links (the reader thread), written in one call."""
        n_topics = len(self.topics)
        ids, stamps, datas = [], [], []
        latest = self._latest
        for pos, data in frames:
            if pos >= n_topics:
                self.n_bad_frames += 1
                continue
            try:
                stamp = self._stamps[pos](data)
            except Exception:  # noqa: BLE001 - a frame that is not a message of its topic
                self.n_bad_frames += 1
                continue
            ids.append(pos)
            stamps.append(stamp)
            datas.append(data)
            if self._watch is not None:
                self._watch_message(pos, stamp, data)
            latest = stamp if stamp > latest else latest
        with self._bag_lock:
            if not self._bag_open:
                return
            self.bag.write_many([self._cids[pos] for pos in ids], stamps, datas)
        counts = self.counts
        for pos in ids:
            counts[pos] += 1
        self._latest = latest
        self._written_since_flush = True

    def _on_link_events(self) -> None:
        """Nodes whose record link opened or closed: a closed link is a lost publisher (its process ended)."""
        if self._server is None:
            return
        if self._server.error and not self.reason:  # no message reaches the bag any more: end the run now
            self.reason = f'failed: the recorder\'s record link stopped: {self._server.error}'
            self.get_logger().error(self.reason)
            self._finish_recording()
            return
        prefix = self.namespace.lstrip('/') + '/' if self.namespace else ''
        for kind, node in self._server.take_events():
            name = node[len(prefix):] if prefix and node.startswith(prefix) else node
            own = self._topics_of(name)
            if own is None:
                continue
            for topic in own:
                is_plant = topic in self._plant_topics
                if kind == 'closed':
                    self._publisher_lost(is_plant, topic)
                else:
                    self._publisher_back(is_plant, topic)

    def _topics_of(self, name: str) -> list[str] | None:
        """The recorded topics node ``name`` publishes (the plant: one stands for all), ``None`` if not ours."""
        if name == 'plant' and self.plant == 'sim':
            return ['/arm_1/plant_state']
        return self._published_by.get(name)

    def _on_diagnostics(self, data: bytes) -> None:
        if not self._bag_open:  # a node's last diagnostics may come after the bag is closed
            return
        try:  # only this run's nodes: another publisher's (wall-clock) stamps would leave the run's timeline
            statuses = self._typestore.deserialize_cdr(data, MSG_DIAGNOSTIC_ARRAY).status
        except Exception:  # noqa: BLE001 - a message that does not decode is not this run's
            statuses = []
        names = {st.name for st in statuses}
        if not names or not names <= self._own_statuses:
            self.n_foreign_diagnostics += 1
            return
        for st in statuses:
            self._diag_states[st.name] = next((kv.value for kv in st.values if kv.key == 'state'), '')
        self._diag_log = max(self._diag_log, stamp_ns(data))
        with self._bag_lock:
            self._write(self._diag_cid, self._diag_log, data)
        self.n_diagnostics += 1

    def _on_liveliness(self, is_plant: bool, topic: str, ev: Any) -> None:
        if ev.alive_count == 0 and ev.not_alive_count_change > 0:
            self._publisher_lost(is_plant, topic)
        elif ev.alive_count > 0:
            self._publisher_back(is_plant, topic)

    def _publisher_lost(self, is_plant: bool, topic: str) -> None:
        how = 'liveliness' if self._server is None else 'its record link closed'
        if self.plant_state in ('running', *RUN_TERMINAL):
            if is_plant and self._lost_plant_at is None and not self.run_over:
                self._lost_plant_at = time.monotonic()
                if self.plant_state == 'running':  # a plant that already reported its end keeps its status
                    self.reason = f'failed: the plant was lost ({how}) after {self.steps} complete steps'
                    self.get_logger().error(self.reason)
                else:
                    self.get_logger().info(f'the plant exited after reporting {self.plant_state!r}')
            elif not is_plant:
                self._dead_topics.add(topic)
                if topic == TOPIC_REFERENCE and self.plant_state == 'running' and self._leader_lost_after is None:
                    self._leader_lost_after = self.steps
                self.get_logger().warning(f'publisher of {topic} lost ({how})')

    def _publisher_back(self, is_plant: bool, topic: str) -> None:
        if not self.run_over:  # a lapse of one lease, a healed link, a restarted node
            if is_plant and self._lost_plant_at is not None:
                self._lost_plant_at = None
                if self.reason.startswith('failed: the plant was lost'):
                    self.reason = ''
                self.get_logger().warning('the plant is alive again')
            elif not is_plant and topic in self._dead_topics:
                self._dead_topics.discard(topic)
                self.get_logger().info(f'publisher of {topic} alive again')

    @property
    def steps(self) -> int:
        """Complete steps recorded: the fewest messages of a topic whose publisher was not lost (a dead
        leader's or follower's topics stop; the lockstep plant must not wait for them)."""
        per_step = [(topic, n) for (topic, _), n, step in zip(self.topics, self.counts, self._per_step) if step]
        live = [n for topic, n in per_step if topic not in self._dead_topics]
        return min(live) if live else min(n for _, n in per_step)

    def _on_status_timer(self) -> None:
        if self.bag.summary is not None:
            return
        self._on_link_events()
        now = time.monotonic()
        steps = self.steps
        total = sum(self.counts)
        if total != self._last_total:
            gap = now - self._last_message
            if gap > 0.5 and self.plant_state == 'running' and self.gaps < 5:
                self.gaps += 1
                self.get_logger().warning(f'messages resumed after {gap:.2f} s without any ({total} recorded)')
            self._last_total = total
            self._last_message = now
            self.progress()
        if steps != self._steps_reported and self.state in ('ready', 'running'):
            self._steps_reported = steps
            self.publish_status('running' if self.state == 'ready' else None, steps=steps)
        if self._written_since_flush and now - self._last_flush >= self.param['flush_period']:
            with self._bag_lock:
                self.bag.flush()
            self._last_flush = now
            self._written_since_flush = False
        if self.run_over:
            quiet = now - max(self._last_message, self._terminal_since or now)
            if (self._all_reported() and self._missing() == 0 and self._diagnostics_final()) or quiet > _DRAIN:
                self._finish_recording()
        elif self._lost_plant_at is not None and now - self._last_message > _DRAIN:
            self._finish_recording()

    def _published(self) -> dict[str, int]:
        """Messages each topic's publisher reports it sent (from the final node states)."""
        out: dict[str, int] = {}
        for st in self.peers.values():
            pub = st.get('published')
            if isinstance(pub, dict):
                out.update({str(t): int(n) for t, n in pub.items()})
        return out

    def _all_reported(self) -> bool:
        """Every other node sent its final state, or (a follower) its publishers lost liveliness."""
        for name in graph_spec.node_names(self.scenario.n_followers, self.plant):
            if name == 'recorder' or self.peers.get(name, {}).get('state') in ('done', 'failed', *RUN_TERMINAL):
                continue
            if name.startswith('follower_') and f'/arm_{name.split("_")[1]}/command' in self._dead_topics:
                continue
            if name == 'leader' and TOPIC_REFERENCE in self._dead_topics:
                continue
            return False
        return True

    def _diagnostics_final(self) -> bool:
        """Every node that sent its final state has its diagnostics of that state recorded too."""
        prefix = self.namespace.lstrip('/') + '/' if self.namespace else ''
        for name, st in self.peers.items():
            state = st.get('state')
            if name != 'recorder' and state in ('done', 'failed', *RUN_TERMINAL):
                if self._diag_states.get(prefix + name) != state:
                    return False
        return True

    def _missing(self) -> int:
        published = self._published()
        return sum(max(0, published[t] - n) for (t, _), n in zip(self.topics, self.counts) if t in published)

    def on_watchdog(self, now: float) -> None:
        limit = 2.0 * self.param['stall_timeout']
        if self.plant_state == 'running' and now - self._last_message > limit and not self.reason:
            self.reason = f'failed: the recorder got no message for {limit:g} s after {self.steps} complete steps'
            self.get_logger().error(self.reason)
            self._finish_recording()

    # ------------------------------------------------------------------ closing

    def _compose_status(self) -> str:
        plant = self.peers.get(self.conductor, {})
        pstate = plant.get('state')
        if self.reason:
            status = self.reason
        elif pstate in RUN_TERMINAL:
            status = str(plant.get('status') or pstate)
        else:
            status = f'stopped: the run did not finish (plant state {pstate or "unknown"})'
        if self._leader_lost_after is not None and not self.reason:
            lost = (f'the leader was lost (liveliness) after {self._leader_lost_after} complete steps; the pinned '
                    'followers held its last reference, then commanded the safe state')
            status = f'degraded: {lost}' if status == 'completed' else f'{status}; {lost}'
        held = [(i, int((self.peers.get(f'follower_{i + 1}', {}).get('counts') or {}).get('estimate_held_steps', 0)))
                for i in range(self.scenario.n_followers)]
        held = [held_estimate_line(i, n) for i, n in held if n]
        if held and not status.startswith('failed'):
            lines = '; '.join(held)
            status = f'degraded: {lines}' if status == 'completed' else f'{status}; {lines}'
        missing = self._missing()
        if missing:
            total = sum(self._published().values())
            if status == 'completed':
                status = f'incomplete: the recorder missed {missing} of {total} messages of a completed run'
            else:
                status += f'; the recorder missed {missing} of {total} messages'
        return status

    def _metadata(self, status: str) -> dict[str, str]:
        md = run_metadata(self.scenario, 'distributed')
        md['status'] = status
        md['mode'] = self.mode
        md.update(self._shape())
        plant = {k: v for k, v in self.peers.get(self.conductor, {}).items()
                 if k not in ('node', 'state', 'status', 'faults', 'published')}
        followers = {name: st.get('counts') for name, st in sorted(self.peers.items())
                     if name.startswith('follower_') and st.get('counts') is not None}
        stats = {'plant': plant, 'followers': followers,
                 'recorded': {topic: n for (topic, _), n in zip(self.topics, self.counts)}}
        md['run_stats'] = json.dumps(stats, sort_keys=True)
        md['faults'] = json.dumps(self.peers.get(self.conductor, {}).get('faults', []))
        reaching = [self.peers.get(f'follower_{i + 1}', {}).get('reaching') for i in range(self.scenario.n_followers)]
        sc = self.scenario
        estimate = None if self._watch is None else estimate_record(
            sc.topology.adjacency, sc.topology.pinning, sc.leader_estimator, sc.dt, sc.n_steps, self._watch,
            sc.build_reference().bounds())
        if all(r is not None for r in reaching) or estimate is not None:
            # the record of the offline engine: from the followers' final states and the recorded estimates
            md['finite_time'] = finite_time_json(reaching if all(r is not None for r in reaching) else None, estimate)
        return md

    def _close_bag(self) -> None:
        if not self._bag_open:
            return
        status = self._compose_status()
        self._bag_open = False
        self.final_status = status
        md = self._metadata(status)
        with self._bag_lock:  # the link's thread writes nothing after this
            self.bag.set_metadata(METADATA_NAME, md)
            self.bag.set_custom_data(METADATA_NAME, json.dumps(md, sort_keys=True))
            summary = self.bag.close()
        if self._server is not None:
            self._server.close()
        log = self.get_logger().info if status == 'completed' else self.get_logger().error
        log(f'bag closed: {self.out} ({summary.message_count} messages); status: {status}')

    def _finish_recording(self) -> None:
        if self.bag.summary is not None:
            return
        self._close_bag()
        self.publish_status('closed', bag=str(self.out), status=self.final_status, steps=self.steps,
                            messages=sum(self.counts))
        self._status_pub.wait_for_all_acked(_ack_timeout())
        self.finish(EXIT_OK if not self.reason.startswith('failed: the recorder') else EXIT_FAILURE)

    def on_plant_status(self, st: dict[str, Any]) -> None:
        if st.get('state') == 'running' and not self.start_time_ns:
            self.start_time_ns = int(st.get('start_time_ns') or 0)
        if st.get('state') == 'running' and not self._run_seen:
            self._run_seen = True
            self._last_message = time.monotonic()

    def fail(self, message: str) -> None:
        self.reason = f'failed: recorder: {message}'
        super().fail(message)

    def on_interrupt(self) -> int:
        if self.bag.summary is None and not self.reason:
            self.reason = f'stopped: interrupted after {self.steps} complete steps'
        return super().on_interrupt()

    def close(self) -> None:
        self._close_bag()

    def sim_time_ns(self) -> int:
        return self._latest

    def hardware_id(self) -> str:
        return f'bag {self.out}'

    def diagnostics(self) -> tuple[int, str, dict[str, Any]]:
        level, message, values = super().diagnostics()
        if self.reason.startswith('failed'):
            level, message = ERROR, self.reason
        elif self.final_status:
            level = OK if self.final_status == 'completed' else WARN
            message = f'{self.state}: {self.final_status}'
        elif level == OK and (self.gaps or self._dead_topics):
            level = WARN
        values.update(steps=self.steps, messages=sum(self.counts), diagnostics=self.n_diagnostics,
                      foreign_diagnostics=self.n_foreign_diagnostics, bag=str(self.out), recording=self.recording,
                      bad_frames=self.n_bad_frames,
                      dead_topics=sorted(self._dead_topics))
        return level, message, values

    def code_after_run(self) -> int:
        return EXIT_FAILURE if self.state == 'failed' else EXIT_OK


def _from_hardware(topic: str) -> bool:
    """An external plant's topic: sent at the hardware's rate and stamped by its clock."""
    return topic.rsplit('/', 1)[-1] in MEASURED_LEAVES


def _ack_timeout() -> Any:
    from rclpy.duration import Duration

    return Duration(seconds=2.0)


def main(args: list[str] | None = None) -> int:
    return main_for(RecorderNode, args)


if __name__ == '__main__':
    sys.exit(main())
