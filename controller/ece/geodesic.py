"""RA-L eq. 3: the rotation that takes one unit vector to another along the sphere geodesic.

With v = a × b and c = a · b, R = I + [v]× + [v]×² / (1 + c) rotates ``a`` onto ``b`` about
their common normal by the angle between them (Rodrigues' formula written without the
angle; ``drivers.spatial.so3_exp`` is the formula with it). It is undefined for b = −a;
there any half turn about an axis ⟂ a does.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from drivers.spatial import skew


def geodesic_rotation(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation (3, 3) with R·a = b for unit vectors ``a``, ``b`` (3,), along the geodesic."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if float(a @ b) < -1.0 + 1e-6:
        # Near b = −a the geodesic is not unique and 1 + c vanishes: turn half a turn about
        # an axis ⟂ a first, then the short geodesic from −a to b.
        helper = np.eye(3)[int(np.argmin(np.abs(a)))]
        axis = np.cross(a, helper)
        axis /= np.linalg.norm(axis)
        half_turn: NDArray[np.float64] = 2.0 * np.outer(axis, axis) - np.eye(3)
        return _short_geodesic(-a, b) @ half_turn
    return _short_geodesic(a, b)


def _short_geodesic(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Eq. 3 away from b = −a, where it is well conditioned."""
    k = skew(np.cross(a, b))
    out: NDArray[np.float64] = np.eye(3) + k + (k @ k) / (1.0 + float(a @ b))
    return out
