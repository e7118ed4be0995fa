"""Camera poses for the visual augmentation (augmentation paper, Sec. IV): wrist-camera views
sampled in a cone that points at the demonstrated grasp point, and an order to visit them in.

The cone's apex is the grasp point and its axis ``axis_base`` (unit, base frame) points from
the grasp point back toward the camera: ``ConeSpec.axis`` says which direction the caller
takes (``cone_axis`` computes either). A sample is a camera position at a distance in
[``distance_min_m``, ``distance_max_m``] from the apex, in a direction within
``half_angle_deg`` of the axis (uniform over the spherical cap), and an orientation that looks
at the apex, turned about its optical axis by a roll uniform in ±``roll_deg`` and, if
``aim_jitter_deg`` > 0, tipped off the apex by up to that angle.

Orientation at zero roll: at the axis itself the image's up (-y optical) is ``up_base``
(default the base's +z: the image upright, as a person holds a camera; ``tether vision
collect`` takes the demonstrated view's up instead, as the wrist had it at the grasp), or
the base's +x when the axis is within 10° of ``up_base``. Off the axis, that frame is turned
by the smallest rotation that takes the axis's line of sight to the sample's, so the
zero-roll frame changes smoothly over the cone (no flip where a fixed up vector would pass
the line of sight).

Defaults, for the wrist D435i at 320 x 240 (640 x 480 intrinsics scaled: f = 307.5 px, fovy
42.6°, so half-fields of 21.3° vertically and 27.5° horizontally) looking at a knob:

- ``half_angle_deg`` 25: views up to 25° off the demonstrated line of sight. Further off, a
  latch lock's housing walls hide the knob's base, and the grasp is perpendicular to the
  surface (Sec. IV), so the servo starts inside such a cone anyway.
- ``distance_min_m`` 0.22, ``distance_max_m`` 0.40: the finger boxes lie up to 45 mm in
  front of the TCP toward the camera, so at 0.22 m the fully open fingers (0.12 m across,
  0.175 m away) span 214 px and, at a 3 cm knob's grasp width, 126 px: inside the 240 px
  height at any roll; at 0.40 m a 3 cm knob still spans 23 px. Both ends lie well inside the
  D435i's depth range (0.105 m up, ``sim/render.py``).
- ``roll_deg`` 90: a parallel gripper's yaw has period pi, so ±90° of roll covers every
  yaw, and a lock mounted turned is still inside the training set (the paper's baseline
  without augmentation failed exactly on turned locks).
- ``aim_jitter_deg`` 8: with the optical axis exactly on the apex, every label would sit at
  the image centre and the detector could learn that instead of the knob; 8° moves the
  grasp point up to 43 px off centre, which keeps it at least 77 px inside the image.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import model_validator

from drivers.schema import Finite, Model, limits
from drivers.spatial import so3_exp

#: Below this angle [deg] between the cone axis and ``up_base`` the base's +x is the up.
_UP_FALLBACK_DEG = 10.0


class ConeSpec(Model):
    """Where the augmentation's camera poses are drawn from (the module docstring gives the
    defaults' reasons)."""

    half_angle_deg: Annotated[Finite, limits(0.0, 80.0, "deg", "cone half angle")] = 25.0
    distance_min_m: Annotated[Finite, limits(0.05, 2.0, "m", "nearest camera distance")] = 0.22
    distance_max_m: Annotated[Finite, limits(0.05, 2.0, "m", "farthest camera distance")] = 0.40
    roll_deg: Annotated[Finite, limits(0.0, 180.0, "deg", "± roll about the optical axis")] = 90.0
    aim_jitter_deg: Annotated[
        Finite, limits(0.0, 20.0, "deg", "largest angle of the optical axis off the apex")
    ] = 8.0
    #: "approach": back along the grasp's approach (-TCP z), the surface normal for a grasp
    #: perpendicular to the surface (Sec. IV); "demonstration": toward the wrist camera at the
    #: demonstration's first frame (the view the person happened to start from: a start
    #: leaning 20° past a latch lock tipped the cone's far side to 45° over the lock, where
    #: the hand was blocked by it).
    axis: Literal["demonstration", "approach"] = "approach"
    #: The image's up at zero roll, in the base frame (normalised when used).
    up_base: tuple[Finite, Finite, Finite] = (0.0, 0.0, 1.0)

    @model_validator(mode="after")
    def _ordered(self) -> Self:
        if self.distance_max_m < self.distance_min_m:
            raise ValueError(
                f"distance_max_m ({self.distance_max_m}) is below distance_min_m "
                f"({self.distance_min_m})"
            )
        if math.hypot(*self.up_base) < 1e-6:
            raise ValueError("up_base must not be zero")
        return self


def _unit(name: str, value: ArrayLike) -> NDArray[np.float64]:
    v = np.asarray(value, dtype=np.float64)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-9:
        raise ValueError(f"{name} must be a finite non-zero (3,) vector, got {v!r}")
    return v / np.linalg.norm(v)


def cone_axis(
    spec: ConeSpec, base_T_tcp_grasp: ArrayLike, base_T_camera_demo: ArrayLike | None = None
) -> NDArray[np.float64]:
    """The unit cone axis (3,) in the base frame that ``spec.axis`` names: from the grasp point
    toward the camera at ``base_T_camera_demo`` ("demonstration"), or -TCP z ("approach")."""
    grasp = np.asarray(base_T_tcp_grasp, dtype=np.float64)
    if spec.axis == "approach":
        return _unit("-TCP z of base_T_tcp_grasp", -grasp[:3, 2])
    if base_T_camera_demo is None:
        raise ValueError('ConeSpec.axis "demonstration" needs base_T_camera_demo')
    camera = np.asarray(base_T_camera_demo, dtype=np.float64)
    return _unit("camera position - grasp point", camera[:3, 3] - grasp[:3, 3])


