"""Moving a mechanism across the table while a trial runs, as a person does who pushes the
lock aside during the robot's approach (augmentation paper, Sec. V: "we change the pose of
the lock while the robot approaches").

Every mechanism hangs from one ``mount`` body under the world (``Mechanism.attach``), a mocap
body: a static body whose pose is part of the state (``data.mocap_pos``, ``mocap_quat``), so
the physics, the camera's renderer (which is sent the state, not the model) and a rebuild
for a new look (``sim.state_copy``) all see the move, and a reset (``mj_resetData``) puts the
mount back where the scene built it. Its housing, its moving parts and their joint state go
with it. It is not a physical push (nothing accelerates the lock), so it is refused while
the hand touches the mechanism: a person moves the lock only when the robot is not at it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.mechanisms.base import Mechanism
from sim.mechanisms.grasp import bodies_touching
from sim.rig.names import RigNames

#: The largest move asked of one call [m], [rad]: a push across the table, not a new scene.
MAX_SHIFT_M = 0.10
MAX_TURN_RAD = math.radians(45.0)


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    bodies = {root}
    for body in range(root + 1, model.nbody):
        if int(model.body_parentid[body]) in bodies:
            bodies.add(body)
    return bodies


def move_mechanism(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    mechanism: Mechanism,
    dx_m: float,
    dy_m: float,
    dyaw_rad: float,
) -> NDArray[np.float64]:
    """Turn the mechanism ``dyaw_rad`` about the vertical through its grasp site, then shift
    it (``dx_m``, ``dy_m``) along the base's x and y. Returns the grasp site's new position
    (3,). Raises ValueError naming a move out of range, a non-finite one, or the hand in
    contact with the mechanism."""
    for name, value, limit in (
        ("dx_m", dx_m, MAX_SHIFT_M),
        ("dy_m", dy_m, MAX_SHIFT_M),
        ("dyaw_rad", dyaw_rad, MAX_TURN_RAD),
    ):
        if not math.isfinite(value) or abs(value) > limit:
            raise ValueError(f"{name}: {value} is not a finite move within ±{limit:g}")
    mount = model.body(mechanism.full("mount")).id
    mocap = int(model.body_mocapid[mount])
    if mocap < 0:
        raise ValueError(f"{mechanism.name}: its mount is not a mocap body; it cannot move")
    hand = _subtree(model, model.body(RigNames.HAND).id)
    if bodies_touching(model, data, hand, _subtree(model, mount)):
        raise ValueError("the hand touches the mechanism: it is moved only when clear")
    site = model.site(mechanism.full(mechanism.grasp_site)).id
    pivot = data.site_xpos[site].copy()
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, np.array([0.0, 0.0, 1.0]), dyaw_rad)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, turn)
    position = data.mocap_pos[mocap] - pivot
    data.mocap_pos[mocap] = pivot + rotation.reshape(3, 3) @ position + np.array([dx_m, dy_m, 0.0])
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, turn, data.mocap_quat[mocap].copy())
    data.mocap_quat[mocap] = quat
    mujoco.mj_forward(model, data)
    moved: NDArray[np.float64] = data.site_xpos[site].copy()
    return moved
