"""Rotation helpers for building MJCF: the sim's border with MuJoCo for quaternions.

MuJoCo orders a quaternion (w, x, y, z), scalar first; the project orders it (x, y, z, w)
(``drivers/spatial.py``, which holds the rotation maths). The quaternions the sim writes
into a model are made here, from rotations, by MuJoCo's own functions, so a compiled model
is exactly what MuJoCo makes of them; every one of them is named ``_wxyz``. A w-first array
read from MuJoCo that leaves the sim goes through ``drivers.spatial.quat_xyzw_from_wxyz``.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray


def quat_wxyz_from_axis_angle(
    axis: tuple[float, float, float], angle_rad: float
) -> NDArray[np.float64]:
    """MuJoCo's quaternion (w, x, y, z) of a rotation by ``angle_rad`` about ``axis``."""
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, dtype=np.float64), angle_rad)
    return quat


def quat_wxyz_from_matrix(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo's quaternion (w, x, y, z) of a rotation matrix (3, 3)."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=np.float64).reshape(9))
    return quat


def frame_from_z_x(z_axis: NDArray[np.float64], x_hint: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation (3, 3) whose z column is ``z_axis`` and whose x column is nearest ``x_hint``."""
    z = z_axis / np.linalg.norm(z_axis)
    x = x_hint - z * (x_hint @ z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
