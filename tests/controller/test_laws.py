"""Control-law maths checked by its properties."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from controller.laws import operational_space_torques, pose_error
from controller.laws.pose_error import rotation_error
from drivers.panda.kinematics import pose_jacobian
from drivers.panda.limits import PANDA_LIMITS
from drivers.spatial import so3_exp

finite = st.floats(-3.0, 3.0, allow_nan=False)
vectors3 = arrays(np.float64, 3, elements=finite)


def _random_jacobian(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad)
    return pose_jacobian(q)[1]


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10_000), arrays(np.float64, 7, elements=finite))
def test_nullspace_torques_exert_no_end_effector_wrench(seed: int, tau_null: np.ndarray) -> None:
    jac = _random_jacobian(seed)
    tau = operational_space_torques(jac, np.zeros(6), np.zeros(7), tau_null)
    # The wrench a joint torque produces at the EE is J^T+ τ = (J Jᵀ)⁻¹ J τ.
    wrench = np.linalg.solve(jac @ jac.T, jac @ tau)
    assert np.allclose(wrench, 0.0, atol=1e-6 * max(1.0, float(np.abs(tau_null).max())))


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10_000), arrays(np.float64, 6, elements=finite))
def test_task_torques_are_jacobian_transpose_times_wrench(seed: int, wrench: np.ndarray) -> None:
    jac = _random_jacobian(seed)
    dyn = np.arange(7.0)
    assert np.allclose(operational_space_torques(jac, wrench, dyn), jac.T @ wrench + dyn)


@settings(max_examples=100, deadline=None)
@given(vectors3, vectors3)
def test_rotation_error_turns_current_into_target(a: np.ndarray, b: np.ndarray) -> None:
    current, target = so3_exp(a), so3_exp(b)
    err = rotation_error(target, current)
    assert np.linalg.norm(err) <= np.pi + 1e-9
    assert np.allclose(so3_exp(err) @ current, target, atol=1e-6)


def test_rotation_error_handles_half_turns() -> None:
    target = so3_exp(np.array([0.0, 0.0, np.pi]))
    err = rotation_error(target, np.eye(3))
    assert np.isclose(np.linalg.norm(err), np.pi)
    assert np.allclose(so3_exp(err), target, atol=1e-9)


def test_pose_error_is_position_then_rotation() -> None:
    target, current = np.eye(4), np.eye(4)
    target[:3, 3] = [0.1, -0.2, 0.3]
    target[:3, :3] = so3_exp(np.array([0.0, 0.2, 0.0]))
    assert np.allclose(pose_error(target, current), [0.1, -0.2, 0.3, 0.0, 0.2, 0.0])
