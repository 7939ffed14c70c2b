"""Spatial algebra shared by the hand and the contact models: the cross-product matrix.

Pure NumPy, no dependency inside pingrasp (the model layer's lowest module).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def skew(v: Array) -> Array:
    """Cross-product matrix ``[v]×`` of a 3-vector, shape (3, 3)."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
