"""Image-based visual servoing (IBVS) on point features: the law of the SIFT baseline of the
augmentation paper (Sec. V, "an image-based visual servoing controller that moves the robot
towards the grasp pose").

Features are image points in normalized coordinates, s = (x, y) = ((u - c_x) / f_x,
(v - c_y) / f_y). For a point at depth Z in the camera's optical frame, the classic
interaction matrix (Chaumette and Hutchinson, "Visual servo control, part I", 2006, eq. 11)

    L = [[-1/Z,    0, x/Z,    x y, -(1 + x²),  y],
         [   0, -1/Z, y/Z, 1 + y²,      -x y, -x]]

gives ṡ = L v_c, where v_c = (v, ω) is the camera's twist in its own frame [m/s, rad/s]. The
law v_c = -λ L⁺ (s - s*) with L stacked over the matched points, each at its measured depth,
drives the error to zero exponentially where L is well conditioned. ``camera_twist_to_base``
turns v_c into the twist the daemon takes: the TCP's, in the base frame.

Hand-written: the law is these few lines of numpy, against ViSP (the library that has it) as
a C++ dependency for them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def normalized_points(uv_px: Any, k: Any) -> FloatArray:
    """(N, 2) pixel coordinates -> (N, 2) normalized image coordinates under intrinsics
    ``k`` (3, 3)."""
    uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
    k = np.asarray(k, dtype=np.float64)
    return np.column_stack(((uv[:, 0] - k[0, 2]) / k[0, 0], (uv[:, 1] - k[1, 2]) / k[1, 1]))


def interaction_matrix(xy: Any, depth_m: Any) -> FloatArray:
    """(2N, 6) interaction matrix of N normalized points ``xy`` (N, 2) at depths (N,) [m]
    (see the module); rows alternate x, y of each point."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    z = np.broadcast_to(np.asarray(depth_m, dtype=np.float64), (len(xy),))
    if not np.all(np.isfinite(z) & (z > 0)):
        raise ValueError(f"depths must be finite and positive, got {z}")
    x, y, inv_z = xy[:, 0], xy[:, 1], 1.0 / z
    zero = np.zeros_like(x)
    rows_x = np.column_stack((-inv_z, zero, x * inv_z, x * y, -(1 + x * x), y))
    rows_y = np.column_stack((zero, -inv_z, y * inv_z, 1 + y * y, -x * y, -x))
    out = np.empty((2 * len(xy), 6))
    out[0::2], out[1::2] = rows_x, rows_y
    return out


def ibvs_camera_twist(xy: Any, xy_goal: Any, depth_m: Any, gain: float) -> FloatArray:
    """v_c = -gain · L⁺ (s - s*) [m/s, rad/s] in the camera's frame, for matched points
    ``xy`` and their goals ``xy_goal`` (N, 2) normalized, at depths (N,) [m]. Needs N ≥ 3
    (six rows for six unknowns)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    goal = np.asarray(xy_goal, dtype=np.float64).reshape(-1, 2)
    if xy.shape != goal.shape:
        raise ValueError(f"{len(xy)} points but {len(goal)} goals")
    if len(xy) < 3:
        raise ValueError(f"IBVS needs at least 3 points, got {len(xy)}")
    error = (xy - goal).reshape(-1)
    twist: FloatArray = -gain * (np.linalg.pinv(interaction_matrix(xy, depth_m)) @ error)
    return twist


def camera_twist_to_base(camera_twist: Any, base_T_camera: Any, tcp_in_base_m: Any) -> FloatArray:
    """The camera's twist (v, ω) in its own frame -> the TCP's twist in the base frame, the
    hand being rigid: ω_b = R ω, v_tcp = R v + ω_b × (p_tcp - p_camera)."""
    twist = np.asarray(camera_twist, dtype=np.float64).reshape(6)
    pose = np.asarray(base_T_camera, dtype=np.float64).reshape(4, 4)
    rotation, camera_at = pose[:3, :3], pose[:3, 3]
    omega = rotation @ twist[3:]
    velocity = rotation @ twist[:3] + np.cross(omega, np.asarray(tcp_in_base_m) - camera_at)
    return np.concatenate((velocity, omega))
