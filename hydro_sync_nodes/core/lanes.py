"""Lane-generic arithmetic: one control law or plant, written once, run on one or many runs.

A *value* here is either a Python float (one run) or a numpy array whose last axis holds one
entry per run of a batch (a *lane*). A per-joint vector is then ``(n_joints,)`` for one run and
``(n_joints, B)`` for B lanes. Arithmetic operators already work on both; the helpers below
cover what does not (``math`` functions, ``min``/``max``, branches on a value). Each gives,
lane by lane, exactly the float result of the one-run path, so a lane of a batch equals the run
made on its own, bit for bit (``tanh`` is evaluated per element with ``math.tanh`` for that
reason: numpy's vectorized ``tanh`` differs in the last bit for about a quarter of inputs; see
:func:`power` for the other such case).

Branches on structure (which neighbours sent data, whether a follower is pinned) stay plain
``if`` statements: every lane of a batch shares its structure.
"""
from __future__ import annotations

import math
from typing import Any, Union

import numpy as np

__all__ = ['Value', 'any_true', 'clip', 'copysign', 'maximum', 'nan_to_zero', 'power', 'rows', 'sign', 'tanh', 'value', 'where']

Value = Union[float, np.ndarray]
"""A float (one run) or an array with one entry per lane on its last axis."""


def rows(vector: np.ndarray) -> list[Any]:
    """A per-joint vector as a list with one value per joint: floats for ``(n,)``, lane arrays for ``(n, B)``."""
    if vector.ndim == 1:
        return vector.tolist()
    return [vector[0]] if vector.shape[0] == 1 else list(vector)


def tanh(x: Value) -> Value:
    if isinstance(x, np.ndarray):
        return np.fromiter(map(math.tanh, x.ravel().tolist()), float, x.size).reshape(x.shape)
    return math.tanh(x)


def power(x: Value, p: float) -> Value:
    """``x ** p``; for lanes with an array exponent, since numpy computes ``x ** 0.5`` and ``x ** 2``
    with ``sqrt`` and ``square``, whose results differ in the last bit from ``pow``."""
    if isinstance(p, np.ndarray):  # an array exponent never takes numpy's shortcuts
        return np.power(x, p)
    if isinstance(x, np.ndarray) and p in _FAST_POWERS:
        return np.power(x, np.full(x.shape, p))
    return x ** p


_FAST_POWERS = (0.5, 2.0, -1.0, 0.0, 1.0)
"""Exponents numpy replaces by another function when the exponent is a Python number."""


def value(x: Any) -> Value:
    """``float(x)`` for a number, a copy for lanes (a gain that differs between the runs of a batch)."""
    return x.astype(float) if isinstance(x, np.ndarray) else float(x)


def copysign(x: Value, y: Value) -> Value:
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        return np.copysign(x, y)
    return math.copysign(x, y)


def clip(x: Value, low: Value, high: Value) -> Value:
    """``min(high, max(low, x))``."""
    if isinstance(x, np.ndarray) or isinstance(low, np.ndarray) or isinstance(high, np.ndarray):
        return np.minimum(high, np.maximum(low, x))
    return min(high, max(low, x))


def maximum(values: list[Value]) -> Value:
    """The largest of ``values``, lane by lane."""
    if any(isinstance(v, np.ndarray) for v in values):
        return np.maximum.reduce(np.broadcast_arrays(*values))
    return max(values)


def where(condition: Any, a: Value, b: Value) -> Value:
    """``a`` where ``condition`` holds, else ``b`` (both are evaluated)."""
    if isinstance(condition, np.ndarray):
        return np.where(condition, a, b)
    return a if condition else b


def sign(x: Value) -> Value:
    """``sign(x)`` with ``sign(0) = 0``."""
    if isinstance(x, np.ndarray):
        return np.sign(x)
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def nan_to_zero(x: Value) -> Value:
    if isinstance(x, np.ndarray):
        return np.where(x != x, 0.0, x)
    return 0.0 if x != x else x


def any_true(condition: Any) -> bool:
    """True if ``condition`` holds in at least one lane."""
    return bool(condition.any()) if isinstance(condition, np.ndarray) else bool(condition)
