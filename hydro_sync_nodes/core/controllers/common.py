"""Building blocks shared by the follower control laws: consensus errors and smooth switches."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import ConfigError
from ..types import ControlInput, LocalGraph

__all__ = [
    'ERROR_MODES',
    'MIN_DT',
    'SWITCHES',
    'ConsensusErrors',
    'check_dt',
    'consensus_errors',
    'local_errors',
    'make_switch',
    'sat',
    'sig',
    'sig_f',
]

ACCEL_SOURCES = ('leader', 'shared')


@dataclass(frozen=True)
class ConsensusErrors:
    """Local neighbourhood errors of one follower at one step (spec 1.2), each (n_joints,).

    Attributes:
        e_p: ``sum_j a_ij (x_i - x_j) + b_i (x_i - x_0)`` over the neighbours whose data is present.
        e_v: the same with velocities.
        accel_feedforward: ``sum_j a_ij a_hat_j + b_i a_0`` (the equivalent-control acceleration term).
        degree: effective ``d_i`` (weights of present neighbours plus ``b_i`` if leader data is present).
        tracking_p, tracking_v: ``x_i - x_0`` and ``v_i - v_0`` if leader data is present, else NaN.
    """

    e_p: np.ndarray
    e_v: np.ndarray
    accel_feedforward: np.ndarray
    degree: float
    tracking_p: np.ndarray
    tracking_v: np.ndarray


def consensus_errors(inp: ControlInput, local: LocalGraph, accel_source: str = 'leader') -> ConsensusErrors:
    """Compute the consensus errors from what the follower received.

    Missing neighbours (``None``: no data yet, or a lost link) are left out, and their weight is
    removed from the effective degree. ``accel_source`` selects the neighbour acceleration estimate
    ``a_hat_j``: ``'leader'`` uses ``a_0`` when this follower has leader data (spec default) and the
    neighbour's shared commanded acceleration otherwise; ``'shared'`` always uses the shared value.
    A NaN shared acceleration counts as 0.
    """
    x, v = inp.own.position, inp.own.velocity
    e_p = np.zeros_like(x)
    e_v = np.zeros_like(v)
    acc = np.zeros_like(x)
    degree = 0.0
    leader = inp.leader if local.pinning > 0.0 else None
    for j, a_ij in local.neighbour_weights.items():
        nb = inp.neighbours.get(j)
        if nb is None:
            continue
        e_p += a_ij * (x - nb.position)
        e_v += a_ij * (v - nb.velocity)
        if accel_source == 'leader' and leader is not None:
            acc += a_ij * leader.acceleration
        else:
            acc += a_ij * np.nan_to_num(nb.acceleration, nan=0.0)
        degree += a_ij
    if leader is not None:
        b = local.pinning
        tp = x - leader.position
        tv = v - leader.velocity
        e_p += b * tp
        e_v += b * tv
        acc += b * leader.acceleration
        degree += b
    else:
        tp = np.full_like(x, np.nan)
        tv = np.full_like(v, np.nan)
    return ConsensusErrors(e_p, e_v, acc, degree, tp, tv)


def sat(s: np.ndarray) -> np.ndarray:
    """Unit saturation ``clip(s, -1, 1)``."""
    return np.clip(s, -1.0, 1.0)


def sig(s: np.ndarray, p: float) -> np.ndarray:
    """``|s|^p sign(s)``."""
    return np.abs(s) ** p * np.sign(s)


# --------------------------------------------------------------------------- float-level helpers
# The scalar laws run tens of thousands of steps per run, so the helpers below work on Python
# floats and lists (one element per joint) instead of tiny numpy arrays.

MIN_DT = 1e-7
"""Smallest control period a controller accepts [s]; a smaller (or zero, negative, NaN) ``dt`` is rejected."""

SWITCHES = ('tanh', 'sat', 'sign')
"""Smooth or discontinuous replacements of ``sign(s)``: ``tanh(s/phi)``, ``sat(s/phi)``, ``sign(s)``."""

ERROR_MODES = ('tracking', 'consensus')
"""Error definitions a baseline may use: original tracking errors (spec 4) or consensus errors (spec 1.2)."""


def check_dt(dt: float) -> float:
    """Return ``dt`` as a float if it is a usable control period, else raise ConfigError."""
    dt = float(dt)
    if not (dt >= MIN_DT and math.isfinite(dt)):
        raise ConfigError(f'dt must be a finite control period of at least {MIN_DT} s, got {dt}')
    return dt


def make_switch(kind: str, phi: float) -> Callable[[float], float]:
    """Scalar switching function ``s -> tanh(s/phi) | sat(s/phi) | sign(s)`` (``sign(0) = 0``)."""
    if kind == 'tanh':
        return lambda s: math.tanh(s / phi)
    if kind == 'sat':
        return lambda s: min(1.0, max(-1.0, s / phi))
    if kind == 'sign':
        return lambda s: 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    raise ConfigError(f'switch must be one of {SWITCHES}, got {kind!r}')


def sig_f(s: float, p: float) -> float:
    """Scalar ``|s|^p sign(s)`` (0 at ``s = 0`` for every ``p > 0``)."""
    return math.copysign(abs(s) ** p, s) if s != 0.0 else 0.0


def local_errors(
    inp: ControlInput, local: LocalGraph, mode: str, accel_source: str = 'leader'
) -> tuple[list[float], list[float], list[float], float]:
    """Per-joint errors as float lists: ``(e_p, e_v, accel_feedforward, degree)``.

    ``mode='tracking'``: ``e_p = x_i - x_0``, ``e_v = v_i - v_0``, feedforward ``a_0`` and
    ``degree = 1`` when leader data is present; ``degree = 0`` (and zero lists) otherwise.
    ``mode='consensus'``: exactly the quantities of :func:`consensus_errors` (same missing-neighbour
    and ``accel_source`` rules), unnormalized; ``degree = 0`` means no information at all.
    """
    x = inp.own.position.tolist()
    v = inp.own.velocity.tolist()
    n = len(x)
    leader = inp.leader
    if mode == 'tracking':
        if leader is None:
            return [0.0] * n, [0.0] * n, [0.0] * n, 0.0
        x0 = leader.position.tolist()
        v0 = leader.velocity.tolist()
        return (
            [x[k] - x0[k] for k in range(n)],
            [v[k] - v0[k] for k in range(n)],
            leader.acceleration.tolist(),
            1.0,
        )
    if local.pinning <= 0.0:
        leader = None
    e_p = [0.0] * n
    e_v = [0.0] * n
    acc = [0.0] * n
    degree = 0.0
    a0 = leader.acceleration.tolist() if leader is not None else None
    for j, a_ij in local.neighbour_weights.items():
        nb = inp.neighbours.get(j)
        if nb is None:
            continue
        a_ij = float(a_ij)
        xj = nb.position.tolist()
        vj = nb.velocity.tolist()
        if accel_source == 'leader' and a0 is not None:
            aj = a0
        else:
            aj = [0.0 if a != a else a for a in nb.acceleration.tolist()]  # NaN counts as 0
        for k in range(n):
            e_p[k] += a_ij * (x[k] - xj[k])
            e_v[k] += a_ij * (v[k] - vj[k])
            acc[k] += a_ij * aj[k]
        degree += a_ij
    if leader is not None:
        b = float(local.pinning)
        x0 = leader.position.tolist()
        v0 = leader.velocity.tolist()
        for k in range(n):
            e_p[k] += b * (x[k] - x0[k])
            e_v[k] += b * (v[k] - v0[k])
            acc[k] += b * a0[k]
        degree += b
    return e_p, e_v, acc, degree
