"""Turn an offline :class:`~hydro_sync_nodes.engine.runlog.RunLog` into a rosbag2/MCAP bag.

Every row k of the run becomes one message on each contract topic, stamped ``t_k`` (header stamp,
MCAP log time and publish time alike; sim time from 0), written in the order a live system
publishes them: ``/leader/reference``, then for each follower ``joint_states``, ``actuator_states``
(only where the plant has measured actuator states), ``shared_state``, ``command``,
``controller_state``, ``plant_state``, ``plant_internals``. Field use is the one of
``interfaces_doc/topics.md`` (``joint_states`` carries the joints only; the measured extra states
go to ``actuator_states``, name[k] -> position[k]); :mod:`hydro_sync_nodes.bag.reader` is the inverse. ``RunLog.extra`` is not
written (it is not part of the contract). Every :func:`~hydro_sync_nodes.engine.viz.viz_every`-th
step also gets the ``/viz/arms`` markers of the true joint positions, after that step's other
messages, as the plant node publishes them (:mod:`hydro_sync_nodes.bag.markers`).

The run's metadata is written twice: as the MCAP metadata record ``hydro_sync`` right after the
file header (the source of truth, it survives a crash and travels with the ``.mcap`` alone), and
JSON-encoded under ``custom_data['hydro_sync']`` of ``metadata.yaml`` (so tools that only read
``metadata.yaml``, or copies converted by rosbags that drop MCAP metadata, keep it).
"""
from __future__ import annotations

import json
import shutil
from typing import TYPE_CHECKING

import numpy as np

from hydro_sync_nodes.contract import (
    ACTUATOR_LEAF,
    FOLLOWER_LEAVES,
    METADATA_NAME,
    MSG_JOINT_TRAJECTORY,
    MSG_MARKER_ARRAY,
    TOPIC_REFERENCE,
    TOPIC_VIZ,
    arm_topic,
    joint_name,
    leader_estimate_name,
    leader_joint_name,
    namespaced,
    normalize_namespace,
    seconds_to_ns,
)
from hydro_sync_nodes.engine.viz import arms_view, viz_every

from .cdr import EncodedBatch, encode_joint_state_batch, encode_joint_trajectory_batch
from .errors import BagFormatError
from .markers import encode_marker_array
from .typestore import jazzy_typestore
from .writer import DEFAULT_CHUNK_SIZE, BagSummary, BagWriter, Compression

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from numpy.typing import NDArray
    from rosbags.typesys.store import Typestore

    from hydro_sync_nodes.engine.runlog import FollowerLog, RunLog

__all__ = ['BLOCK_STEPS', 'FOLLOWER_ORDER', 'run_messages', 'step_stamps_ns', 'write_run']

BLOCK_STEPS = 4096
"""Steps encoded at a time; bounds the memory of :func:`write_run` for long runs."""


def step_stamps_ns(log: RunLog) -> NDArray[np.int64]:
    """(K,) stamp of each step [ns], ``seconds_to_ns(t[k])``.

    Raises:
        BagFormatError: ``t`` is not 1-D or has a negative time.
    """
    t = np.asarray(log.t, dtype=np.float64)
    if t.ndim != 1:
        msg = f'run log t has shape {t.shape}, expected (K,).'
        raise BagFormatError(msg)
    stamps = np.fromiter((seconds_to_ns(float(x)) for x in t), dtype=np.int64, count=t.shape[0])
    if stamps.size and stamps.min() < 0:
        msg = f'run log starts at negative time {float(t.min())} s.'
        raise BagFormatError(msg)
    return stamps


def _check(name: str, arr: np.ndarray, rows: int, width: int) -> None:
    shape = np.shape(arr)
    if shape != (rows, width):
        msg = f'run log {name} has shape {shape}, expected ({rows}, {width}).'
        raise BagFormatError(msg)


