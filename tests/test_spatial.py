"""drivers/spatial.py checked by its properties: the groups' maps, the rotation error, the
quaternion orders at both borders, and the compiled kernels that inline the same maths."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from controller.laws import kernels
from controller.laws import pose_error as compiled_pose_error
from controller.laws.pose_error import rotation_error as compiled_rotation_error
from controller.protocol.codec import pose_from_msg, pose_to_msg
from drivers.spatial import (
    matrix_from_quat_xyzw,
    matrix_from_rpy,
    pose_error,
    quat_wxyz_from_xyzw,
    quat_xyzw_from_matrix,
    quat_xyzw_from_wxyz,
    rotation_error,
    skew,
    so3_exp,
    so3_log,
    vee,
)
from sim.rig.transforms import quat_wxyz_from_axis_angle, quat_wxyz_from_matrix

vectors = arrays(np.float64, 3, elements=st.floats(-3.5, 3.5))
quaternions = arrays(np.float64, 4, elements=st.floats(-1.0, 1.0)).filter(
    lambda q: np.linalg.norm(q) > 1e-3
)
#: Rotation vectors strictly inside the ball |ω| < π, where the log is unique.
inside = vectors.filter(lambda v: np.linalg.norm(v) < np.pi - 1e-6)


def _is_rotation(r: np.ndarray) -> bool:
    return bool(np.allclose(r @ r.T, np.eye(3), atol=1e-12)) and np.linalg.det(r) == (
        pytest.approx(1.0, abs=1e-12)
    )


def _half_turns() -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    axes = [*np.eye(3), -np.eye(3)[1], np.ones(3), *rng.normal(size=(20, 3))]
    return [so3_exp(np.pi * a / np.linalg.norm(a)) for a in axes]


# -- so(3) and SO(3) ---------------------------------------------------------------------------


@settings(deadline=None)
@given(vectors, vectors)
def test_skew_is_the_cross_product_and_vee_undoes_it(v: np.ndarray, u: np.ndarray) -> None:
    assert np.allclose(skew(v) @ u, np.cross(v, u), atol=1e-12)
    assert np.allclose(skew(v), -skew(v).T)
    assert np.array_equal(vee(skew(v)), v)


@settings(max_examples=200, deadline=None)
@given(vectors)
def test_exp_gives_orthonormal_rotations_about_the_vector(rotvec: np.ndarray) -> None:
    r = so3_exp(rotvec)
    assert _is_rotation(r)
    assert np.allclose(r @ rotvec, rotvec, atol=1e-12)  # the axis stays put


@settings(max_examples=200, deadline=None)
@given(vectors)
def test_exp_of_log_is_the_rotation(rotvec: np.ndarray) -> None:
    r = so3_exp(rotvec)
    omega = so3_log(r)
    assert np.linalg.norm(omega) <= np.pi + 1e-12
    assert np.allclose(so3_exp(omega), r, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(inside)
def test_log_of_exp_is_the_vector_inside_the_ball(rotvec: np.ndarray) -> None:
    assert np.allclose(so3_log(so3_exp(rotvec)), rotvec, atol=1e-6)


@pytest.mark.parametrize("r", _half_turns())
def test_exp_of_log_holds_at_half_turns(r: np.ndarray) -> None:
    omega = so3_log(r)
    assert np.linalg.norm(omega) == pytest.approx(np.pi)
    assert np.allclose(so3_exp(omega), r, atol=1e-12)


def test_exp_and_log_agree_with_scipy() -> None:
    rotvecs = np.random.default_rng(0).uniform(-2.0, 2.0, (100, 3))
    for rotvec, expected in zip(rotvecs, Rotation.from_rotvec(rotvecs).as_matrix(), strict=True):
        assert np.allclose(so3_exp(rotvec), expected, atol=1e-12)
        assert np.allclose(so3_log(expected), Rotation.from_matrix(expected).as_rotvec(), atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(vectors, vectors)
def test_rotation_error_turns_current_into_target(a: np.ndarray, b: np.ndarray) -> None:
    current, target = so3_exp(a), so3_exp(b)
    err = rotation_error(target, current)
    assert np.linalg.norm(err) <= np.pi + 1e-12
    assert np.allclose(so3_exp(err) @ current, target, atol=1e-9)


@settings(deadline=None)
@given(vectors)
def test_rotation_error_of_a_rotation_to_itself_is_zero(a: np.ndarray) -> None:
    r = so3_exp(a)
    assert np.allclose(rotation_error(r, r), 0.0, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(vectors, vectors)
def test_rotation_error_is_antisymmetric(a: np.ndarray, b: np.ndarray) -> None:
    current, target = so3_exp(a), so3_exp(b)
    err = rotation_error(target, current)
    if np.linalg.norm(err) > np.pi - 1e-6:
        return  # at a half turn ±err are the same rotation, and either may come back
    assert np.allclose(rotation_error(current, target), -err, atol=1e-9)


def test_pose_error_is_position_then_rotation() -> None:
    target, current = np.eye(4), np.eye(4)
    target[:3, 3] = [0.1, -0.2, 0.3]
    target[:3, :3] = so3_exp(np.array([0.0, 0.2, 0.0]))
    assert np.allclose(pose_error(target, current), [0.1, -0.2, 0.3, 0.0, 0.2, 0.0])


@settings(deadline=None)
@given(vectors)
def test_rpy_is_z_then_y_then_x_about_fixed_axes(rpy: np.ndarray) -> None:
    expected = Rotation.from_euler("xyz", rpy).as_matrix()  # lower case: extrinsic
    assert np.allclose(matrix_from_rpy(rpy), expected, atol=1e-12)
    assert _is_rotation(matrix_from_rpy(rpy))


# -- quaternions -------------------------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(vectors)
def test_matrix_to_quaternion_xyzw_and_back(rotvec: np.ndarray) -> None:
    r = so3_exp(rotvec)
    q = np.array(quat_xyzw_from_matrix(r))
    assert q[3] >= 0.0 and np.linalg.norm(q) == pytest.approx(1.0)
    assert np.allclose(matrix_from_quat_xyzw(q), r, atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(quaternions)
def test_quaternion_xyzw_to_matrix_and_back(q: np.ndarray) -> None:
    r = matrix_from_quat_xyzw(q)
    assert _is_rotation(r)
    back = np.array(quat_xyzw_from_matrix(r))
    unit = q / np.linalg.norm(q)
    assert np.allclose(back, unit, atol=1e-9) or np.allclose(back, -unit, atol=1e-9)


@settings(deadline=None)
@given(quaternions)
def test_the_orders_round_trip_exactly(q: np.ndarray) -> None:
    wxyz = quat_wxyz_from_xyzw(q)
    assert wxyz[0] == q[3] and np.array_equal(wxyz[1:], q[:3])
    assert np.array_equal(quat_xyzw_from_wxyz(wxyz), q)
    rows = np.stack([q, -q])
    assert np.array_equal(quat_xyzw_from_wxyz(quat_wxyz_from_xyzw(rows)), rows)


def test_a_zero_quaternion_is_refused() -> None:
    with pytest.raises(ValueError, match="zero norm"):
        matrix_from_quat_xyzw([0.0, 0.0, 0.0, 0.0])


def test_the_order_is_scipys() -> None:
    for r in Rotation.random(50, random_state=1):
        q = np.array(quat_xyzw_from_matrix(r.as_matrix()))
        scipy_q = r.as_quat()
        assert np.allclose(q, scipy_q, atol=1e-12) or np.allclose(q, -scipy_q, atol=1e-12)
        assert np.allclose(matrix_from_quat_xyzw(scipy_q), r.as_matrix(), atol=1e-12)


def test_the_wire_carries_the_quaternion_as_x_y_z_w() -> None:
    pose = np.eye(4)
    pose[:3, :3] = so3_exp(np.array([0.3, -1.2, 2.0]))
    pose[:3, 3] = [0.4, -0.1, 0.3]
    msg = pose_to_msg(pose)
    q = msg.orientation
    assert (q.x, q.y, q.z, q.w) == quat_xyzw_from_matrix(pose[:3, :3])
    assert np.allclose(pose_from_msg(msg), pose, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(vectors)
def test_mujocos_quaternions_are_w_first(rotvec: np.ndarray) -> None:
    r = so3_exp(rotvec)
    wxyz = quat_wxyz_from_matrix(r)  # the sim's border: MuJoCo's own conversion
    assert np.allclose(matrix_from_quat_xyzw(quat_xyzw_from_wxyz(wxyz)), r, atol=1e-9)
    back = np.zeros(9)
    mujoco.mju_quat2Mat(back, quat_wxyz_from_xyzw(quat_xyzw_from_matrix(r)))
    assert np.allclose(back.reshape(3, 3), r, atol=1e-9)
    angle = float(np.linalg.norm(rotvec))
    if angle > 1e-6:
        about = quat_wxyz_from_axis_angle(tuple(rotvec / angle), angle)
        assert np.allclose(matrix_from_quat_xyzw(quat_xyzw_from_wxyz(about)), r, atol=1e-9)


# -- the compiled kernels ----------------------------------------------------------------------


def _pairs() -> list[tuple[np.ndarray, np.ndarray]]:
    """Rotation pairs anywhere, near each other, and near and at half turns apart."""
    rng = np.random.default_rng(5)
    pairs = []
    for _ in range(300):
        current = so3_exp(rng.uniform(-3.5, 3.5, 3))
        pairs.append((so3_exp(rng.uniform(-3.5, 3.5, 3)), current))
        pairs.append((so3_exp(rng.normal(0.0, 1e-6, 3)) @ current, current))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        for angle in (np.pi, np.pi - 1e-4, np.pi - 1e-9, 1e-10, 0.0):
            pairs.append((so3_exp(angle * axis) @ current, current))
    return pairs


def test_the_compiled_rotation_error_agrees_with_the_reference() -> None:
    for target, current in _pairs():
        reference = rotation_error(target, current)
        compiled = kernels.rotation_error(target, current)
        assert np.allclose(compiled, reference, atol=1e-9) or (
            # Within 1e-9 of a half turn the two may pick opposite (equal) rotation vectors.
            np.linalg.norm(reference) > np.pi - 1e-6
            and np.allclose(so3_exp(compiled), so3_exp(reference), atol=1e-9)
        )
        assert np.array_equal(compiled_rotation_error(target, current), compiled)


def test_the_compiled_pose_error_agrees_with_the_reference() -> None:
    rng = np.random.default_rng(6)
    for target_rot, current_rot in _pairs()[::7]:
        target, current = np.eye(4), np.eye(4)
        target[:3, :3], current[:3, :3] = target_rot, current_rot
        target[:3, 3], current[:3, 3] = rng.normal(size=3), rng.normal(size=3)
        reference = pose_error(target, current)
        compiled = compiled_pose_error(target, current)
        assert np.array_equal(compiled[:3], reference[:3])
        if np.linalg.norm(reference[3:]) < np.pi - 1e-6:
            assert np.allclose(compiled[3:], reference[3:], atol=1e-9)
