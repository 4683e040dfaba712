"""Metrics over several followers: pairwise synchronization, tracking and consensus errors."""
from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..errors import ConfigError
from ..graph import Topology
from .base import SyncScore, _as_float_array


# --------------------------------------------------------------------------------------------
# Multi-follower metrics
# --------------------------------------------------------------------------------------------


def _check_positions(positions: Any) -> np.ndarray:
    x = _as_float_array('positions', positions)
    if x.ndim not in (2, 3):
        raise ConfigError(f'positions must have shape (N, K) or (N, K, n), got shape {x.shape}')
    return x


def _apply_offsets(x: np.ndarray, offsets: Any) -> np.ndarray:
    if offsets is None:
        return x
    d = _as_float_array('offsets', offsets)
    expected = (x.shape[0],) if x.ndim == 2 else (x.shape[0], x.shape[2])
    if d.shape != expected:
        raise ConfigError(f'offsets must have shape {expected} to match positions, got shape {d.shape}')
    return x - (d[:, None] if x.ndim == 2 else d[:, None, :])


def sync_error(positions: Any, offsets: Any = None) -> SyncScore:
    """Pairwise synchronization error between followers.

    Args:
        positions: (N, K) scalar or (N, K, n) vector follower states, rows are followers,
            N >= 2. Vector states use the Euclidean norm of each pairwise difference.
        offsets: desired offsets ``Delta_i``, (N,) or (N, n); subtracted before comparing.

    Returns:
        A :class:`SyncScore`. Cost O(N^2 K) time and O(N K) memory.
    """
    x = _apply_offsets(_check_positions(positions), offsets)
    n = x.shape[0]
    if n < 2:
        raise ConfigError(f'positions must hold at least 2 followers (rows) to measure synchronization, got {n}')
    k = x.shape[1]
    pair_max = np.zeros((n, n))
    pair_sq = np.zeros((n, n))
    spread = np.zeros(k)
    for i in range(n - 1):
        diff = x[i + 1 :] - x[i]  # (N-i-1, K[, n])
        dist = np.abs(diff) if x.ndim == 2 else np.sqrt(np.einsum('pkj,pkj->pk', diff, diff))
        pair_max[i, i + 1 :] = dist.max(axis=1)
        pair_sq[i, i + 1 :] = np.mean(dist * dist, axis=1)
        np.maximum(spread, dist.max(axis=0), out=spread)
    pair_max = pair_max + pair_max.T
    pair_sq = pair_sq + pair_sq.T
    iu = np.triu_indices(n, 1)
    for arr in (pair_max, pair_sq, spread):
        arr.setflags(write=False)
    pair_rms = np.sqrt(pair_sq)
    pair_rms.setflags(write=False)
    return SyncScore(
        max_error=float(pair_max[iu].max()),
        rms_error=float(np.sqrt(np.mean(pair_sq[iu]))),
        pairwise_max=pair_max,
        pairwise_rms=pair_rms,
        spread=spread,
    )


def _check_leader(leader: Any, x: np.ndarray) -> np.ndarray:
    x0 = _as_float_array('leader', leader)
    expected = x.shape[1:]
    if x0.shape != expected:
        raise ConfigError(f'leader must have shape {expected} to match positions {x.shape}, got shape {x0.shape}')
    return x0


def tracking_error(positions: Any, leader: Any, offsets: Any = None) -> np.ndarray:
    """Original tracking errors ``delta_i = x_i - x_0 - Delta_i`` of all followers.

    Args:
        positions: (N, K) or (N, K, n) follower states.
        leader: (K,) or (K, n) leader state.
        offsets: (N,) or (N, n) desired offsets, default 0.

    Returns:
        ``delta`` with the shape of ``positions``; row ``i`` is the ``e`` of follower ``i``.
    """
    x = _check_positions(positions)
    x0 = _check_leader(leader, x)
    return _apply_offsets(x, offsets) - x0[None]


def consensus_error(positions: Any, leader: Any, adjacency: Any, pinning: Any, offsets: Any = None) -> np.ndarray:
    """Local neighbourhood (consensus) errors ``eps = ((L + B) kron I_n) delta`` (spec 1.2).

    Args:
        positions: (N, K) or (N, K, n) follower states.
        leader: (K,) or (K, n) leader state.
        adjacency: (N, N) weights ``a_ij`` (follower ``i`` receives from ``j``).
        pinning: (N,) leader weights ``b_i``.
        offsets: (N,) or (N, n) desired offsets, default 0.

    Returns:
        ``eps`` with the shape of ``positions``:
        ``eps_i = sum_j a_ij (delta_i - delta_j) + b_i delta_i``.

    Raises:
        TopologyError: (a ConfigError) if the graph is malformed (see :class:`Topology`).
    """
    delta = tracking_error(positions, leader, offsets)
    topology = Topology(_as_float_array('adjacency', adjacency), _as_float_array('pinning', pinning))
    if topology.n != delta.shape[0]:
        raise ConfigError(f'topology has {topology.n} followers but positions has {delta.shape[0]} rows')
    return np.tensordot(topology.pinned_laplacian, delta, axes=(1, 0))


class SyncPair(NamedTuple):
    """Synchronization error of one follower pair (0-based rows ``i < j`` of the positions)."""

    i: int
    j: int
    max_error: float
    rms_error: float


def sync_pairs(score: SyncScore) -> tuple[SyncPair, ...]:
    """Every pair ``i < j`` of a :class:`SyncScore` with its max and RMS error, in row order."""
    n = score.pairwise_max.shape[0]
    return tuple(
        SyncPair(i, j, float(score.pairwise_max[i, j]), float(score.pairwise_rms[i, j]))
        for i in range(n - 1) for j in range(i + 1, n)
    )


