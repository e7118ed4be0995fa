"""Rotations and rigid transforms (SO(3), SE(3)): the project's one implementation.

It lives in ``drivers/`` because that is the bottom layer: sim, controller, learning,
vision and the command line may all import it, and it imports nothing of ours (numpy
alone: no scipy, no numba, no MuJoCo, so a real backend pays nothing to import it).

Conventions
-----------
- A rotation is a matrix R (3, 3), orthonormal with det R = +1; a pose is a transform
  T (4, 4) = [R p; 0 1]. Both are in the base frame unless a name says otherwise.
- A rotation vector ω (3,) [rad] is axis · angle. ``so3_exp`` (Rodrigues' formula) and
  ``so3_log`` are the maps between it and R; the log gives |ω| ≤ π.
- The rotation error from ``current`` to ``target`` is log(R_target · R_currentᵀ): the
  rotation vector, in the base frame, that turns ``current`` into ``target``
  (exp(e) · R_current = R_target). The pose error is [p_target − p_current; that].
- **Quaternions are (x, y, z, w)**, scalar last, unit norm, in all of the project's code
  and APIs. That is the order of the wire (Foxglove's ``Quaternion`` schema), of ROS, of
  scipy's ``Rotation`` (used outside the hot path) and of every document the project
  already reads and writes (skill params ``quaternion_xyzw``, the ``quaternions`` of
  trajectory skills), so choosing it changes no message and no file. MuJoCo alone says
  (w, x, y, z); its arrays stay as MuJoCo gives them, inside ``sim/``.
- Every function that takes or returns a quaternion names its order (``_xyzw``, ``_wxyz``).
  The borders are crossed in one place each: the wire in ``controller/protocol/codec.py``
  (``pose_to_msg``, ``pose_from_msg``: the same order, field by field), MuJoCo in
  ``sim/rig/transforms.py`` (MJCF quaternions, w first). ``quat_wxyz_from_xyzw`` and
  ``quat_xyzw_from_wxyz`` reorder, for MuJoCo and the other scalar-first libraries
  (movement_primitives).

The hot path
------------
These are plain numpy and float maths, cheap enough to run in a 1 kHz tick (scipy's
``Rotation`` costs ~50 µs a call and is for set-up work only). The numba kernels of
the control laws (``controller/laws/kernels.py``) cannot call them and inline the same
maths; ``tests/test_spatial.py`` checks that they agree with ``rotation_error`` and
``pose_error`` here, which are the reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "matrix_from_quat_xyzw",
    "matrix_from_rpy",
    "pose_error",
    "quat_wxyz_from_xyzw",
    "quat_xyzw_from_matrix",
    "quat_xyzw_from_wxyz",
    "rotation_error",
    "skew",
    "so3_exp",
    "so3_log",
    "vee",
]

#: Below this angle [rad] ``so3_exp`` returns the identity.
EXP_IDENTITY_RAD = 1e-12
#: Below this sin θ ``so3_log`` leaves the general formula for its limits at θ = 0 and θ = π.
LOG_SINGULAR_SIN = 1e-9


# -- so(3) ------------------------------------------------------------------------------------


def skew(v: ArrayLike) -> NDArray[np.float64]:
    """The matrix [v]× (3, 3) with [v]× u = v × u, for v (3,)."""
    x, y, z = np.asarray(v, dtype=np.float64)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """The inverse of ``skew``: v (3,) of an antisymmetric m (3, 3) = [v]×."""
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


# -- SO(3) ------------------------------------------------------------------------------------


def so3_exp(rotvec: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) of a rotation vector ω (3,) [rad] (Rodrigues' formula):
    R = I + sin θ [k]× + (1 − cos θ) [k]×², θ = |ω|, k = ω / θ; I for θ < 1e-12."""
    omega = np.asarray(rotvec, dtype=np.float64)
    angle = float(np.linalg.norm(omega))
    if angle < EXP_IDENTITY_RAD:
        return np.eye(3)
    k = skew(omega / angle)
    out: NDArray[np.float64] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * (k @ k)
    return out