def _perpendicular(axis: NDArray[np.float64], up: NDArray[np.float64]) -> NDArray[np.float64]:
    """The unit component of ``up`` normal to ``axis``; the base's +x if they nearly align."""
    if abs(float(axis @ up)) > math.cos(math.radians(_UP_FALLBACK_DEG)):
        up = np.array([1.0, 0.0, 0.0])
        if abs(float(axis @ up)) > math.cos(math.radians(_UP_FALLBACK_DEG)):
            up = np.array([0.0, 1.0, 0.0])
    out = up - (up @ axis) * axis
    return np.asarray(out / np.linalg.norm(out))


def _axis_frame(axis: NDArray[np.float64], up: NDArray[np.float64]) -> NDArray[np.float64]:
    """The optical frame (3, 3) of a camera on the axis looking at the apex, image up = up."""
    z = -axis
    y = -_perpendicular(axis, up)  # optical y points down
    x = np.cross(y, z)
    return np.column_stack([x, y, z])


def _turn(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The smallest rotation taking unit ``a`` to unit ``b`` (never antiparallel here)."""
    cross = np.cross(a, b)
    sin, cos = float(np.linalg.norm(cross)), float(a @ b)
    if sin < 1e-12:
        return np.eye(3)
    return so3_exp(cross / sin * math.atan2(sin, cos))


def _rot_z(angle_rad: float) -> NDArray[np.float64]:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _cap_directions(
    axis: NDArray[np.float64], half_angle_rad: float, n: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    """``n`` unit vectors (n, 3) uniform over the cap within ``half_angle_rad`` of ``axis``."""
    e1 = _perpendicular(axis, np.array([0.0, 0.0, 1.0]))
    e2 = np.cross(axis, e1)
    cos_t = rng.uniform(math.cos(half_angle_rad), 1.0, n)
    sin_t = np.sqrt(np.clip(1.0 - cos_t**2, 0.0, None))
    phi = rng.uniform(0.0, 2 * math.pi, n)
    directions: NDArray[np.float64] = (
        cos_t[:, None] * axis
        + (sin_t * np.cos(phi))[:, None] * e1
        + (sin_t * np.sin(phi))[:, None] * e2
    )
    return directions


def sample_camera_poses(
    target_point_base: ArrayLike,
    axis_base: ArrayLike,
    spec: ConeSpec,
    n: int,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """``n`` camera poses (n, 4, 4) ``base_T_camera`` (optical frame) in the cone of ``spec``
    with apex ``target_point_base`` (3,) [m] and axis ``axis_base`` (3,), as the module says."""
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    target = np.asarray(target_point_base, dtype=np.float64)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"target_point_base must be a finite (3,) point, got {target!r}")
    axis = _unit("axis_base", axis_base)
    base_frame = _axis_frame(axis, _unit("ConeSpec.up_base", spec.up_base))
    directions = _cap_directions(axis, math.radians(spec.half_angle_deg), n, rng)
    distances = rng.uniform(spec.distance_min_m, spec.distance_max_m, n)
    rolls = rng.uniform(-1.0, 1.0, n) * math.radians(spec.roll_deg)
    jitter_cos = rng.uniform(math.cos(math.radians(spec.aim_jitter_deg)), 1.0, n)
    jitter_dir = rng.uniform(0.0, 2 * math.pi, n)
    poses = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        look = -directions[i]
        rot = _turn(-axis, look) @ base_frame @ _rot_z(float(rolls[i]))
        tip = math.acos(min(1.0, float(jitter_cos[i])))
        tip_axis = np.array([math.cos(jitter_dir[i]), math.sin(jitter_dir[i]), 0.0])
        poses[i, :3, :3] = rot @ so3_exp(tip * tip_axis)
        poses[i, :3, 3] = target + distances[i] * directions[i]
    return poses


def order_for_travel(
    poses: ArrayLike, rotation_weight_m_per_rad: float = 0.1, start: int = 0
) -> NDArray[np.intp]:
    """A visiting order (indices) of ``poses`` (n, 4, 4), from ``start``, that goes each time
    to the nearest pose not yet visited: cost = distance [m] + ``rotation_weight_m_per_rad``
    x rotation angle [rad] (0.1 m/rad: a turn of 30° costs as much as 5 cm of travel)."""
    stack = np.asarray(poses, dtype=np.float64)
    if stack.ndim != 3 or stack.shape[1:] != (4, 4):
        raise ValueError(f"poses must be (n, 4, 4), got shape {stack.shape}")
    n = len(stack)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    if not 0 <= start < n:
        raise ValueError(f"start must index poses (0..{n - 1}), got {start}")
    positions, rotations = stack[:, :3, 3], stack[:, :3, :3]
    left = np.ones(n, dtype=bool)
    order = np.empty(n, dtype=np.intp)
    here = start
    for k in range(n):
        order[k] = here
        left[here] = False
        if k == n - 1:
            break
        cos = (np.einsum("ij,nij->n", rotations[here], rotations) - 1.0) / 2.0
        cost = np.linalg.norm(positions - positions[here], axis=1)
        cost += rotation_weight_m_per_rad * np.arccos(np.clip(cos, -1.0, 1.0))
        cost[~left] = np.inf
        here = int(np.argmin(cost))
    return order
