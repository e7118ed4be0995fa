"""Labels of the grasp detector's images from proprioception alone (augmentation paper, Sec. IV,
Fig. 4): the gripper's volume at the demonstrated grasp pose projected into an image gives the
box, and the closing axis projected gives the yaw.

Frames and pixels
-----------------
Poses are (4, 4) transforms in the base frame (``base_T_tcp``, ``base_T_camera``). The camera
is the optical frame of ``drivers/camera.py`` (x right, y down, z forward) with the camera
matrix K of ``CameraIntrinsics.matrix``: K puts pixel *centres* at integer (u, v), as
RealSense's calibration does (``cx = 319.5`` at 640 px). Boxes are in the continuous
convention of COCO and torchvision instead, where pixel column i covers [i, i + 1): a point
projected to u by K lies at u + 0.5 there, and an image W x H px spans [0, W] x [0, H].

The label rule
--------------
The volume is the corners of both finger boxes at the demonstrated opening (and, with
``include_palm``, the palm box), from ``drivers/panda/shape.py``, in the TCP frame (libfranka
O_T_EE: the hand frame moved ``HAND_TCP_OFFSET_M`` along its z). The paper projects "the volume
in the robot's open gripper"; the palm is left out by default because it lies 0.05-0.10 m
behind the TCP, toward a camera that looks along the approach: from 0.22 m its 0.2 m width is
0.12 m away and spans about 500 px of a 320 px image, so its box would cover the frame and say
nothing about where the grasp is. The box is the axis-aligned hull of the projected corners
(the exact hull of the boxes' silhouettes), clipped to the image.
There is no box (``None``), and the image is a negative, when

- any corner is less than ``NEAR_LIMIT_M`` in front of the camera: the projection of a point
  at or behind the camera is meaningless, and such a view has the camera inside the volume;
- the clipped box is thinner than ``MIN_BOX_SIDE_PX`` in either direction; or
- less than ``min_visible_fraction`` (default ``MIN_VISIBLE_FRACTION``, one half) of the
  unclipped box's area lies in the image: a box mostly outside the frame would teach the
  detector to place the grasp where it cannot see it.

The yaw is the in-image angle of the closing axis (TCP y) at the grasp point: the grasp point
and a point ``YAW_STEP_M`` along TCP y are projected, and yaw = atan2(dv, du), measured from
the image's +u axis toward +v (clockwise as the image is shown). A parallel gripper is the same
turned by pi, so yaws are wrapped to [-pi/2, pi/2), and compared by ``yaw_difference_rad``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from drivers.panda.kinematics import HAND_TCP_OFFSET_M
from drivers.panda.shape import (
    FINGER_BASE_M,
    FINGER_CENTER_M,
    FINGER_HALF_M,
    PALM_CENTER_Z_M,
    PALM_HALF_M,
)

#: Corners nearer than this to the camera plane (optical z) void the box [m].
NEAR_LIMIT_M = 0.02
#: The thinnest box side kept [px].
MIN_BOX_SIDE_PX = 2.0
#: The least share of the unclipped box's area that must lie in the image.
MIN_VISIBLE_FRACTION = 0.5
#: The Franka Hand's widest opening [m] (two fingers, 40 mm each).
MAX_WIDTH_M = 0.08
#: The step along the closing axis whose projection gives the yaw [m].
YAW_STEP_M = 1e-3

_CORNER_SIGNS = np.array(
    [[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0) for sz in (-1.0, 1.0)]
)  # (8, 3)


@dataclass(frozen=True, slots=True)
class Box:
    """An axis-aligned box in pixels, continuous convention (pixel column i is [i, i + 1))."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float

    def __post_init__(self) -> None:
        values = (self.x_min, self.y_min, self.x_max, self.y_max)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"Box: coordinates must be finite, got {values}")
        if self.x_max < self.x_min or self.y_max < self.y_min:
            raise ValueError(f"Box: max below min in (x_min, y_min, x_max, y_max) = {values}")

    @property
    def xyxy(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) [px]."""
        return (self.x_min, self.y_min, self.x_max, self.y_max)

    @property
    def xywh(self) -> tuple[float, float, float, float]:
        """COCO's (x_min, y_min, width, height) [px]."""
        return (self.x_min, self.y_min, self.x_max - self.x_min, self.y_max - self.y_min)

    @property
    def area(self) -> float:
        """[px²]."""
        return (self.x_max - self.x_min) * (self.y_max - self.y_min)

    @property
    def center(self) -> tuple[float, float]:
        """(x, y) [px]."""
        return (0.5 * (self.x_min + self.x_max), 0.5 * (self.y_min + self.y_max))


