"""Bag -> :class:`RunTrace`: one pass over the bag, then arrays aligned on common stamps."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ...bag.errors import BagFormatError
from ...bag.reader import read_run
from ...contract import LEADER_ESTIMATE, ns_to_seconds
from .trace import FollowerTrace, RunTrace

__all__ = ['trace_from_bag']


def _select(stamps: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Row indices of ``stamps`` (sorted) at the stamps ``keep`` (a subset)."""
    return np.searchsorted(stamps, keep)


def _held(stamps: np.ndarray, values: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, int]:
    """``values`` held from the last stamp at or before each of ``at`` (zero before the first).

    This is what the plant does with a command that did not arrive in its period. Returns the
    rows and how many of ``at`` had no sample of their own.
    """
    width = values.shape[1] if values.ndim == 2 else 0
    if stamps.size == 0:
        return np.zeros((at.size, width)), int(at.size)
    idx = np.searchsorted(stamps, at, side='right') - 1
    out = values[np.maximum(idx, 0)].copy()
    out[idx < 0] = 0.0
    own = (idx >= 0) & (stamps[np.maximum(idx, 0)] == at)
    return out, int(at.size - np.count_nonzero(own))


def trace_from_bag(path: str | Path, *, allow_truncated: bool = False) -> RunTrace:
    """Read a bag for scoring.

    Samples are the stamps present on ``/leader/reference`` and on every follower's
    ``plant_state`` (a live recording may miss a few messages at the very end of a killed run);
    stamps are sim time, never wall clock. A bag without any ``plant_state`` (a run of real arms)
    is scored from the measured ``joint_states`` (their joints, in the reference's width) with the
    command as the input: :attr:`RunTrace.measured`. A step without its own ``command`` or
    ``controller_state`` (a realtime follower that skipped it) holds the previous one, as the
    plant did; how many were held is in ``metadata['held_commands']`` (JSON list per follower).

    Raises:
        BagFormatError: the bag is unreadable or lacks a needed topic (named in the message).
    """
    data = read_run(path, allow_truncated=allow_truncated)
    if not data.followers:
        raise BagFormatError(f'{path}: bag has no /arm_<i>/ follower topics')
    ref = data.reference
    common = ref.stamps_ns
    if data.metadata.get('plant') == 'external':
        data = _on_run_steps(data, path)
    with_plant = [f.plant_state.stamps_ns.size > 0 for f in data.followers]
    measured = not any(with_plant)
    if not all(with_plant) and not measured:
        lacking = ', '.join(f'/arm_{f.index + 1}/plant_state' for f, has in zip(data.followers, with_plant) if not has)
        raise BagFormatError(f'{path}: {lacking} has no messages while other followers\' plant_state has; '
                             'nothing to score')
    leaf = 'joint_states' if measured else 'plant_state'
    nj = ref.positions.shape[1]
    for f in data.followers:
        if f.command.stamps_ns.size == 0:
            raise BagFormatError(f'{path}: /arm_{f.index + 1}/command has no messages; nothing to score')
        common = np.intersect1d(common, getattr(f, leaf).stamps_ns, assume_unique=True)
    if common.size < 2:
        raise BagFormatError(
            f'{path}: fewer than 2 samples are common to /leader/reference and every follower\'s '
            f'{leaf}; nothing to score'
        )
    t = np.array([ns_to_seconds(int(ns)) for ns in common])
    followers = []
    held_commands = []
    for f in data.followers:
        ps = f.joint_states if measured else f.plant_state
        idx = _select(ps.stamps_ns, common)
        command, held = _held(f.command.stamps_ns, f.command.effort, common)
        held_commands.append(held)
        # measured: the joints only (contract 3 and earlier put the sensors' extras after them) and the command
        width = nj if measured else ps.position.shape[1]
        cs = f.controller_state
        if cs.stamps_ns.size:
            diagnostics, _ = _held(cs.stamps_ns, cs.position, common)
        else:
            diagnostics = np.zeros((0, 0))
        pi_ = f.plant_internals
        pi_common = np.intersect1d(pi_.stamps_ns, common, assume_unique=True)
        internals = pi_.position[_select(pi_.stamps_ns, common)] if pi_common.size == common.size else np.zeros((0, 0))
        prefix = f'arm_{f.index + 1}/'
        followers.append(
            FollowerTrace(
                joint_names=tuple(n[len(prefix):] if n.startswith(prefix) else n for n in ps.names[:width]),
                position=ps.position[idx, :width],
                velocity=ps.velocity[idx, :width],
                command=command,
                applied_input=command if measured else ps.effort[idx],
                diagnostic_names=cs.names if diagnostics.size else (),
                diagnostics=diagnostics,
                internal_names=pi_.names if internals.size else (),
                internals=internals,
                measured_velocity=_measured_velocity(f.joint_states, common, width),
                leader_estimate=_leader_estimate(f.shared_state, common, width, prefix),
            )
        )
    reference = ref.positions[_select(ref.stamps_ns, common)]
    for i, f in enumerate(followers):
        if f.position.shape[1] != reference.shape[1]:
            raise BagFormatError(
                f'{path}: /arm_{i + 1}/{leaf} has {f.position.shape[1]} joints but '
                f'/leader/reference has {reference.shape[1]}'
            )
    metadata = dict(data.metadata)
    metadata['held_commands'] = json.dumps(held_commands)
    ref_acc = ref.accelerations[_select(ref.stamps_ns, common)] if ref.accelerations.shape[1] else np.zeros((0, 0))
    return RunTrace(t=t, reference=reference, followers=followers, metadata=metadata, source=str(path),
                    reference_acceleration=ref_acc, measured=measured)


