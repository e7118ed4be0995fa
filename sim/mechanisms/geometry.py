"""Small geometry helpers for building mechanisms with MjSpec."""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.rig.transforms import quat_wxyz_from_matrix


def radial(angle_rad: float) -> NDArray[np.float64]:
    """Unit vector (3,) of a part turned ``angle_rad`` about a bolt along x: at 0 it points
    along +y (toward the robot in a lock's frame), positive angles lift it toward +z."""
    return np.array([0.0, np.cos(angle_rad), np.sin(angle_rad)])


def tangential(angle_rad: float) -> NDArray[np.float64]:
    """d radial / d angle (3,): the direction a radial part moves as it turns."""
    return np.array([0.0, -np.sin(angle_rad), np.cos(angle_rad)])


def add_turned_box(
    body: mujoco.MjsBody,
    name: str,
    angle_rad: float,
    x_range: tuple[float, float],
    t_range: tuple[float, float],
    r_range: tuple[float, float],
    **geom: object,
) -> mujoco.MjsGeom:
    """A box whose faces are parallel to the radial direction at ``angle_rad``.

    The box spans ``x_range`` along the bolt axis, ``r_range`` along ``radial(angle)`` and
    ``t_range`` along ``tangential(angle)``. A radial pin at exactly that angle meets such a
    face along a line, which gives exact clearances; faces cut as planes through the axis
    would meet it at its tip only.
    """
    axes = np.column_stack([[1.0, 0.0, 0.0], radial(angle_rad), tangential(angle_rad)])
    half = [
        (x_range[1] - x_range[0]) / 2,
        (r_range[1] - r_range[0]) / 2,
        (t_range[1] - t_range[0]) / 2,
    ]
    if min(half) <= 0:
        raise ValueError(f"{name}: empty box {x_range}, {t_range}, {r_range}")
    center = (
        np.array([sum(x_range) / 2, 0.0, 0.0])
        + tangential(angle_rad) * sum(t_range) / 2
        + radial(angle_rad) * sum(r_range) / 2
    )
    return body.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=half,
        pos=center,
        quat=quat_wxyz_from_matrix(axes),
        **geom,
    )


def frame_quat_wxyz(
    x_axis: NDArray[np.float64], y_axis: NDArray[np.float64]
) -> NDArray[np.float64]:
    """MuJoCo's quaternion (w, x, y, z) of the right-handed frame with these x and y axes."""
    x = np.asarray(x_axis, dtype=np.float64)
    y = np.asarray(y_axis, dtype=np.float64)
    return quat_wxyz_from_matrix(np.column_stack([x, y, np.cross(x, y)]))


#: Handles on fronts are grasped from above at this pitch below the horizontal: a level
#: approach is at the edge of the Panda's wrist range, 45° sits in its middle.
FRONT_GRASP_PITCH_RAD = float(np.deg2rad(45.0))


def grasp_quat_wxyz(
    approach: NDArray[np.float64], pinch: NDArray[np.float64]
) -> NDArray[np.float64]:
    """MuJoCo's quaternion (w, x, y, z) of an end-effector frame: z along ``approach``, the
    fingers closing along y = ``pinch`` (made orthogonal to the approach)."""
    z = np.asarray(approach, dtype=np.float64)
    z = z / np.linalg.norm(z)
    y = np.asarray(pinch, dtype=np.float64)
    y = y - z * (y @ z)
    y /= np.linalg.norm(y)
    return frame_quat_wxyz(np.cross(y, z), y)


def front_approach(pitch_rad: float = FRONT_GRASP_PITCH_RAD) -> NDArray[np.float64]:
    """Approach (3,) onto a front whose outward normal is +x, pitched down by ``pitch_rad``."""
    return np.array([-np.cos(pitch_rad), 0.0, -np.sin(pitch_rad)])
