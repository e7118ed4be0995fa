"""Inverse kinematics from Franka's DH table alone (``drivers.panda.kinematics``), for a
client that plans without a simulator: a vision process checking which camera views its arm
can reach before it asks for them.

Damped least squares, with a pull toward a preferred posture in the null space (as the
daemon's null-space spring pulls the arm), inside the joint limits less a margin.
Hand-written: a dozen lines on the kinematics already here, where an IK library (mink)
would need the robot's MuJoCo model in every client.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from drivers.panda.kinematics import pose_jacobian
from drivers.panda.limits import PANDA_LIMITS, PandaLimits
from drivers.spatial import rotation_error

DAMPING = 1e-4
POSTURE_GAIN = 0.05
MAX_STEP_RAD = 0.2


def solve_ik(
    target: NDArray[np.float64],
    q_seed: NDArray[np.float64],
    flange_to_point: NDArray[np.float64] | None = None,
    margin_rad: float = 0.1,
    limits: PandaLimits = PANDA_LIMITS,
    iterations: int = 100,
    tolerance_m: float = 1e-4,
    tolerance_rad: float = 1e-3,
    posture: NDArray[np.float64] | None = None,
) -> NDArray[np.float64] | None:
    """Joint positions (7,) [rad] that put the frame ``flange_to_point`` (4, 4; identity:
    the flange) at ``target`` (4, 4, base frame), each at least ``margin_rad`` inside its
    limits, starting from ``q_seed`` and pulled toward ``posture`` (default: the seed);
    None where none was found."""
    lo, hi = limits.q_min_rad + margin_rad, limits.q_max_rad - margin_rad
    q = np.clip(np.asarray(q_seed, dtype=np.float64), lo, hi)
    preferred = q.copy() if posture is None else np.asarray(posture, dtype=np.float64)
    error = np.zeros(6)
    for _ in range(iterations):
        pose, jac = pose_jacobian(q, flange_to_point)
        error[:3] = target[:3, 3] - pose[:3, 3]
        error[3:] = rotation_error(target[:3, :3], pose[:3, :3])
        if np.linalg.norm(error[:3]) < tolerance_m and np.linalg.norm(error[3:]) < tolerance_rad:
            return q
        # The damped pseudo-inverse, which also gives the null space's projector.
        inverse = np.linalg.solve(jac @ jac.T + DAMPING * np.eye(6), jac).T
        step = inverse @ error + (np.eye(7) - inverse @ jac) @ (POSTURE_GAIN * (preferred - q))
        largest = float(np.abs(step).max())
        if largest > MAX_STEP_RAD:  # long steps overshoot into the limits and stall there
            step *= MAX_STEP_RAD / largest
        q = np.clip(q + step, lo, hi)
    return None