def _box_corners(center: ArrayLike, half: ArrayLike) -> NDArray[np.float64]:
    corners = np.asarray(center, dtype=np.float64) + _CORNER_SIGNS * np.asarray(half)
    return np.asarray(corners, dtype=np.float64)  # (8, 3)


def gripper_volume_points(width_m: float, include_palm: bool = False) -> NDArray[np.float64]:
    """Corners (N, 3) [m] in the TCP frame of both finger boxes, the fingers ``width_m`` apart
    (each moved width/2 along ±y), then of the palm box if ``include_palm``."""
    if not math.isfinite(width_m) or not 0.0 <= width_m <= MAX_WIDTH_M:
        raise ValueError(f"width_m must be in [0, {MAX_WIDTH_M}] m, got {width_m}")
    hand_to_tcp_z = -HAND_TCP_OFFSET_M  # shape.py gives hand-frame heights
    parts = []
    for sign in (1.0, -1.0):
        center = (
            FINGER_CENTER_M[0],
            sign * (0.5 * width_m + FINGER_CENTER_M[1]),
            FINGER_BASE_M + FINGER_CENTER_M[2] + hand_to_tcp_z,
        )
        parts.append(_box_corners(center, FINGER_HALF_M))
    if include_palm:
        parts.append(_box_corners((0.0, 0.0, PALM_CENTER_Z_M + hand_to_tcp_z), PALM_HALF_M))
    return np.concatenate(parts)


