"""Follower communication graph with leader pinning (spec 1.1).

``adjacency[i, j] = a_ij > 0`` means follower ``i`` receives data from follower ``j``.
``pinning[i] = b_i > 0`` means follower ``i`` receives the leader reference.
Indices are 0-based here and 1-based in messages and topic names.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .errors import TopologyError
from .types import LocalGraph

__all__ = ['PRESETS', 'Topology', 'preset']

MAX_FOLLOWERS = 1000


@dataclass(frozen=True, eq=False)
class Topology:
    """Weighted follower graph plus pinning weights.

    Attributes:
        adjacency: (N, N) non-negative weights with zero diagonal.
        pinning: (N,) non-negative leader weights.
    """

    adjacency: np.ndarray
    pinning: np.ndarray

    def __post_init__(self) -> None:
        a = np.array(self.adjacency, dtype=float)
        b = np.array(self.pinning, dtype=float).reshape(-1)
        object.__setattr__(self, 'adjacency', a)
        object.__setattr__(self, 'pinning', b)
        a.setflags(write=False)
        b.setflags(write=False)
        self.validate()

    @property
    def n(self) -> int:
        """Number of followers ``N``."""
        return int(self.pinning.shape[0])

    @property
    def laplacian(self) -> np.ndarray:
        """``L = D - A`` with ``D = diag(row sums of A)``, (N, N)."""
        return np.diag(self.adjacency.sum(axis=1)) - self.adjacency

    @property
    def in_degree(self) -> np.ndarray:
        """``d_i = sum_j a_ij + b_i``, (N,)."""
        return self.adjacency.sum(axis=1) + self.pinning

    @property
    def pinned_laplacian(self) -> np.ndarray:
        """``L + B``, (N, N); nonsingular for every valid topology."""
        return self.laplacian + np.diag(self.pinning)

    def neighbours(self, i: int) -> tuple[int, ...]:
        """Followers ``j`` that follower ``i`` receives from (``a_ij > 0``), ascending."""
        return tuple(int(j) for j in np.flatnonzero(self.adjacency[i] > 0.0))

    def local(self, i: int) -> LocalGraph:
        """The part of the graph follower ``i`` may know."""
        return LocalGraph(
            index=i,
            neighbour_weights={j: float(self.adjacency[i, j]) for j in self.neighbours(i)},
            pinning=float(self.pinning[i]),
        )

    def unreachable(self) -> list[int]:
        """0-based followers with no directed path from any pinned follower (information flow j -> i)."""
        reached = set(int(i) for i in np.flatnonzero(self.pinning > 0.0))
        queue = deque(reached)
        while queue:
            j = queue.popleft()
            for i in np.flatnonzero(self.adjacency[:, j] > 0.0):
                if int(i) not in reached:
                    reached.add(int(i))
                    queue.append(int(i))
        return [i for i in range(self.n) if i not in reached]

    def validate(self) -> None:
        """Raise :class:`TopologyError` unless the graph is well formed and ``L + B`` is nonsingular."""
        a, b = self.adjacency, self.pinning
        n = b.shape[0]
        if n < 1:
            raise TopologyError('topology needs at least one follower')
        if n > MAX_FOLLOWERS:
            raise TopologyError(f'topology has {n} followers; at most {MAX_FOLLOWERS} are supported')
        if a.shape != (n, n):
            raise TopologyError(f'adjacency must be {n}x{n} to match {n} pinning weights, got shape {a.shape}')
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise TopologyError('adjacency and pinning weights must be finite numbers')
        if np.any(a < 0.0) or np.any(b < 0.0):
            raise TopologyError('adjacency and pinning weights must be non-negative')
        if np.any(np.diag(a) != 0.0):
            bad = [i + 1 for i in np.flatnonzero(np.diag(a) != 0.0)]
            raise TopologyError(f'adjacency diagonal must be zero (self-loops at followers {bad})')
        if not np.any(b > 0.0):
            raise TopologyError('no follower is pinned to the leader (all pinning weights are zero)')
        lost = self.unreachable()
        if lost:
            names = ', '.join(str(i + 1) for i in lost)
            raise TopologyError(
                f'followers {names} cannot be reached from any pinned follower, so L+B is singular'
            )
        if np.linalg.cond(self.pinned_laplacian) > 1e12:
            raise TopologyError('L+B is numerically singular')

    def to_dict(self) -> dict[str, list]:
        """Plain lists, for YAML dumps and bag metadata."""
        return {'adjacency': self.adjacency.tolist(), 'pinning': self.pinning.tolist()}


def _all_to_all(n: int) -> np.ndarray:
    return np.ones((n, n)) - np.eye(n)


def _chain(n: int) -> np.ndarray:
    a = np.zeros((n, n))
    for i in range(n - 1):
        a[i, i + 1] = a[i + 1, i] = 1.0
    return a


def _ring(n: int) -> np.ndarray:
    a = _chain(n)
    if n > 2:
        a[0, n - 1] = a[n - 1, 0] = 1.0
    return a


def _star(n: int) -> np.ndarray:
    a = np.zeros((n, n))
    a[0, 1:] = a[1:, 0] = 1.0
    return a


PRESETS = {'all_to_all': _all_to_all, 'chain': _chain, 'ring': _ring, 'star': _star}


def preset(name: str, n: int, pinned: str | list[int] = 'all', weight: float = 1.0) -> Topology:
    """Build a preset topology.

    Args:
        name: ``'all_to_all'``, ``'chain'``, ``'ring'`` or ``'star'`` (undirected, unit weights times ``weight``).
        n: number of followers, >= 1.
        pinned: ``'all'``, ``'first'``, ``'hub'`` (the follower with the most neighbours, the first of
            equals: a star's centre, a chain's middle) or a list of 1-based follower numbers that
            receive the leader.
        weight: edge weight.
    """
    if name not in PRESETS:
        raise TopologyError(f'unknown topology preset {name!r}; expected one of {sorted(PRESETS)}')
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise TopologyError(f'topology size must be an integer >= 1, got {n!r}')
    if n > MAX_FOLLOWERS:
        raise TopologyError(f'topology has {n} followers; at most {MAX_FOLLOWERS} are supported')
    adjacency = PRESETS[name](n) * weight
    b = np.zeros(n)
    if pinned == 'all':
        b[:] = 1.0
    elif pinned == 'first':
        b[0] = 1.0
    elif pinned == 'hub':
        b[int(np.argmax((adjacency > 0.0).sum(axis=1)))] = 1.0
    else:
        for k in pinned:
            if not isinstance(k, int) or not 1 <= k <= n:
                raise TopologyError(f'pinned follower {k!r} is not in 1..{n}')
            b[k - 1] = 1.0
    return Topology(adjacency, b)
