"""Building blocks shared by the follower control laws: consensus errors and smooth switches."""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from .. import lanes
from ..errors import ConfigError
from ..types import ControlInput, LocalGraph

__all__ = [
    'ERROR_MODES',
    'MIN_DT',
    'SWITCHES',
    'check_dt',
    'lane_params',
    'local_errors',
    'make_switch',
    'per_lane',
    'sig_f',
    'stack_params',
]

ACCEL_SOURCES = ('leader', 'estimate')
"""Where the consensus laws take the neighbours' accelerations from (see :func:`local_errors`)."""


# --------------------------------------------------------------------------- float-level helpers
# The scalar laws run tens of thousands of steps per run, so the helpers below work on Python
# floats and lists (one element per joint) instead of tiny numpy arrays. Each value may also be
# a lane array (one entry per run of a batch, :mod:`hydro_sync_nodes.core.lanes`).

MIN_DT = 1e-7
"""Smallest control period a controller accepts [s]; a smaller (or zero, negative, NaN) ``dt`` is rejected."""

SWITCHES = ('tanh', 'sat', 'sign')
"""Smooth or discontinuous replacements of ``sign(s)``: ``tanh(s/phi)``, ``sat(s/phi)``, ``sign(s)``."""

ERROR_MODES = ('auto', 'tracking', 'consensus')
"""Error definitions a baseline may use: original tracking errors (spec 4), consensus errors (spec 1.2), or
``auto``: tracking errors where the follower is pinned (as the paper's baselines, all pinned), consensus
errors with the local neighbour estimates where it is not (so a baseline runs on any connected graph)."""


def stack_params(params: list[Any]) -> Any:
    """One Params object for the lanes of a batch: a number that differs between ``params`` becomes
    an array with one entry per lane, everything else stays as it is (it must then be equal).

    Each entry must be validated already; the result is not validated again.
    """
    first = params[0]
    changes = {}
    for f in dataclasses.fields(first):
        values = [getattr(p, f.name) for p in params]
        if all(v == values[0] for v in values):
            continue
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
            raise ConfigError(f'parameter {f.name!r} differs between the runs of a batch but is not a number')
        changes[f.name] = np.array(values, dtype=float)
    return dataclasses.replace(first, **changes) if changes else first


def lane_params(params: Any, lane: int) -> Any:
    """The Params of one lane of :func:`stack_params`' result."""
    changes = {f.name: float(getattr(params, f.name)[lane]) for f in dataclasses.fields(params)
               if isinstance(getattr(params, f.name), np.ndarray)}
    return dataclasses.replace(params, **changes) if changes else params


def per_lane(params: Any, fn: Callable[[Any], float]) -> lanes.Value:
    """``fn(params)``, lane by lane if ``params`` holds lanes (:func:`stack_params`)."""
    widths = {getattr(params, f.name).shape[0] for f in dataclasses.fields(params)
              if isinstance(getattr(params, f.name), np.ndarray)}
    if not widths:
        return fn(params)
    return np.array([fn(lane_params(params, b)) for b in range(widths.pop())])


def check_dt(dt: float) -> float:
    """Return ``dt`` as a float if it is a usable control period, else raise ConfigError."""
    dt = float(dt)
    if not (dt >= MIN_DT and math.isfinite(dt)):
        raise ConfigError(f'dt must be a finite control period of at least {MIN_DT} s, got {dt}')
    return dt


def make_switch(kind: str, phi: float) -> Callable[[lanes.Value], lanes.Value]:
    """Switching function ``s -> tanh(s/phi) | sat(s/phi) | sign(s)`` (``sign(0) = 0``) of a float or lanes."""
    if kind == 'tanh':
        return lambda s: lanes.tanh(s / phi)
    if kind == 'sat':
        return lambda s: lanes.clip(s / phi, -1.0, 1.0)
    if kind == 'sign':
        return lanes.sign
    raise ConfigError(f'switch must be one of {SWITCHES}, got {kind!r}')