def _pose(name: str, value: ArrayLike) -> NDArray[np.float64]:
    pose = np.asarray(value, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError(f"{name} must be a finite (4, 4) transform, got shape {pose.shape}")
    rot = pose[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        raise ValueError(f"{name}: its rotation is not orthonormal with det +1")
    return pose


def _camera_matrix(value: ArrayLike) -> NDArray[np.float64]:
    k = np.asarray(value, dtype=np.float64)
    if k.shape != (3, 3) or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
        raise ValueError(f"camera_matrix must be a finite (3, 3) K with fx, fy > 0, got {k!r}")
    return k


def tcp_pose_in_camera(base_T_tcp: ArrayLike, base_T_camera: ArrayLike) -> NDArray[np.float64]:
    """The TCP pose (4, 4) in the camera's optical frame."""
    tcp = _pose("base_T_tcp_grasp", base_T_tcp)
    cam = _pose("base_T_camera", base_T_camera)
    rot_t = cam[:3, :3].T
    out = np.eye(4)
    out[:3, :3] = rot_t @ tcp[:3, :3]
    out[:3, 3] = rot_t @ (tcp[:3, 3] - cam[:3, 3])
    return out


def project_points(
    points_camera: NDArray[np.float64], camera_matrix: ArrayLike
) -> NDArray[np.float64]:
    """Points (N, 3) in the optical frame to (N, 2) pixels of K (pixel centres at integers)."""
    k = _camera_matrix(camera_matrix)
    uvw = points_camera @ k.T
    return uvw[:, :2] / uvw[:, 2:3]


def project_box(
    base_T_tcp_grasp: ArrayLike,
    base_T_camera: ArrayLike,
    camera_matrix: ArrayLike,
    image_size_wh: tuple[int, int],
    width_m: float,
    *,
    min_visible_fraction: float = MIN_VISIBLE_FRACTION,
    include_palm: bool = False,
) -> Box | None:
    """The box of the gripper's volume at ``base_T_tcp_grasp`` seen from ``base_T_camera``,
    clipped to the image ``image_size_wh`` (W, H) [px]; None by the module's rule."""
    width_px, height_px = image_size_wh
    if width_px <= 0 or height_px <= 0:
        raise ValueError(f"image_size_wh must be positive (W, H) px, got {image_size_wh}")
    if not 0.0 <= min_visible_fraction <= 1.0:
        raise ValueError(f"min_visible_fraction must be in [0, 1], got {min_visible_fraction}")
    pose = tcp_pose_in_camera(base_T_tcp_grasp, base_T_camera)
    points = gripper_volume_points(width_m, include_palm) @ pose[:3, :3].T + pose[:3, 3]
    if np.min(points[:, 2]) < NEAR_LIMIT_M:
        return None
    uv = project_points(points, camera_matrix) + 0.5  # to the continuous convention
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    full_area = float(np.prod(hi - lo))
    x0, y0 = max(lo[0], 0.0), max(lo[1], 0.0)
    x1, y1 = min(hi[0], float(width_px)), min(hi[1], float(height_px))
    if x1 - x0 < MIN_BOX_SIDE_PX or y1 - y0 < MIN_BOX_SIDE_PX:
        return None
    box = Box(float(x0), float(y0), float(x1), float(y1))
    if box.area < min_visible_fraction * full_area:
        return None
    return box


def grasp_yaw_rad(
    base_T_tcp_grasp: ArrayLike, base_T_camera: ArrayLike, camera_matrix: ArrayLike
) -> float:
    """The in-image angle [rad] of the closing axis (TCP y) at the grasp point, in
    [-pi/2, pi/2). Raises ValueError when the grasp point is not in front of the camera or
    the closing axis points along the line of sight (no angle in the image)."""
    pose = tcp_pose_in_camera(base_T_tcp_grasp, base_T_camera)
    grasp = pose[:3, 3]
    points = np.stack([grasp, grasp + YAW_STEP_M * pose[:3, 1]])
    if np.min(points[:, 2]) < NEAR_LIMIT_M:
        raise ValueError(
            f"grasp point is {grasp[2]:.3f} m along the optical axis, not in front of the camera"
        )
    uv = project_points(points, camera_matrix)
    du, dv = uv[1] - uv[0]
    if math.hypot(du, dv) < 1e-9:
        raise ValueError("the closing axis points along the line of sight: no yaw in the image")
    return wrap_yaw_rad(math.atan2(dv, du))


@overload
def wrap_yaw_rad(angle: float) -> float: ...
@overload
def wrap_yaw_rad(angle: NDArray[np.float64]) -> NDArray[np.float64]: ...
def wrap_yaw_rad(angle: float | NDArray[np.float64]) -> float | NDArray[np.float64]:
    """``angle`` [rad] modulo pi, in [-pi/2, pi/2) (element-wise for arrays)."""
    wrapped = np.mod(np.asarray(angle, dtype=np.float64) + np.pi / 2, np.pi) - np.pi / 2
    # mod of a tiny negative number rounds to pi itself: that is -pi/2.
    wrapped = np.where(wrapped >= np.pi / 2, -np.pi / 2, wrapped)
    if np.ndim(angle) == 0:
        return float(wrapped)
    return wrapped


@overload
def yaw_difference_rad(a: float, b: float) -> float: ...
@overload
def yaw_difference_rad(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]: ...
def yaw_difference_rad(
    a: float | NDArray[np.float64], b: float | NDArray[np.float64]
) -> float | NDArray[np.float64]:
    """The smallest difference [rad] between two pi-periodic yaws, in [0, pi/2]."""
    diff = np.abs(wrap_yaw_rad(np.asarray(a, dtype=np.float64) - np.asarray(b)))
    if np.ndim(diff) == 0:
        return float(diff)
    return np.asarray(diff, dtype=np.float64)