def _validate(log: RunLog, rows: int) -> None:
    nj = len(log.leader_joint_names)
    for field in ('reference_position', 'reference_velocity', 'reference_acceleration'):
        _check(field, getattr(log, field), rows, nj)
    for i, f in enumerate(log.followers):
        j, u = len(f.joint_names), len(f.input_names)
        widths = {
            'measured_position': j, 'measured_velocity': j,
            'true_position': j, 'true_velocity': j, 'command': u, 'applied_input': u,
            'diagnostics': len(f.diagnostic_names), 'internals': len(f.internal_names),
            'measured_extra': len(f.extra_names),
        }
        if f.leader_estimate_position is not None:
            widths.update(leader_estimate_position=j, leader_estimate_velocity=j)
        for field, width in widths.items():
            _check(f'follower {i} {field}', getattr(f, field), rows, width)


FOLLOWER_ORDER = ('joint_states', 'actuator_states', 'shared_state', 'command', 'controller_state', 'plant_state',
                  'plant_internals')
"""Publish order of one follower's topics within a step (``actuator_states`` only where the plant has some)."""


def _follower_encoders(i: int, f: FollowerLog, dt_ns: int) -> dict[str, Callable[[NDArray[np.int64], slice], EncodedBatch]]:
    joints = [joint_name(i, j) for j in f.joint_names]
    extras = [joint_name(i, e) for e in f.extra_names]
    inputs = [joint_name(i, u) for u in f.input_names]
    diag, internal = list(f.diagnostic_names), list(f.internal_names)

    def shared_state(s: NDArray[np.int64], b: slice) -> EncodedBatch:
        if f.leader_estimate_position is None:
            return encode_joint_trajectory_batch(s, joints, positions=f.measured_position[b],
                                                 velocities=f.measured_velocity[b])
        names = joints + [leader_estimate_name(i, j) for j in f.joint_names]
        return encode_joint_trajectory_batch(
            s, names, positions=np.hstack((f.measured_position[b], f.leader_estimate_position[b])),
            velocities=np.hstack((f.measured_velocity[b], f.leader_estimate_velocity[b])),
            time_from_start_ns=f.leader_estimate_age[b] * dt_ns)

    encoders = {
        'joint_states': lambda s, b: encode_joint_state_batch(s, joints, position=f.measured_position[b],
                                                              velocity=f.measured_velocity[b]),
        'actuator_states': lambda s, b: encode_joint_state_batch(s, extras, position=f.measured_extra[b]),
        'shared_state': shared_state,
        'command': lambda s, b: encode_joint_state_batch(s, inputs, effort=f.command[b]),
        'controller_state': lambda s, b: encode_joint_state_batch(s, diag, position=f.diagnostics[b]),
        'plant_state': lambda s, b: encode_joint_state_batch(
            s, joints, position=f.true_position[b], velocity=f.true_velocity[b], effort=f.applied_input[b]),
        'plant_internals': lambda s, b: encode_joint_state_batch(s, internal, position=f.internals[b]),
    }
    if not extras:
        del encoders[ACTUATOR_LEAF]
    return encoders


def run_messages(
    log: RunLog,
) -> list[tuple[str, str, Callable[[NDArray[np.int64], slice], EncodedBatch]]]:
    """Topics of a run in publish order, each with its type and a function encoding a block of steps.

    Returns:
        ``[(topic, msgtype, encode), ...]``; ``encode(stamps_ns[block], block)`` gives the
        messages of that topic for the steps in slice ``block``.
    """
    leader = [leader_joint_name(j) for j in log.leader_joint_names]
    out: list[tuple[str, str, Callable[[NDArray[np.int64], slice], EncodedBatch]]] = [(
        TOPIC_REFERENCE, MSG_JOINT_TRAJECTORY,
        lambda s, b: encode_joint_trajectory_batch(
            s, leader, positions=log.reference_position[b], velocities=log.reference_velocity[b],
            accelerations=log.reference_acceleration[b]),
    )]
    for i, f in enumerate(log.followers):
        encoders = _follower_encoders(i, f, seconds_to_ns(log.dt))
        out.extend((arm_topic(i, leaf), FOLLOWER_LEAVES[leaf][0], encoders[leaf]) for leaf in FOLLOWER_ORDER
                   if leaf in encoders)
    return out


