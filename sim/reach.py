"""Inverse kinematics of the rig's end effector, for placing the hand at a grasp.

Damped least squares on the compiled model's own kinematics (so the result is exact for
the sim), with a weak pull toward a preferred posture in the null space, inside the
Panda's joint limits less a margin.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from drivers.panda.limits import PANDA_LIMITS
from drivers.spatial import rotation_error, so3_exp, so3_log
from sim.rig.names import RigNames

#: Keep this far inside the joint limits [rad], so a trial does not start at a reflex.
LIMIT_MARGIN_RAD = 0.1
DAMPING = 1e-4
POSTURE_GAIN = 0.05
MAX_STEP_RAD = 0.2


def solve_ik(
    model: mujoco.MjModel,
    target: NDArray[np.float64],
    q_seed: NDArray[np.float64],
    iterations: int = 600,
    tolerance_m: float = 1e-6,
) -> NDArray[np.float64]:
    """Joint positions (7,) [rad] that put the ``ee`` site at ``target`` (4, 4).

    Raises ValueError if the pose is out of reach (the error left, and where).
    """
    data = mujoco.MjData(model)
    qpos = np.array([model.joint(j).qposadr[0] for j in RigNames.ARM_JOINTS])
    dofs = np.array([model.joint(j).dofadr[0] for j in RigNames.ARM_JOINTS])
    site = model.site(RigNames.EE_SITE).id
    lo = PANDA_LIMITS.q_min_rad + LIMIT_MARGIN_RAD
    hi = PANDA_LIMITS.q_max_rad - LIMIT_MARGIN_RAD
    q = np.clip(np.asarray(q_seed, dtype=np.float64), lo, hi)
    jac = np.zeros((6, model.nv))
    error = np.zeros(6)
    for _ in range(iterations):
        data.qpos[qpos] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        error[:3] = target[:3, 3] - data.site_xpos[site]
        # The full log map, which (unlike the skew part of R_target·Rᵀ) does not vanish at
        # half a turn.
        error[3:] = rotation_error(target[:3, :3], data.site_xmat[site].reshape(3, 3))
        if np.linalg.norm(error[:3]) < tolerance_m and np.linalg.norm(error[3:]) < 10 * tolerance_m:
            return q
        mujoco.mj_jacSite(model, data, jac[:3], jac[3:], site)
        j = jac[:, dofs]
        jjt = j @ j.T + DAMPING * np.eye(6)
        step = j.T @ np.linalg.solve(jjt, error)
        null = np.eye(7) - np.linalg.pinv(j) @ j  # exact: the posture pull moves no task
        step += null @ (POSTURE_GAIN * (q_seed - q))
        largest = float(np.abs(step).max())
        if largest > MAX_STEP_RAD:  # long steps overshoot into the limits and stall there
            step *= MAX_STEP_RAD / largest
        q = np.clip(q + step, lo, hi)
    raise ValueError(
        f"pose: the grasp at {np.round(target[:3, 3], 3).tolist()} m is out of the arm's reach "
        f"(IK left {1e3 * np.linalg.norm(error[:3]):.1f} mm, "
        f"{np.rad2deg(np.linalg.norm(error[3:])):.1f}°)"
    )


def limit_margin(q: NDArray[np.float64]) -> float:
    """The smallest distance of any joint of ``q`` (7,) from its limits, as a fraction of
    that joint's range."""
    lo, hi = PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad
    return float(np.min(np.minimum(q - lo, hi - q) / (hi - lo)))


def solve_ik_along(
    model: mujoco.MjModel,
    q_from: NDArray[np.float64],
    pose_from: NDArray[np.float64],
    pose_to: NDArray[np.float64],
    steps: int = 10,
) -> NDArray[np.float64]:
    """Joint positions (7,) [rad] at ``pose_to`` (4, 4), reached from ``q_from`` (at
    ``pose_from``) in ``steps`` small moves, each solved from the last: the arm's own way
    there, on the elbow and wrist branch it starts on (one solve seeded at ``q_from`` may
    land on another). Raises ValueError if a step is out of reach."""
    turn = so3_log(pose_to[:3, :3] @ pose_from[:3, :3].T)
    q = np.asarray(q_from, dtype=np.float64)
    for u in np.linspace(0.0, 1.0, steps + 1)[1:]:
        step = np.eye(4)
        step[:3, 3] = pose_from[:3, 3] + u * (pose_to[:3, 3] - pose_from[:3, 3])
        step[:3, :3] = so3_exp(u * turn) @ pose_from[:3, :3]
        q = solve_ik(model, step, q)
    return q
