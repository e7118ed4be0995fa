"""Change-point segmentation of the demonstrated positions (augmentation paper Sec. III-B).

The paper splits the position trajectory into sub-trajectories D_1..D_K "using a change
point detection algorithm"; here that is ruptures' PELT with this cost model and penalty.

**Signal.** The positions are smoothed (Savitzky–Golay, ``SMOOTHING_S``) and resampled by
distance: a point is kept each time the end effector is ``RESAMPLE_STEP_M`` (1 mm) from the
last one kept. Only the path's geometry is left: pauses, speed profiles and the jitter of a
hand at rest leave no points. At every point the signal is the unit tangent over a chord of
±``TANGENT_HALF_WINDOW`` points (a 6 mm chord, which averages the noise of single points).

**Cost.** A segment is modelled as one constant direction: ruptures' ``l2`` cost on the
tangents, the squared distance of each tangent from the segment's mean, summed over its
points (so over its length in millimetres). PELT finds the exact minimum of the summed cost
plus ``PENALTY`` per change point; no segment is shorter than ``MIN_SEGMENT_M``.

**Penalty.** ``PENALTY`` = 10, chosen once for every mechanism, not tuned per demonstration.
A corner of angle α between legs of n₁ and n₂ mm saves about n₁n₂/(n₁+n₂)·2(1 − cos α)
when split, so a right-angle turn is a change point between legs longer than about 10 mm
each (two 10 mm legs save 10), a 45° turn only between legs of about 35 mm. An arc that
turns by Θ over S mm saves about S·Θ²/16 when split: the latch lock's 43 mm lift arc
(≈ 40°) saves about 1 and stays one segment, as it stays one ECE (the adaptive controller
follows a smoothly turning constraint). On the sim's expert and forceful demonstrations
every penalty in [8, 12] gives the same segments (latch locks 1 and 4: slide, lift, slot,
lower; drawer with handle and the cabinet's handle drawer: turn, pull; cabinet door: one
swing), and 10 sits in the middle of that range (below 8 the door's swing splits in two,
above 12 the forceful lock-1 demonstration's lift and slot merge).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import ruptures as rpt
from numpy.typing import NDArray
from scipy.signal import savgol_filter

from learning.segmentation import Segment

#: Savitzky–Golay window of the position smoothing [s] (order 2: corners stay sharp).
SMOOTHING_S = 0.15
#: Distance between the resampled points [m].
RESAMPLE_STEP_M = 0.001
#: The tangent at a point is the chord from this many points before to as many after.
TANGENT_HALF_WINDOW = 3
#: PELT's penalty per change point, on the l2 cost of unit tangents summed per millimetre.
PENALTY = 10.0
#: The shortest segment [m]: an ECE needs 10 mm of motion to tell one contact event from
#: another (the breaking distance), so a shorter stretch could never be verified.
MIN_SEGMENT_M = 0.010


class NoMotionError(ValueError):
    """The demonstration does not move enough to hold a single segment."""


@dataclass(frozen=True)
class ChangePoints:
    """The segmentation of one demonstration.

    Attributes:
        segments: Sample ranges (inclusive) of the demonstration, in order; each ends on the
            sample where the next begins.
        points: The resampled path (n, 3) [m], smoothed, a point per ~1 mm of travel.
        sample_index: For each resampled point, the demonstration sample it was taken at (n,).
        vertices: Resampled point indices of the segment boundaries (K + 1,), first and last
            point included.
    """

    segments: list[Segment]
    points: NDArray[np.float64]
    sample_index: NDArray[np.int64]
    vertices: NDArray[np.int64]

    def segment_points(self, k: int) -> NDArray[np.float64]:
        """The resampled points (m, 3) [m] of segment ``k``, both boundary points included."""
        return self.points[self.vertices[k] : self.vertices[k + 1] + 1]

    def segment_samples(self, k: int) -> NDArray[np.int64]:
        """The demonstration sample of each of segment ``k``'s resampled points (m,)."""
        return self.sample_index[self.vertices[k] : self.vertices[k + 1] + 1]


def smooth(times_s: NDArray[np.float64], positions: NDArray[np.float64]) -> NDArray[np.float64]:
    """Positions (N, 3) [m] low-passed over ``SMOOTHING_S`` (unchanged if too few samples)."""
    dt = float(np.median(np.diff(times_s))) if len(times_s) > 1 else 1.0
    window = max(5, round(SMOOTHING_S / dt) | 1)
    if len(positions) < window:
        return np.asarray(positions, dtype=np.float64)
    return savgol_filter(positions, window, 2, axis=0)  # type: ignore[no-any-return]


def resample_by_distance(
    positions: NDArray[np.float64], step_m: float = RESAMPLE_STEP_M
) -> NDArray[np.int64]:
    """Indices of the samples kept: the first, then each one at least ``step_m`` from the
    last kept (a dead band, so a hand at rest adds no points however long it waits)."""
    kept = [0]
    last = positions[0]
    for i in range(1, len(positions)):
        if float(np.linalg.norm(positions[i] - last)) >= step_m:
            kept.append(i)
            last = positions[i]
    return np.array(kept, dtype=np.int64)


def tangents(
    points: NDArray[np.float64], half_window: int = TANGENT_HALF_WINDOW
) -> NDArray[np.float64]:
    """Unit tangents (n, 3) of a resampled path (n, 3): the chord over ±``half_window``
    points (shortened at the ends)."""
    n = len(points)
    i = np.arange(n)
    chord = points[np.minimum(i + half_window, n - 1)] - points[np.maximum(i - half_window, 0)]
    return chord / np.maximum(np.linalg.norm(chord, axis=1, keepdims=True), 1e-12)  # type: ignore[no-any-return]


def change_points(
    times_s: NDArray[np.float64],
    positions: NDArray[np.float64],
    penalty: float = PENALTY,
) -> ChangePoints:
    """Segment a demonstration at the change points of its path's direction.

    Args:
        times_s: Sample times (N,) [s].
        positions: End-effector positions (N, 3) [m], base frame.
        penalty: PELT's penalty per change point (the module docstring says why 10).

    Raises NoMotionError if the path is shorter than one segment."""
    positions = np.asarray(positions, dtype=np.float64)
    if len(positions) < 2:
        raise NoMotionError(f"positions: {len(positions)} samples are too few to segment")
    smoothed = smooth(np.asarray(times_s, dtype=np.float64), positions)
    kept = resample_by_distance(smoothed)
    points = smoothed[kept]
    min_points = round(MIN_SEGMENT_M / RESAMPLE_STEP_M)
    if len(points) <= min_points:
        travel = float(np.linalg.norm(np.ptp(positions, axis=0)))
        raise NoMotionError(
            f"the demonstration never moves: its end effector spans {travel * 1e3:.1f} mm "
            f"(a segment needs {MIN_SEGMENT_M * 1e3:.0f} mm of travel)"
        )
    signal = tangents(points)
    ends = rpt.Pelt(model="l2", min_size=min_points, jump=1).fit(signal).predict(pen=penalty)
    # ruptures gives exclusive ends; a boundary is the first point of the new direction.
    vertices = np.array([0, *ends[:-1], len(points) - 1], dtype=np.int64)
    segments = [
        Segment(int(kept[a]), int(kept[b])) for a, b in itertools.pairwise(vertices.tolist())
    ]
    return ChangePoints(segments, points, kept, vertices)
