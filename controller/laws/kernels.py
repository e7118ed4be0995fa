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
    out = np.empty(3)
    _rotation_error_into(target, current, out, 0)
    return out


@njit(cache=True)
def _rotation_error_into(target, current, out, at):
    """``rotation_error`` written to ``out[at:at + 3]``: no temporary vectors (a tick's law
    calls this once, and small arrays cost more to make than to fill)."""
    err = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            err[i, j] = (
                0.0
                + target[i, 0] * current[j, 0]
                + target[i, 1] * current[j, 1]
                + target[i, 2] * current[j, 2]
            )
    v0, v1, v2 = err[2, 1] - err[1, 2], err[0, 2] - err[2, 0], err[1, 0] - err[0, 1]
    sin_angle = 0.5 * np.sqrt(v0**2 + v1**2 + v2**2)
    cos_angle = 0.5 * (err[0, 0] + err[1, 1] + err[2, 2] - 1.0)
    if sin_angle < 1e-9:
        if cos_angle > 0.0:
            out[at], out[at + 1], out[at + 2] = 0.5 * v0, 0.5 * v1, 0.5 * v2
            return
        # Half a turn: the axis is the column of (err + I) with the largest norm.
        sym = err + np.eye(3)
        best, best_norm = 0, -1.0
        for j in range(3):
            norm = np.sqrt(sym[0, j] ** 2 + sym[1, j] ** 2 + sym[2, j] ** 2)
            if norm > best_norm:
                best, best_norm = j, norm
        out[at : at + 3] = np.pi * sym[:, best] / best_norm
        return
    factor = np.arctan2(sin_angle, cos_angle) / (2.0 * sin_angle)
    out[at], out[at + 1], out[at + 2] = v0 * factor, v1 * factor, v2 * factor


@njit(cache=True)
def pose_error(target, current):
    """[position (3) m; rotation (3) rad] error (6,) from pose ``current`` to ``target`` (4, 4)
    (``drivers.spatial.pose_error`` compiled)."""
    out = np.empty(6)
    for i in range(3):
        out[i] = target[i, 3] - current[i, 3]
    _rotation_error_into(target[:3, :3], current[:3, :3], out, 3)
    return out


@njit(cache=True)
def jacobian_product(jacobian, vector):
    """J v (6,) for a joint-space ``vector`` (7,): the end-effector twist of q̇, or J τ
    (numpy's ``@`` costs 1 µs for these 42 products)."""
    rows, dofs = jacobian.shape
    out = np.empty(rows)
    for i in range(rows):
        total = 0.0
        for k in range(dofs):
            total += jacobian[i, k] * vector[k]
        out[i] = total
    return out


@njit(cache=True)
def operational_space_torques(jacobian, wrench, tau_dyn, tau_null):
    """RA-L eq. 5: τ = Jᵀ F + τ_dyn + (I − Jᵀ J^T+) τ_null, with J^T+ = (J Jᵀ)⁻¹ J (7,) [Nm].

    Written as loops over the 6×7 Jacobian, with its own 6×6 solve (``_solve_in_place``): numpy's
    ``@`` and ``linalg.solve`` on matrices this small cost more in their calls (BLAS and
    LAPACK, with copies to Fortran order) than in their arithmetic, some 2 µs a tick."""
    rows, dofs = jacobian.shape
    jjt = np.empty((rows, rows))
    for i in range(rows):
        for j in range(i + 1):
            total = 0.0
            for k in range(dofs):
                total += jacobian[i, k] * jacobian[j, k]
            jjt[i, j] = total
            jjt[j, i] = total
    rhs = jacobian_product(jacobian, tau_null)
    _solve_in_place(jjt, rhs)
    out = np.empty(dofs)
    for k in range(dofs):
        total = tau_dyn[k] + tau_null[k]
        for i in range(rows):
            total += jacobian[i, k] * (wrench[i] - rhs[i])
        out[k] = total
    return out


@njit(cache=True)
def _solve_in_place(a, b):
    """Solve ``a x = b`` (n, n) in place, ``b`` becoming x: LU with partial pivoting, as
    LAPACK's ``gesv`` under ``np.linalg.solve``, and like it raising only on an exactly
    zero pivot (near a singular pose the law's torques grow; the safety layer bounds them)."""
    n = a.shape[0]
    for j in range(n):
        best = j
        for i in range(j + 1, n):
            if abs(a[i, j]) > abs(a[best, j]):
                best = i
        if a[best, j] == 0.0:
            raise np.linalg.LinAlgError("Matrix is singular to machine precision.")
        if best != j:
            for k in range(n):
                a[j, k], a[best, k] = a[best, k], a[j, k]
            b[j], b[best] = b[best], b[j]
        for i in range(j + 1, n):
            factor = a[i, j] / a[j, j]
            for k in range(j + 1, n):
                a[i, k] -= factor * a[j, k]
            b[i] -= factor * b[j]
    for i in range(n - 1, -1, -1):
        total = b[i]
        for k in range(i + 1, n):
            total -= a[i, k] * b[k]
        b[i] = total / a[i, i]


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
    error = pose_error(target, pose)
    twist = jacobian_product(jacobian, dq)
    rows, dofs = jacobian.shape
    wrench = np.empty(rows)
    for i in range(rows):
        spring, damper = stiffness[i] * error[i], damping[i] * (target_twist[i] - twist[i])
        wrench[i] = spring + damper + feedforward[i]
    tau_null = np.empty(dofs)
    for k in range(dofs):
        tau_null[k] = nullspace_stiffness * (q_nominal[k] - q[k]) - nullspace_damping * dq[k]
    return operational_space_torques(jacobian, wrench, coriolis, tau_null)