def write_run(
    log: RunLog,
    path: Path | str,
    *,
    typestore: Typestore | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    compression: Compression = 'zstd',
    namespace: str = '',
) -> BagSummary:
    """Write a run as a rosbag2 directory with MCAP storage.

    Args:
        log: the run; arrays (K, width) as documented in :mod:`hydro_sync_nodes.engine.runlog`.
        path: bag directory to create (must not exist).
        typestore: typestore for schemas and hashes; :func:`jazzy_typestore` when ``None``.
        chunk_size: uncompressed MCAP chunk size [B].
        compression: ``'zstd'``, ``'lz4'`` or ``'none'``.
        namespace: ROS namespace put before every topic (``'/cell_a'``: ``/cell_a/arm_1/command``), as a
            distributed run under that namespace records them; ``''`` for none.

    Returns:
        Counts, time range and size of the written bag.

    If writing fails part way (or is interrupted), the partial bag directory is removed.

    Raises:
        BagFormatError: ``path`` exists, an array has the wrong shape, a time is negative, or the
            namespace is not a ROS namespace.
    """
    try:
        namespace = normalize_namespace(namespace)
    except ValueError as exc:
        raise BagFormatError(f'{exc}.') from None
    stamps = step_stamps_ns(log)
    rows = stamps.shape[0]
    _validate(log, rows)
    bad = next((k for k, v in log.metadata.items() if not isinstance(k, str) or not isinstance(v, str)), None)
    if bad is not None:
        msg = f'run log metadata entry {bad!r} is not a string key with a string value.'
        raise BagFormatError(msg)
    messages = run_messages(log)
    store = jazzy_typestore() if typestore is None else typestore
    view = arms_view(log.metadata.get('config_yaml'), len(log.followers),
                     log.followers[0].joint_names if log.followers else ())
    every = viz_every(seconds_to_ns(log.dt)) if log.dt > 0 else 1
    arms = [f.true_position for f in log.followers]
    bag = BagWriter(path, typestore=store, chunk_size=chunk_size, compression=compression)
    try:
        with bag:
            bag.set_metadata(METADATA_NAME, log.metadata)
            bag.set_custom_data(METADATA_NAME, json.dumps(log.metadata, sort_keys=True))
            ids = [bag.add_topic(namespaced(topic, namespace), msgtype) for topic, msgtype, _ in messages]
            viz_id = bag.add_topic(namespaced(TOPIC_VIZ, namespace), MSG_MARKER_ARRAY)
            m = len(ids)
            for start in range(0, rows, BLOCK_STEPS):
                block = slice(start, min(start + BLOCK_STEPS, rows))
                block_stamps = stamps[block]
                n = block_stamps.shape[0]
                batches = [list(encode(block_stamps, block)) for _, _, encode in messages]
                # step-major, topic-minor: every message of step k before any of step k + 1
                datas = [batch[k] for k in range(n) for batch in batches]
                cids, times = ids * n, np.repeat(block_stamps, m).tolist()
                # the markers of step k follow its other messages (last first, so earlier places stay put)
                for k in reversed(range(-start % every, n, every)):
                    stamp = int(block_stamps[k])
                    at = (k + 1) * m
                    datas.insert(at, encode_marker_array(stamp, view.markers([a[start + k].tolist() for a in arms])))
                    cids.insert(at, viz_id)
                    times.insert(at, stamp)
                bag.write_many(cids, times, datas)
    except BaseException:
        if bag.path.is_dir():  # a half-exported run would look complete: remove it
            shutil.rmtree(bag.path, ignore_errors=True)
        raise
    return bag.close()
