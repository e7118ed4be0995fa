"""Geometric baseline (RA-L Sec. VII-D): fit an explicit joint model to each demonstrated
segment by least squares, then replay the models as a trajectory from the new grasp.

A segment is either prismatic (a line: direction and travel) or revolute (a circle: axis,
centre, radius and swept angle). The revolute fit is a plane fit by SVD followed by an
algebraic (Kåsa) circle fit in that plane; the prismatic fit is the principal axis. The
model with the smaller residual wins, preferring the simpler prismatic one unless the
circle explains the points clearly better.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from controller.trajectory import CartesianTrajectory
from drivers.spatial import so3_exp
from learning.segmentation import Segment

#: A revolute model must explain the points this much better than a line to be chosen.
REVOLUTE_PREFERENCE = 0.5
MIN_REVOLUTE_ANGLE_RAD = np.deg2rad(8.0)
MAX_RADIUS_M = 0.5


@dataclass(frozen=True)
class JointModel:
    """Attributes:
    kind: ``prismatic`` or ``revolute``.
    axis: Unit direction (prismatic) or rotation axis (revolute) (3,).
    point: Centre of rotation (3,) [m] (revolute), or the segment's start (prismatic).
    amount: Travel [m] or angle [rad], positive along/about ``axis``.
    residual_m: RMS distance of the points from the model [m].
    """

    kind: str
    axis: NDArray[np.float64]
    point: NDArray[np.float64]
    amount: float
    residual_m: float


def fit_prismatic(points: NDArray[np.float64]) -> JointModel:
    """Least-squares line through ``points`` (N, 3), oriented from first to last."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    axis = vt[0] if vt[0] @ (points[-1] - points[0]) >= 0 else -vt[0]
    along = (points - centroid) @ axis
    residual = float(
        np.sqrt(np.mean(np.sum((points - centroid - np.outer(along, axis)) ** 2, axis=1)))
    )
    return JointModel("prismatic", axis, points[0].copy(), float(along[-1] - along[0]), residual)


def fit_revolute(points: NDArray[np.float64]) -> JointModel:
    """Least-squares circle through ``points`` (N, 3): plane by SVD, circle by Kåsa's fit."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid)
    u, v, normal = vt[0], vt[1], vt[2]
    xy = np.column_stack([(points - centroid) @ u, (points - centroid) @ v])
    # x² + y² = 2a·x + 2b·y + c, linear in (a, b, c); the radius is √(c + a² + b²).
    design = np.column_stack([2 * xy, np.ones(len(xy))])
    (a, b, c), *_ = np.linalg.lstsq(design, (xy**2).sum(axis=1), rcond=None)
    radius = float(np.sqrt(max(c + a * a + b * b, 0.0)))
    center = centroid + a * u + b * v
    start, end = points[0] - center, points[-1] - center
    if np.cross(start, end) @ normal < 0:
        normal = -normal
    angles = np.unwrap(np.arctan2(((points - center) @ np.cross(normal, u)), (points - center) @ u))
    swept = float(abs(angles[-1] - angles[0]))
    in_plane = np.linalg.norm(
        points - center - np.outer((points - center) @ normal, normal), axis=1
    )
    off_plane = (points - center) @ normal
    residual = float(np.sqrt(np.mean((in_plane - radius) ** 2 + off_plane**2)))
    return JointModel("revolute", normal, center, swept, residual)


def fit_segment(points: NDArray[np.float64]) -> JointModel:
    """The better of the prismatic and revolute models of one segment."""
    line = fit_prismatic(points)
    if len(points) < 5:
        return line
    circle = fit_revolute(points)
    plausible = (
        circle.amount >= MIN_REVOLUTE_ANGLE_RAD
        and np.linalg.norm(points[0] - circle.point) <= MAX_RADIUS_M
    )
    if plausible and circle.residual_m < REVOLUTE_PREFERENCE * line.residual_m:
        return circle
    return line


def geometric_trajectory(
    times_s: NDArray[np.float64],
    positions: NDArray[np.float64],
    segments: list[Segment],
    start_position: NDArray[np.float64],
    start_rotation: NDArray[np.float64],
    dt_s: float = 0.01,
) -> tuple[CartesianTrajectory, list[JointModel]]:
    """Replay each segment's fitted model from the new grasp, over its demonstrated duration.

    A revolute segment turns the end effector (position and orientation) about the fitted
    axis through the fitted centre, placed relative to the grasp as in the demonstration; a
    prismatic one translates it. Returns the trajectory and the models."""
    models = [fit_segment(positions[s.start : s.end + 1]) for s in segments]
    out_t, out_p, out_r = [0.0], [start_position.copy()], [start_rotation.copy()]
    t = 0.0
    for seg, model in zip(segments, models, strict=True):
        duration = max(float(times_s[seg.end] - times_s[seg.start]), dt_s)
        begin_p, begin_r = out_p[-1], out_r[-1]
        # The centre keeps its demonstrated offset from where the segment starts.
        centre = begin_p + (model.point - positions[seg.start])
        for s in np.arange(dt_s, duration + 1e-9, dt_s) / duration:
            if model.kind == "prismatic":
                p, r = begin_p + model.axis * model.amount * s, begin_r
            else:
                turn = so3_exp(model.axis * (model.amount * s))
                p, r = centre + turn @ (begin_p - centre), turn @ begin_r
            out_t.append(t + s * duration)
            out_p.append(p)
            out_r.append(r)
        t += duration
    return CartesianTrajectory.resample(np.array(out_t), np.array(out_p), np.array(out_r)), models
