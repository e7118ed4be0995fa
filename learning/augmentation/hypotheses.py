"""The force hypotheses of one segment, in the paper's order (augmentation paper Sec. III-C).

1. m̂ₖ₊₁: the next segment's motion may become feasible here, but be constrained until then;
2. m̂ₖ₋₁: the last segment's motion may have been constrained now, and become free again;
3. v₃: the direction of least variance, where a constraint may have held the demonstration;
4. −v₃: the opposite;
5. 0: no force, the fallback and the default when no other is permissible.

An ECE's force must be perpendicular to its motion (the daemon refuses it otherwise), so
each direction is projected onto the plane normal to m̂ₖ and normalised, as eq. 1 does with
the demonstrated force. A direction within ``MIN_ANGLE_DEG`` of ±m̂ₖ has no such part worth
the name and is left out (the first segment has no m̂ₖ₋₁, the last no m̂ₖ₊₁). One within
``SAME_ANGLE_DEG`` of an earlier hypothesis is marked as its duplicate: the earlier one was
tested first and discarded, so testing it again would spend robot time on a near-copy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: A direction at least this far from ±m̂ₖ [deg] has a usable part normal to m̂ₖ.
MIN_ANGLE_DEG = 20.0
#: Hypotheses closer than this [deg] are the same test.
SAME_ANGLE_DEG = 10.0

#: (key, label) of the five hypotheses, in the order they are tested.
ORDER = (
    ("next_motion", "m̂ₖ₊₁"),
    ("previous_motion", "m̂ₖ₋₁"),
    ("lowest", "v₃"),
    ("minus_lowest", "−v₃"),
    ("zero", "0"),
)
LABELS = dict(ORDER)


@dataclass(frozen=True)
class Hypothesis:
    """A force direction to test on one segment.

    Attributes:
        key: One of ``ORDER``'s keys (``next_motion`` ... ``zero``).
        force: Unit vector (3,) normal to the segment's m̂, or zeros for ``zero``.
        duplicate_of: The key of an earlier hypothesis it repeats (then it is not tested).
    """

    key: str
    force: NDArray[np.float64]
    duplicate_of: str | None = None

    @property
    def label(self) -> str:
        return LABELS[self.key]

    @property
    def is_zero(self) -> bool:
        return not bool(np.any(self.force))


def normal_part(
    direction: NDArray[np.float64], motion: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """``direction``'s unit part normal to the unit ``motion`` (3,), or None when it lies
    within ``MIN_ANGLE_DEG`` of ±motion."""
    normal = direction - float(direction @ motion) * motion
    norm = float(np.linalg.norm(normal))
    if norm < np.sin(np.deg2rad(MIN_ANGLE_DEG)) * max(float(np.linalg.norm(direction)), 1e-12):
        return None
    out: NDArray[np.float64] = normal / norm
    return out


def segment_hypotheses(
    motions: list[NDArray[np.float64]], lowest: list[NDArray[np.float64]], k: int
) -> list[Hypothesis]:
    """The hypotheses of segment ``k`` (0-based) of a demonstration whose segments have the
    motion directions ``motions`` (m̂ of each) and least-variance directions ``lowest`` (v₃
    of each), in the order they are tested, the zero force last."""
    motion = motions[k]
    candidates: list[tuple[str, NDArray[np.float64] | None]] = [
        ("next_motion", motions[k + 1] if k + 1 < len(motions) else None),
        ("previous_motion", motions[k - 1] if k > 0 else None),
        ("lowest", lowest[k]),
        ("minus_lowest", -lowest[k]),
    ]
    out: list[Hypothesis] = []
    same = np.cos(np.deg2rad(SAME_ANGLE_DEG))
    for key, direction in candidates:
        force = None if direction is None else normal_part(direction, motion)
        if force is None:
            continue
        earlier = next((h.key for h in out if float(h.force @ force) > same), None)
        out.append(Hypothesis(key, force, earlier))
    out.append(Hypothesis("zero", np.zeros(3)))
    return out
