"""Lane-generic arithmetic: one control law or plant, written once, run on one or many runs.

A *value* here is either a Python float (one run) or a numpy array whose last axis holds one
entry per run of a batch (a *lane*). A per-joint vector is then ``(n_joints,)`` for one run and
``(n_joints, B)`` for B lanes. Arithmetic operators already work on both; the helpers below
cover what does not (``math`` functions, ``min``/``max``, branches on a value). Each gives,
lane by lane, exactly the float result of the one-run path, so a lane of a batch equals the run
made on its own, bit for bit, on any CPU.

That rests on two rules. IEEE arithmetic (``+ - * /``, ``sqrt``, ``abs``, comparisons, ``min``,
``max``, ``copysign``) is correctly rounded, so numpy and Python floats agree on it everywhere.
Transcendental functions are not: numpy dispatches ``power``, ``tanh``, ``exp``, ... to SIMD
kernels chosen by the CPU (AVX2, AVX-512, NEON), which differ from the C library's ``math``
functions in the last bit for a share of inputs (numpy's tanh in about 30 % of inputs on AVX2,
its array power with exponent 0.6 in about 5 % on AVX-512). So every transcendental here is evaluated with the
``math`` function, element by element, for one run and for lanes alike (:func:`tanh`,
:func:`power`). Lane-generic code calls these helpers and never a numpy transcendental ufunc
or ``**`` on a value (``x ** 2`` is numpy's ``square`` for lanes but ``pow`` for a float).

Branches on structure (which neighbours sent data, whether a follower is pinned) stay plain
``if`` statements: every lane of a batch shares its structure.
"""
from __future__ import annotations

import itertools
import math
from typing import Any, Union

import numpy as np

from . import exact

__all__ = ['Value', 'any_true', 'clip', 'copysign', 'maximum', 'nan_to_zero', 'power', 'rows', 'sign', 'tanh', 'value', 'where']

Value = Union[float, np.ndarray]
"""A float (one run) or an array with one entry per lane on its last axis."""


def rows(vector: np.ndarray) -> list[Any]:
    """A per-joint vector as a list with one value per joint: floats for ``(n,)``, lane arrays for ``(n, B)``."""
    if vector.ndim == 1:
        return vector.tolist()
    return [vector[0]] if vector.shape[0] == 1 else list(vector)


def tanh(x: Value) -> Value:
    """``math.tanh``, element by element for lanes."""
    if isinstance(x, np.ndarray):
        return exact.elementwise(math.tanh, x)
    return math.tanh(x)


def power(x: Value, p: Value) -> Value:
    """``x ** p`` for ``x >= 0`` by the C library's ``pow`` (``math.pow``), element by element for
    lanes (``x``, ``p`` or both arrays). An overflow gives ``inf`` and ``0 ** -p`` gives ``inf``, as in C,
    where ``math.pow`` would raise; a negative ``x`` gives NaN."""
    if isinstance(p, np.ndarray):
        x, p = np.broadcast_arrays(x, p)
        xs, ps = x.ravel().tolist(), p.ravel().tolist()
    elif isinstance(x, np.ndarray):
        xs, ps = x.ravel().tolist(), itertools.repeat(float(p))
    else:
        try:
            return math.pow(x, p)
        except (OverflowError, ValueError):
            return _pow_outside(x, p)
    try:
        out = np.fromiter(map(math.pow, xs, ps), float, x.size)
    except (OverflowError, ValueError):
        ps = p.ravel().tolist() if isinstance(p, np.ndarray) else itertools.repeat(float(p))
        out = np.fromiter(map(power, xs, ps), float, x.size)
    return out.reshape(x.shape)


def _pow_outside(x: float, p: float) -> float:
    """What C's ``pow`` returns where ``math.pow`` raises, for ``x >= 0``: ``inf`` (overflow, ``0 ** -p``)."""
    return math.inf if x >= 0.0 else math.nan


def value(x: Any) -> Value:
    """``float(x)`` for a number, a copy for lanes (a gain that differs between the runs of a batch)."""
    return x.astype(float) if isinstance(x, np.ndarray) else float(x)


def copysign(x: Value, y: Value) -> Value:
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        return np.copysign(x, y)
    return math.copysign(x, y)


def clip(x: Value, low: Value, high: Value) -> Value:
    """``min(high, max(low, x))`` as Python computes it (``low`` unless ``x > low``, then ``high``
    unless below it), so a tie between ``+0.0`` and ``-0.0`` gives the same zero in both paths
    (numpy's ``maximum`` picks a zero by the CPU's instruction); NaN in ``x`` gives NaN."""
    if isinstance(x, np.ndarray) or isinstance(low, np.ndarray) or isinstance(high, np.ndarray):
        m = np.where(x > low, x, low)
        return np.where(x != x, x, np.where(m < high, m, high))
    if x != x:
        return x
    m = x if x > low else low
    return m if m < high else high


def maximum(values: list[Value]) -> Value:
    """The largest of ``values`` lane by lane, the first of equal ones (as Python's ``max``); NaN if any is NaN."""
    if any(isinstance(v, np.ndarray) for v in values):
        out, nan = values[0], values[0] != values[0]
        for v in values[1:]:
            out = np.where(v > out, v, out)
            nan = nan | (v != v)
        return np.where(nan, math.nan, out)
    if any(v != v for v in values):
        return math.nan
    return max(values)


def where(condition: Any, a: Value, b: Value) -> Value:
    """``a`` where ``condition`` holds, else ``b`` (both are evaluated)."""
    if isinstance(condition, np.ndarray):
        return np.where(condition, a, b)
    return a if condition else b


def sign(x: Value) -> Value:
    """``sign(x)`` with ``sign(0) = 0`` and ``sign(NaN) = NaN``."""
    if isinstance(x, np.ndarray):
        return np.sign(x)
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else math.nan))


def nan_to_zero(x: Value) -> Value:
    if isinstance(x, np.ndarray):
        return np.where(x != x, 0.0, x)
    return 0.0 if x != x else x


def any_true(condition: Any) -> bool:
    """True if ``condition`` holds in at least one lane."""
    return bool(condition.any()) if isinstance(condition, np.ndarray) else bool(condition)
