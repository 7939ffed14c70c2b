"""Spatial algebra shared by the model: the cross-product matrix, overflow-safe norms.

Pure NumPy, no dependency inside pingrasp (the model layer's lowest module).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def skew(v: Array) -> Array:
    """Cross-product matrix ``[v]×`` of a 3-vector, shape (3, 3)."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def safe_norm(v: ArrayLike) -> float:
    """Euclidean norm of a finite vector without overflow or underflow.

    ``np.linalg.norm([1e155, 0, 0])`` squares the components and overflows to inf (and
    ``v / inf`` is a zero vector); here the vector is first scaled by its largest
    magnitude. The result is inf only when the norm itself exceeds the largest double.

    Args:
        v: a finite vector, any shape (flattened).

    Returns:
        ``|v|`` (0 for a zero vector).
    """
    a = np.asarray(v, dtype=float).ravel()
    if a.size == 0:
        return 0.0
    m = float(np.max(np.abs(a)))
    if m == 0.0 or not np.isfinite(m):
        return m
    with np.errstate(over="ignore"):
        return float(m * np.linalg.norm(a / m))


def safe_unit(v: ArrayLike) -> Array | None:
    """``v / |v|`` for any finite non-zero vector (scaled first: no overflow), else None.

    A direction given as ``(1e155, 0, 0)`` or ``(1e-320, 0, 0)`` is ``(1, 0, 0)``.

    Args:
        v: a vector, any shape (the result has the same shape).

    Returns:
        The unit vector, or None when ``v`` is zero or not finite.
    """
    a = np.asarray(v, dtype=float)
    if a.size == 0 or not np.all(np.isfinite(a)):
        return None
    m = float(np.max(np.abs(a)))
    if m == 0.0:
        return None
    s = a / m  # largest component ±1: the norm is in [1, sqrt(n)]
    return np.asarray(s / np.linalg.norm(s))
