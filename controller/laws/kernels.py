"""Compiled maths of the control laws (numba), so one 1 kHz tick costs microseconds.

A tick of the Cartesian impedance in plain numpy is some 30 numpy calls (~30 µs); the
sim must run ≥ 30× real time under it, which leaves ~20 µs for everything but physics.
These kernels are the single implementation of the control maths; the law classes wrap them.
The rotation maths here is ``drivers/spatial.py``'s (its ``rotation_error`` and ``pose_error``
are the reference), inlined because a compiled kernel cannot call plain Python;
``tests/test_spatial.py`` checks that the two agree.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def rotation_error(target, current):
    """Rotation vector (3,) [rad] turning ``current`` (3, 3) into ``target`` (3, 3) (base frame).

    ``drivers.spatial.rotation_error`` compiled: so3_log(target · currentᵀ), with the same
    branches (θ ≈ 0, θ ≈ π) at the same thresholds."""
    err = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            for k in range(3):
                err[i, j] += target[i, k] * current[j, k]
    vee = np.array([err[2, 1] - err[1, 2], err[0, 2] - err[2, 0], err[1, 0] - err[0, 1]])
    sin_angle = 0.5 * np.sqrt(vee[0] ** 2 + vee[1] ** 2 + vee[2] ** 2)
    cos_angle = 0.5 * (err[0, 0] + err[1, 1] + err[2, 2] - 1.0)
    if sin_angle < 1e-9:
        if cos_angle > 0.0:
            return 0.5 * vee
        # Half a turn: the axis is the column of (err + I) with the largest norm.
        sym = err + np.eye(3)
        best, best_norm = 0, -1.0
        for j in range(3):
            norm = np.sqrt(sym[0, j] ** 2 + sym[1, j] ** 2 + sym[2, j] ** 2)
            if norm > best_norm:
                best, best_norm = j, norm
        return np.pi * sym[:, best] / best_norm
    return vee * (np.arctan2(sin_angle, cos_angle) / (2.0 * sin_angle))


@njit(cache=True)
def pose_error(target, current):
    """[position (3) m; rotation (3) rad] error (6,) from pose ``current`` to ``target`` (4, 4)
    (``drivers.spatial.pose_error`` compiled)."""
    out = np.empty(6)
    out[:3] = target[:3, 3] - current[:3, 3]
    out[3:] = rotation_error(target[:3, :3], current[:3, :3])
    return out


@njit(cache=True)
def operational_space_torques(jacobian, wrench, tau_dyn, tau_null):
    """RA-L eq. 5: τ = Jᵀ F + τ_dyn + (I − Jᵀ J^T+) τ_null, with J^T+ = (J Jᵀ)⁻¹ J (7,) [Nm]."""
    jt_pinv_tau = np.linalg.solve(jacobian @ jacobian.T, jacobian @ tau_null)
    return jacobian.T @ (wrench - jt_pinv_tau) + tau_dyn + tau_null


@njit(cache=True)
def joint_limit_avoidance(q, q_min, q_max, zone_rad, stiffness):
    """Joint torques (7,) [Nm] pushing each joint inside ``zone_rad`` of a limit back, by
    ``stiffness`` [Nm/rad] times its depth in the zone; zero elsewhere. Meant for the null
    space, where it steers the arm's redundancy away from its limits without moving the task."""
    out = np.zeros(7)
    for j in range(7):
        below = zone_rad - (q[j] - q_min[j])
        above = zone_rad - (q_max[j] - q[j])
        if below > 0.0:
            out[j] += stiffness * below
        if above > 0.0:
            out[j] -= stiffness * above
    return out


@njit(cache=True)
def impedance_torques(
    jacobian,
    q,
    dq,
    pose,
    target,
    target_twist,
    feedforward,
    stiffness,
    damping,
    q_nominal,
    nullspace_stiffness,
    nullspace_damping,
    coriolis,
):
    """Cartesian spring-damper to ``target`` plus ``feedforward`` wrench, mapped by eq. 5 with
    a joint spring to ``q_nominal`` in the null space. Returns torques (7,) [Nm]."""
    twist = jacobian @ dq
    wrench = stiffness * pose_error(target, pose) + damping * (target_twist - twist) + feedforward
    tau_null = nullspace_stiffness * (q_nominal - q) - nullspace_damping * dq
    return operational_space_torques(jacobian, wrench, coriolis, tau_null)
