"""Where a grasp demonstration starts: the hand open and free, 20-40 cm back from the
mechanism's grasp (above a knob grasped from above; above and in front of a handle grasped
from the front), a little off to the side and turned, looking at the grasp, so that the
person has a real approach to show and the wrist camera sees the mechanism on the way in.

The offsets are drawn from the world's seed (stream ``free_start``): a seeded reset puts
the hand in the same place every time.
"""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
from numpy.typing import NDArray

from drivers.spatial import so3_exp
from sim.reach import limit_margin, solve_ik_along
from sim.rig.names import RigNames
from sim.scenes import natural_postures

#: How far back from the grasp the hand starts [m] (20-40 cm), along the approach turned up
#: by at most ``UP_TURN_RAD``: straight back from a front grasp (a drawer's handle) ends up
#: low beside the robot's base, out of reach with the hand pitched forward.
BACK_M = (0.20, 0.40)
UP_TURN_RAD = np.deg2rad(30.0)
#: Sideways offset, across the approach, at most [m].
SIDEWAYS_M = 0.05
#: The hand's turn about the approach, and its tilt away from it, at most [rad].
TURN_RAD = np.deg2rad(20.0)
TILT_RAD = np.deg2rad(8.0)
#: A start this close to a joint limit, as a fraction of the joint's range, is drawn again.
MIN_LIMIT_MARGIN = 0.05
ATTEMPTS = 20
#: Where the hand lines up with the grasp before going in: this far back along the approach
#: [m].
PRE_GRASP_M = 0.06
#: A finger's travel when the hand is open [m], and the samples per stretch of the way in
#: that are checked for collisions.
OPEN_FINGER_M = 0.04
CLEAR_SAMPLES = 12


def free_start_pose(
    grasp_pose: NDArray[np.float64], rng: np.random.Generator
) -> NDArray[np.float64]:
    """A TCP pose (4, 4) 20-40 cm back from ``grasp_pose`` along its approach (its z axis)
    turned up by up to ``UP_TURN_RAD``, drawn from ``rng``, and pointing its approach at
    the grasp, so that the wrist camera, which looks along it, sees the mechanism."""
    rot = grasp_pose[:3, :3]
    back_dir = _turned_up(-rot[:, 2], rng.uniform(0.0, UP_TURN_RAD))
    side = rng.uniform(-SIDEWAYS_M, SIDEWAYS_M, size=2)
    out = np.eye(4)
    out[:3, 3] = (
        grasp_pose[:3, 3]
        + rng.uniform(*BACK_M) * back_dir
        + side[0] * rot[:, 0]
        + side[1] * rot[:, 1]
    )
    look = grasp_pose[:3, 3] - out[:3, 3]
    look /= float(np.linalg.norm(look))
    aim = _rotation_between(rot[:, 2], look)  # the approach turned to look at the grasp
    tilt_axis = rng.normal(size=2)
    tilt_axis /= max(float(np.linalg.norm(tilt_axis)), 1e-9)
    tilt = rng.uniform(0.0, TILT_RAD) * (tilt_axis[0] * rot[:, 0] + tilt_axis[1] * rot[:, 1])
    turn = rng.uniform(-TURN_RAD, TURN_RAD) * look
    out[:3, :3] = so3_exp(turn) @ so3_exp(tilt) @ aim @ rot
    return out


def _turned_up(direction: NDArray[np.float64], most_rad: float) -> NDArray[np.float64]:
    """``direction`` (unit, 3) turned toward the world's up by at most ``most_rad``."""
    up = np.array([0.0, 0.0, 1.0])
    angle = float(np.arccos(np.clip(direction @ up, -1.0, 1.0)))
    if angle < 1e-6:
        return direction
    axis = np.cross(direction, up)
    axis /= float(np.linalg.norm(axis))
    out: NDArray[np.float64] = so3_exp(min(angle, most_rad) * axis) @ direction
    return out


def _rotation_between(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The smallest rotation (3, 3) taking unit vector ``a`` to ``b``."""
    axis = np.cross(a, b)
    sin = float(np.linalg.norm(axis))
    angle = float(np.arctan2(sin, float(a @ b)))
    if sin < 1e-9:
        return np.eye(3)
    return so3_exp(angle * axis / sin)


def free_start_q(
    model: mujoco.MjModel,
    grasp_pose: NDArray[np.float64],
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """Arm joint positions (7,) [rad] for a free start drawn from ``rng``: of the postures
    that reach it from the natural seeds (hand down or forward, base turned toward it, the
    wrist either way), the one farthest from the joint limits, as a person would hold the
    arm, that has a way in to the grasp on its own branch (``way_in``). Raises ValueError
    when no draw does."""
    failure = ""
    for _ in range(ATTEMPTS):
        target = free_start_pose(grasp_pose, rng)
        solutions, failure = natural_postures(model, target)
        solutions = [q for q in solutions if limit_margin(q) >= MIN_LIMIT_MARGIN]
        for q in sorted(solutions, key=limit_margin, reverse=True):
            postures = way_in(model, q, target, grasp_pose)
            if postures is not None and path_is_clear(model, [q, *postures]):
                return q
        failure = "no reachable start away from the joint limits had a clear way in"
    raise ValueError(f"no free start in {ATTEMPTS} draws: {failure}")


def pre_grasp_pose(grasp_pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """Where the hand lines up before going in: ``PRE_GRASP_M`` back along the approach."""
    out = grasp_pose.copy()
    out[:3, 3] -= PRE_GRASP_M * grasp_pose[:3, 2]
    return out


def way_in(
    model: mujoco.MjModel,
    start_q: NDArray[np.float64],
    start_pose: NDArray[np.float64],
    grasp_pose: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The postures (7,) at the pre-grasp and at the grasp, each reached from the last in
    small IK steps from ``start_q`` (on the branch the arm starts on), or None where a joint
    limit is in the way."""
    pre = pre_grasp_pose(grasp_pose)
    try:
        pre_q = solve_ik_along(model, start_q, start_pose, pre, steps=10)
        return pre_q, solve_ik_along(model, pre_q, pre, grasp_pose, steps=4)
    except ValueError:
        return None


def path_is_clear(model: mujoco.MjModel, postures: list[NDArray[np.float64]]) -> bool:
    """Whether the open hand and the arm, moved in joint space through ``postures`` (each
    (7,)) with the mechanism closed, touch nothing but themselves short of the last one (a
    person sees a cabinet's other handle in the way and comes in another way)."""
    data = mujoco.MjData(model)
    arm = [model.joint(j).qposadr[0] for j in RigNames.ARM_JOINTS]
    for joint in RigNames.FINGER_JOINTS:
        data.qpos[model.joint(joint).qposadr[0]] = OPEN_FINGER_M
    robot = int(model.body_rootid[model.body(RigNames.LINK0).id])
    roots = model.body_rootid[model.geom_bodyid]
    for a, b in itertools.pairwise(postures):
        for u in np.linspace(0.0, 1.0, CLEAR_SAMPLES, endpoint=False):
            data.qpos[arm] = a + u * (b - a)
            mujoco.mj_fwdPosition(model, data)
            for contact in data.contact[: data.ncon]:
                if (roots[contact.geom1] == robot) != (roots[contact.geom2] == robot):
                    return False
    return True