def _on_run_steps(data: Any, path: str | Path) -> Any:
    """A bag of a run against an external plant with its ``joint_states`` on the run's steps.

    The hardware stamps its states with its own clock and sends them at its own rate; the recorder logs
    each at its arrival in the run's time. Step k's state is the newest one that had arrived by
    ``t_k`` (the first one for steps before it), its joints found by the names of the scenario's
    ``hardware.joints`` map and put in the contract's order and names.
    """
    from dataclasses import replace

    from ...bag.reader import JointStateSeries
    from ...engine.yamlio import load_yaml_text

    config = load_yaml_text(data.metadata.get('config_yaml', '')) or {}
    names_map = dict((config.get('hardware') or {}).get('joints') or {})
    common = data.reference.stamps_ns
    nj = data.reference.positions.shape[1]
    followers = []
    for f in data.followers:
        js = f.joint_states
        prefix = f'arm_{f.index + 1}/'
        joints = [n for n in f.shared_state.joint_names if n.startswith(prefix) and LEADER_ESTIMATE not in n][:nj]
        where = {n: k for k, n in enumerate(js.names)}
        missing = [j for j in joints if names_map.get(j, j) not in where]
        if js.stamps_ns.size == 0 or missing:
            what = 'has no messages' if js.stamps_ns.size == 0 else f'lacks the joint(s) {", ".join(missing)}'
            raise BagFormatError(f'{path}: {js.topic} {what}; nothing to score')
        cols = [where[names_map.get(j, j)] for j in joints]
        order = np.argsort(js.log_times_ns, kind='stable')
        logs = js.log_times_ns[order]
        rows = np.maximum(np.searchsorted(logs, common, side='right') - 1, 0)
        take = order[rows]
        states = JointStateSeries(js.topic, common.copy(), common.copy(), tuple(joints),
                                  js.position[take][:, cols], js.velocity[take][:, cols], np.zeros((common.size, 0)))
        followers.append(replace(f, joint_states=states))
    return replace(data, followers=tuple(followers))


def _leader_estimate(shared: Any, common: np.ndarray, nj: int, prefix: str) -> np.ndarray | None:
    """The follower's leader estimate (positions after its joints in ``shared_state``) at the
    ``common`` stamps, held from the newest older one where a message is missing; None if it has none."""
    names = tuple(shared.joint_names)
    marker = f'{prefix}{LEADER_ESTIMATE}/'
    if len(names) != 2 * nj or not all(n.startswith(marker) for n in names[nj:]) or not shared.stamps_ns.size:
        return None
    estimate, _ = _held(shared.stamps_ns, shared.positions[:, nj:], common)
    return estimate


def _measured_velocity(js: Any, common: np.ndarray, nj: int) -> np.ndarray:
    """The measured joint velocities at the common stamps (empty if a stamp has no joint_states)."""
    if np.intersect1d(js.stamps_ns, common, assume_unique=True).size != common.size:
        return np.zeros((0, 0))
    return js.velocity[_select(js.stamps_ns, common), :nj]
