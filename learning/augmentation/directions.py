"""Directions of a sub-trajectory by SVD (augmentation paper Sec. III-B and III-C).

The right singular vectors of a segment's centred positions are its principal directions:
v₁, of the largest variance, is the motion direction m̂ₖ; v₃, of the least, is where a
physical constraint may have kept the demonstration from moving (hypotheses 3 and 4).

The SVD fixes neither sign. v₁ takes the sign of the segment's net motion (start to end).
v₃ takes the sign of the force the demonstrator applied along it, when that is at least
``FORCE_SIGN_MIN_N``: a person pushes into the constraint that guides them, so +v₃ (tried
before −v₃) is the likelier one. Otherwise its largest component is made positive, which
only makes the choice reproducible. v₂ completes a right-handed frame.

The SVD runs on the distance-resampled points, so each millimetre of path weighs the same
and a pause (many samples at one place) does not pull the directions toward it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: A mean applied force along v₃ weaker than this [N] says nothing about its sign.
FORCE_SIGN_MIN_N = 1.0


@dataclass(frozen=True)
class PrincipalDirections:
    """Attributes:
    axes: Rows v₁, v₂, v₃ (3, 3): unit vectors in the base frame, right-handed.
    singular_values_m: Their singular values (3,) [m], largest first (the RMS spread along
        each axis is the value over √n).
    """

    axes: NDArray[np.float64]
    singular_values_m: NDArray[np.float64]

    @property
    def motion(self) -> NDArray[np.float64]:
        """v₁: the motion direction m̂ (3,), along the net motion."""
        out: NDArray[np.float64] = self.axes[0]
        return out

    @property
    def lowest(self) -> NDArray[np.float64]:
        """v₃: the direction of least variance (3,)."""
        out: NDArray[np.float64] = self.axes[2]
        return out


def principal_directions(
    points: NDArray[np.float64], applied_force_n: NDArray[np.float64] | None = None
) -> PrincipalDirections:
    """SVD of a segment's points (n, 3) [m], n ≥ 2. ``applied_force_n`` (3,) [N] is the
    mean force the demonstrator applied during it (it signs v₃; optional)."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        raise ValueError(f"points: {len(points)} are too few for directions")
    centred = points - points.mean(axis=0)
    _, singular, vt = np.linalg.svd(centred, full_matrices=True)
    singular = np.concatenate([singular, np.zeros(3 - len(singular))])
    v1, v3 = vt[0].copy(), vt[2].copy()
    if float(v1 @ (points[-1] - points[0])) < 0:
        v1 = -v1
    along = None if applied_force_n is None else float(np.asarray(applied_force_n) @ v3)
    if along is not None and abs(along) >= FORCE_SIGN_MIN_N:
        v3 = v3 if along > 0 else -v3
    elif v3[int(np.argmax(np.abs(v3)))] < 0:
        v3 = -v3
    v2 = np.cross(v3, v1)
    return PrincipalDirections(np.array([v1, v2, v3]), singular)
