"""Numerics whose every bit is fixed by IEEE arithmetic and the C library's ``math`` functions.

Results that the project compares bit for bit (a batch lane against its run alone, a
distributed run against the offline engine) must not depend on which machine computes them.
Two parts of numpy do: its transcendental ufuncs (``np.tanh``, ``np.sin``, ``np.power``, ...)
run SIMD kernels chosen by the CPU (AVX2, AVX-512, NEON) that differ in the last bit from each
other and from ``math``; and ``@``, ``np.dot`` and ``np.linalg`` run BLAS/LAPACK kernels chosen
by the CPU (OpenBLAS picks one per microarchitecture) whose order of operations, and use of
fused multiply-add, differ. The functions here give the same bits wherever they run with the
same C library: element-wise functions call ``math`` per element, products and solves run a
fixed order of IEEE operations on Python floats. They suit the small vectors and matrices of
one arm (2 or 3 joints), where they cost about what a numpy call does.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

__all__ = ['cos', 'dot', 'elementwise', 'matvec', 'sin', 'solve', 'tanh', 'total']


def elementwise(fn: Callable[[float], float], x: Any) -> np.ndarray:
    """``fn`` (a ``math`` function) applied to each element of ``x``, same shape."""
    x = np.asarray(x, dtype=float)
    return np.fromiter(map(fn, x.ravel().tolist()), float, x.size).reshape(x.shape)


def sin(x: Any) -> np.ndarray:
    return elementwise(math.sin, x)


def cos(x: Any) -> np.ndarray:
    return elementwise(math.cos, x)


def tanh(x: Any) -> np.ndarray:
    return elementwise(math.tanh, x)


def total(values: Iterable[float]) -> float:
    """Left-to-right sum from 0.0 (Python 3.12's ``sum`` of floats compensates; this does not)."""
    out = 0.0
    for v in values:
        out += v
    return out


def dot(a: Any, b: Any) -> float:
    """``sum_k a_k b_k``, left to right."""
    out = 0.0
    for x, y in zip(np.asarray(a, dtype=float).tolist(), np.asarray(b, dtype=float).tolist()):
        out += x * y
    return out


def matvec(m: Any, v: Any) -> np.ndarray:
    """``m @ v`` for a matrix (n, k) and a vector (k,), each row summed left to right."""
    vv = np.asarray(v, dtype=float).tolist()
    out = []
    for row in np.asarray(m, dtype=float).tolist():
        s = 0.0
        for x, y in zip(row, vv):
            s += x * y
        out.append(s)
    return np.array(out)


def solve(m: Any, b: Any) -> np.ndarray:
    """``x`` with ``m x = b`` for a square ``m`` (Gaussian elimination with partial pivoting).

    Raises ``numpy.linalg.LinAlgError`` for a singular ``m``, as ``np.linalg.solve`` does.
    """
    a = np.asarray(m, dtype=float).tolist()
    x = np.asarray(b, dtype=float).tolist()
    n = len(x)
    if len(a) != n or any(len(row) != n for row in a):
        raise ValueError(f'solve needs a square matrix matching b ({n},), got {np.shape(m)}')
    for c in range(n):
        pivot = c
        for r in range(c + 1, n):
            if abs(a[r][c]) > abs(a[pivot][c]):
                pivot = r
        if a[pivot][c] == 0.0:
            raise np.linalg.LinAlgError('Singular matrix')
        if pivot != c:
            a[c], a[pivot] = a[pivot], a[c]
            x[c], x[pivot] = x[pivot], x[c]
        row_c, d = a[c], a[c][c]
        for r in range(c + 1, n):
            row = a[r]
            f = row[c] / d
            if f != 0.0:
                for k in range(c + 1, n):
                    row[k] -= f * row_c[k]
                x[r] -= f * x[c]
    for c in range(n - 1, -1, -1):
        s = x[c]
        row = a[c]
        for k in range(c + 1, n):
            s -= row[k] * x[k]
        x[c] = s / row[c]
    return np.array(x)
