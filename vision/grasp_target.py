"""From a detection to a grasp pose (augmentation paper, Sec. IV): the box's centre and the
depth there give a 3-D point, the yaw gives the turn of the hand about its approach, and the
approach is perpendicular to the surface the mechanism is mounted on.

The box is the gripper's volume at the grasp (``vision/labels.py``), so its centre, seen at the
depth of whatever surface is there, is not the TCP: the TCP lies a few centimetres beyond the
knob's top, between the fingertips. ``GraspOffset`` is where the TCP sits from that seen point,
in the grasp's own frame, as the demonstration shows it: for each demonstration image whose
box and centre depth are known, the seen point is back-projected and expressed in the
demonstrated grasp's frame; the median over those images is the offset. Nothing but the
demonstration's proprioception and depth enters it.

Frames as in ``vision/labels.py``: poses (4, 4) in the base frame, the camera's optical frame
(x right, y down, z forward), boxes in the continuous pixel convention (K's pixel centres at
integers, so a box's centre (u, v) is the point (u - 0.5, v - 0.5) of K).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from vision.ibvs import normalized_points
from vision.labels import Box

FloatArray = NDArray[np.float64]

#: Side of the square about the box's centre whose depth is read [px].
CENTRE_WINDOW_PX = 7
#: The least share of that window that must hold depth; less is a hole.
MIN_DEPTH_FRACTION = 0.25
#: The percentile of the window's depths taken as the nearest surface's: low, yet above
#: the D435's outliers (``sim/render.py``'s noise, a real camera's flying pixels).
NEAR_PERCENTILE = 10.0


def centre_depth_m(depth_m: Any, box: Box, window_px: int = CENTRE_WINDOW_PX) -> float | None:
    """The depth [m] of the nearest surface in a ``window_px`` square about the box's centre
    (its ``NEAR_PERCENTILE``-th percentile), or None where less than ``MIN_DEPTH_FRACTION``
    of it holds depth (NaN, 0 and negatives are none). The nearest, not the median: the
    grasped part stands out toward the camera, and where the centre sits on its edge (a
    drawer handle's end) the median flips between it and the front 16 cm behind."""
    depth = np.asarray(depth_m, dtype=np.float64)
    cu, cv = box.center
    half = window_px // 2
    col, row = math.floor(cu), math.floor(cv)
    patch = depth[max(row - half, 0) : row + half + 1, max(col - half, 0) : col + half + 1]
    valid = patch[np.isfinite(patch) & (patch > 0)]
    if patch.size == 0 or valid.size < MIN_DEPTH_FRACTION * window_px * window_px:
        return None
    return float(np.percentile(valid, NEAR_PERCENTILE))


def back_project(uv_px: Any, depth_m: float, camera_matrix: Any) -> FloatArray:
    """The point (3,) in the optical frame at z = ``depth_m`` seen at ``uv_px`` (continuous
    convention)."""
    x, y = normalized_points(np.asarray(uv_px, dtype=np.float64) - 0.5, camera_matrix)[0]
    point: FloatArray = np.array([x, y, 1.0]) * depth_m
    return point


def grasp_rotation(
    yaw_rad: float,
    point_camera: Any,
    camera_matrix: Any,
    base_T_camera: Any,
    approach_base: Any,
    closing_hint_base: Any | None = None,
) -> FloatArray:
    """The grasp's rotation (3, 3) in the base frame: z along ``approach_base`` (into the
    mounting surface), y (the closing axis) the direction across the approach that the
    camera sees at ``point_camera`` (3,) turned by ``yaw_rad`` in the image (the label's
    rule, ``vision.labels.grasp_yaw_rad``). Of the two closing axes a parallel gripper does
    not tell apart, the one nearer ``closing_hint_base`` (the hand's current y, so the
    wrist turns least) is taken."""
    k = np.asarray(camera_matrix, dtype=np.float64)
    camera_rotation = np.asarray(base_T_camera, dtype=np.float64).reshape(4, 4)[:3, :3]
    z = np.asarray(approach_base, dtype=np.float64)
    z = z / np.linalg.norm(z)
    x_p, y_p, z_p = np.asarray(point_camera, dtype=np.float64)
    # The projection's Jacobian at the point, taking base-frame steps.
    jacobian = (
        np.array(
            [
                [k[0, 0] / z_p, 0.0, -k[0, 0] * x_p / z_p**2],
                [0.0, k[1, 1] / z_p, -k[1, 1] * y_p / z_p**2],
            ]
        )
        @ camera_rotation.T
    )
    # Two directions across the approach; the closing axis is the mix of them whose image
    # step is parallel to (cos ψ, sin ψ).
    a = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(z, a)
    e = np.array([math.cos(yaw_rad), math.sin(yaw_rad)])
    ja, jb = jacobian @ a, jacobian @ b
    cross_a, cross_b = ja[0] * e[1] - ja[1] * e[0], jb[0] * e[1] - jb[1] * e[0]
    y = cross_b * a - cross_a * b
    if np.linalg.norm(y) < 1e-12:
        raise ValueError("the yaw's direction lies along the approach: no closing axis")
    y /= np.linalg.norm(y)
    if closing_hint_base is not None and np.dot(y, closing_hint_base) < 0:
        y = -y
    return np.column_stack((np.cross(y, z), y, z))


@dataclass(frozen=True)
class GraspOffset:
    """Where the box's centre points in the grasp's frame, as the demonstration shows it.

    ``centre_m`` (3,) is the point V, in the grasp's frame [m], nearest to all the
    demonstration's rays through their boxes' centres (they cross near the middle of the
    gripper's volume); ``height_m`` is V's height above the surface seen along those rays,
    measured along the approach (median over the views). At run time the one ray and the
    depth along it give the seen point S, V = S moved back along the ray until it is
    ``height_m`` above S, and the TCP is V less ``centre_m`` turned into the base frame.
    """

    centre_m: tuple[float, float, float]
    height_m: float
    images: int

    def tcp_from(self, seen_base: Any, ray_base: Any, rotation_base: Any) -> FloatArray:
        """The TCP (3,) in the base frame, from the seen point and the unit ray (camera to
        scene) through the box's centre, for a grasp of ``rotation_base``."""
        rotation = np.asarray(rotation_base, dtype=np.float64)
        ray = np.asarray(ray_base, dtype=np.float64)
        # How far along the ray one rises per metre back toward the camera: at most 1
        # (straight down the approach), never below MIN_RISE (a grazing view).
        rise = max(float(np.dot(ray, rotation[:, 2])), MIN_RISE)
        centre = np.asarray(seen_base, dtype=np.float64) - ray * (self.height_m / rise)
        tcp: FloatArray = centre - rotation @ np.array(self.centre_m)
        return tcp


#: The least rise along a ray (its cosine to the approach) ``GraspOffset`` trusts.
MIN_RISE = 0.3


@dataclass(frozen=True)
class DemoView:
    """One demonstration image as the offset needs it: its label box, its depth image [m],
    its K, where the camera was, and the demonstrated grasp pose."""

    box: Box
    depth_m: Any
    camera_matrix: Any
    base_T_camera: Any
    base_T_grasp: Any


def _centre_ray(box: Box, camera_matrix: Any, base_T_camera: Any) -> FloatArray:
    """The unit ray (3,) in the base frame from the camera through the box's centre."""
    camera = np.asarray(base_T_camera, dtype=np.float64).reshape(4, 4)
    ray = camera[:3, :3] @ back_project(box.center, 1.0, camera_matrix)
    return ray / np.linalg.norm(ray)


def calibrate_offset(views: Sequence[DemoView]) -> GraspOffset:
    """``GraspOffset`` from demonstration views (see its docstring): the rays' nearest point
    by least squares, in the grasp's frame; the height from the views whose box centre has
    depth."""
    if len(views) < 2:
        raise ValueError(f"{len(views)} demonstration views: at least 2 rays are needed")
    # Each view's ray in the grasp's frame: its origin (the camera), its unit direction, and
    # the metres along it per metre of the camera's depth.
    rays = []
    for view in views:
        camera = np.asarray(view.base_T_camera, dtype=np.float64)
        grasp = np.asarray(view.base_T_grasp, dtype=np.float64)
        ray = _centre_ray(view.box, view.camera_matrix, camera)
        origin = grasp[:3, :3].T @ (camera[:3, 3] - grasp[:3, 3])
        rays.append((origin, grasp[:3, :3].T @ ray, 1.0 / float(ray @ camera[:3, 2])))
    # The point nearest all lines: sum (I - d dᵀ) V = sum (I - d dᵀ) o.
    projectors = [np.eye(3) - np.outer(d, d) for _, d, _ in rays]
    lhs = np.sum(projectors, axis=0)
    if np.linalg.cond(lhs) > 1e6:
        raise ValueError("the demonstration's views all look along one line: no crossing")
    rhs = np.sum([p @ o for p, (o, _, _) in zip(projectors, rays, strict=True)], axis=0)
    centre = np.linalg.solve(lhs, rhs)
    heights = []
    for view, (origin, direction, per_depth) in zip(views, rays, strict=True):
        depth = centre_depth_m(view.depth_m, view.box)
        if depth is not None:
            seen = origin + direction * depth * per_depth
            heights.append(float(seen[2] - centre[2]))  # the grasp's z is the approach
    if not heights:
        raise ValueError(
            f"none of the {len(views)} demonstration views has depth at its box's centre"
        )
    return GraspOffset(
        (float(centre[0]), float(centre[1]), float(centre[2])),
        float(np.median(heights)),
        len(heights),
    )


def grasp_turn(demonstrated: Any, found: Any) -> FloatArray:
    """The rotation (3, 3, base frame) about the found grasp's approach that takes the
    demonstrated grasp's closing axis to the found one, wrapped to ±90°: how far the
    mechanism turned on its mounting surface since the demonstration, as the grasps tell it
    (a parallel gripper's two closing axes are one grasp, so a turn is known modulo half a
    turn). Poses or rotations, (4, 4) or (3, 3)."""
    before = np.asarray(demonstrated, dtype=np.float64)[:3, :3]
    now = np.asarray(found, dtype=np.float64)[:3, :3]
    z = now[:, 2]
    y_before = before[:, 1] - (before[:, 1] @ z) * z  # in the plane across the approach
    if np.linalg.norm(y_before) < 1e-9:
        raise ValueError("the demonstrated closing axis lies along the found approach")
    y_before /= np.linalg.norm(y_before)
    angle = math.atan2(float(z @ np.cross(y_before, now[:, 1])), float(y_before @ now[:, 1]))
    angle = (angle + math.pi / 2) % math.pi - math.pi / 2
    turn: FloatArray = Rotation.from_rotvec(angle * z).as_matrix()
    return turn


def grasp_pose(
    box: Box,
    yaw_rad: float,
    depth_m: Any,
    camera_matrix: Any,
    base_T_camera: Any,
    approach_base: Any,
    offset: GraspOffset,
    closing_hint_base: Any | None = None,
) -> FloatArray | None:
    """The grasp pose (4, 4) in the base frame for a detection, or None when the box's centre
    has no depth (a hole: the caller holds, it never guesses a depth)."""
    depth = centre_depth_m(depth_m, box)
    if depth is None:
        return None
    k = np.asarray(camera_matrix, dtype=np.float64)
    camera = np.asarray(base_T_camera, dtype=np.float64).reshape(4, 4)
    seen_camera = back_project(box.center, depth, k)
    seen_base = camera[:3, :3] @ seen_camera + camera[:3, 3]
    ray = camera[:3, :3] @ (seen_camera / np.linalg.norm(seen_camera))  # through the centre
    # The yaw is the closing axis's angle at the TCP's image, and the TCP follows from the
    # rotation: start at the seen point, then once more at the TCP found.
    point_camera = seen_camera
    for _ in range(2):
        rotation = grasp_rotation(
            yaw_rad, point_camera, k, camera, approach_base, closing_hint_base
        )
        tcp = offset.tcp_from(seen_base, ray, rotation)
        point_camera = camera[:3, :3].T @ (tcp - camera[:3, 3])
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, tcp
    return pose