def so3_log(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector ω (3,) [rad], |ω| ≤ π, with so3_exp(ω) = ``rotation`` (3, 3).

    With v = vee(R − Rᵀ) = 2 sin θ · k and cos θ = (tr R − 1) / 2: ω = θ v / (2 sin θ). Near
    θ = 0 that is v / 2; at θ = π, where v vanishes, the axis is the largest column of
    R + I = 2 k kᵀ (of the two opposite rotation vectors of a half turn, either does)."""
    r = np.asarray(rotation, dtype=np.float64)
    v = vee(r - r.T)
    sin_angle = 0.5 * math.sqrt(float(v @ v))
    cos_angle = 0.5 * (float(np.trace(r)) - 1.0)
    if sin_angle < LOG_SINGULAR_SIN:
        if cos_angle > 0.0:
            out: NDArray[np.float64] = 0.5 * v
            return out
        sym = r + np.eye(3)
        column = sym[:, int(np.argmax(np.linalg.norm(sym, axis=0)))]
        out = np.pi * column / np.linalg.norm(column)
        return out
    out = v * (math.atan2(sin_angle, cos_angle) / (2.0 * sin_angle))
    return out


def rotation_error(
    target: NDArray[np.float64], current: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Rotation vector (3,) [rad], base frame, that turns ``current`` (3, 3) into ``target``
    (3, 3): log(target · currentᵀ). Zero for equal rotations; swapping them negates it
    (short of a half turn, where either sign is the same rotation)."""
    return so3_log(np.asarray(target, dtype=np.float64) @ np.asarray(current, dtype=np.float64).T)


def matrix_from_rpy(rpy_rad: ArrayLike) -> NDArray[np.float64]:
    """R = Rz(yaw) · Ry(pitch) · Rx(roll) (3, 3) of [roll, pitch, yaw] [rad] (fixed axes x,
    y, z, as URDF's ``rpy``)."""
    r, p, y = (float(a) for a in np.asarray(rpy_rad, dtype=np.float64))
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


# -- quaternions -------------------------------------------------------------------------------


def quat_xyzw_from_matrix(rotation: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w ≥ 0, of a rotation matrix (3, 3) (Shepperd's method:
    divide by the largest of 4w², 4x², 4y², 4z², so it is well conditioned everywhere).

    Plain floats, and no scipy: the daemon encodes a pose every 1 kHz tick."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation.tolist()
    trace = r00 + r11 + r22
    if trace >= max(r00, r11, r22):
        s = 2.0 * math.sqrt(max(1.0 + trace, 0.0))
        x, y, z, w = (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        x, y, z, w = 0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s
    elif r11 >= r22:
        s = 2.0 * math.sqrt(max(1.0 + r11 - r00 - r22, 0.0))
        x, y, z, w = (r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s
    else:
        s = 2.0 * math.sqrt(max(1.0 + r22 - r00 - r11, 0.0))
        x, y, z, w = (r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        norm = -norm
    return x / norm, y / norm, z / norm, w / norm


def matrix_from_quat_xyzw(quat_xyzw: Sequence[float] | NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) of a quaternion (x, y, z, w), normalised first (q and −q give
    the same matrix). Raises ValueError for a zero quaternion."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not norm > 0.0:
        raise ValueError("quaternion has zero norm")
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_wxyz_from_xyzw(quat_xyzw: ArrayLike) -> NDArray[np.float64]:
    """(w, x, y, z) of quaternions (x, y, z, w), (4,) or (N, 4): scalar first, as MuJoCo and
    movement_primitives want them."""
    out: NDArray[np.float64] = np.asarray(quat_xyzw, dtype=np.float64)[..., [3, 0, 1, 2]]
    return out


def quat_xyzw_from_wxyz(quat_wxyz: ArrayLike) -> NDArray[np.float64]:
    """(x, y, z, w) of quaternions (w, x, y, z), (4,) or (N, 4): the project's order."""
    out: NDArray[np.float64] = np.asarray(quat_wxyz, dtype=np.float64)[..., [1, 2, 3, 0]]
    return out


# -- SE(3) ------------------------------------------------------------------------------------


def pose_error(target: NDArray[np.float64], current: NDArray[np.float64]) -> NDArray[np.float64]:
    """[position (3) m; rotation (3) rad] (6,) from pose ``current`` to ``target`` (4, 4),
    base frame: [p_target − p_current; rotation_error(R_target, R_current)]."""
    out = np.empty(6)
    out[:3] = target[:3, 3] - current[:3, 3]
    out[3:] = rotation_error(target[:3, :3], current[:3, :3])
    return out