def sig_f(s: lanes.Value, p: float) -> lanes.Value:
    """``|s|^p sign(s)`` of a float or lanes (0 at ``s = 0`` for every ``p > 0``)."""
    return lanes.where(s != 0.0, lanes.copysign(lanes.power(abs(s), p), s), 0.0)


def local_errors(
    inp: ControlInput, local: LocalGraph, mode: str, accel_source: str = 'leader'
) -> tuple[list[float], list[float], list[float], float]:
    """Per-joint errors as float lists: ``(e_p, e_v, accel_feedforward, degree)``.

    ``mode='tracking'``: ``e_p = x_i - x_0``, ``e_v = v_i - v_0``, feedforward ``a_0`` and
    ``degree = 1`` when leader data is present; ``degree = 0`` (and zero lists) otherwise.
    ``mode='consensus'``: spec 1.2's ``e_p = sum_j a_ij (x_i - x_j) + b_i (x_i - x_0)``, the same
    with velocities, the feedforward ``sum_j a_ij a_hat_j + b_i a_0`` and the effective degree
    (weights of present neighbours plus ``b_i`` with leader data), unnormalized. Missing neighbours
    (``None``) are left out; ``accel_source='leader'`` uses ``a_0`` as ``a_hat_j`` when leader data is
    present, else (and with ``'estimate'``) the follower's own estimate of the neighbour's acceleration
    (``nb.acceleration``, :mod:`hydro_sync_nodes.core.neighbours`), NaN counting as 0;
    ``degree = 0`` means no information at all. With formation offsets (``local.offset``,
    ``local.neighbour_offsets``) every position ``x`` above is ``x - Delta`` of its follower.
    """
    x = lanes.rows(inp.own.position)
    v = lanes.rows(inp.own.velocity)
    n = len(x)
    if local.offset:  # formation offsets: the errors are those of x - Delta
        x = [x[k] - local.offset[k] for k in range(n)]
    leader = inp.leader
    if mode == 'tracking':
        if leader is None:
            return [0.0] * n, [0.0] * n, [0.0] * n, 0.0
        x0 = lanes.rows(leader.position)
        v0 = lanes.rows(leader.velocity)
        return (
            [x[k] - x0[k] for k in range(n)],
            [v[k] - v0[k] for k in range(n)],
            lanes.rows(leader.acceleration),
            1.0,
        )
    if local.pinning <= 0.0:
        leader = None
    e_p = [0.0] * n
    e_v = [0.0] * n
    acc = [0.0] * n
    degree = 0.0
    a0 = lanes.rows(leader.acceleration) if leader is not None else None
    for j, a_ij in local.neighbour_weights.items():
        nb = inp.neighbours.get(j)
        if nb is None:
            continue
        a_ij = float(a_ij)
        xj = lanes.rows(nb.position)
        off_j = local.neighbour_offsets.get(j)
        if off_j:
            xj = [xj[k] - off_j[k] for k in range(n)]
        vj = lanes.rows(nb.velocity)
        if accel_source == 'leader' and a0 is not None:
            aj = a0
        else:
            aj = [lanes.nan_to_zero(a) for a in lanes.rows(nb.acceleration)]  # NaN counts as 0
        for k in range(n):
            e_p[k] += a_ij * (x[k] - xj[k])
            e_v[k] += a_ij * (v[k] - vj[k])
            acc[k] += a_ij * aj[k]
        degree += a_ij
    if leader is not None:
        b = float(local.pinning)
        x0 = lanes.rows(leader.position)
        v0 = lanes.rows(leader.velocity)
        for k in range(n):
            e_p[k] += b * (x[k] - x0[k])
            e_v[k] += b * (v[k] - v0[k])
            acc[k] += b * a0[k]
        degree += b
    return e_p, e_v, acc, degree
