"""Control-law maths checked by its properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from controller.daemon.modes import CommandExecutor, Tick
from controller.daemon.skills.base import Wrench
from controller.laws import ModelTerms, kernels, operational_space_torques, pose_error
from controller.laws.kernels import joint_limit_avoidance
from controller.laws.pose_error import rotation_error
from drivers.arm import ArmState
from drivers.panda.kinematics import pose_jacobian
from drivers.panda.limits import PANDA_LIMITS, PandaLimits
from drivers.spatial import pose_error as reference_pose_error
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


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10_000))
def test_the_compiled_impedance_law_is_eq_5_written_in_numpy(seed: int) -> None:
    """The kernel's loops and its own 6×6 solve give what numpy's ``@`` and ``solve`` give."""
    rng = np.random.default_rng(seed)
    jac = _random_jacobian(seed)
    q, dq, q_nominal, coriolis = rng.normal(size=(4, 7))
    pose, target = np.eye(4), np.eye(4)
    pose[:3, :3], target[:3, :3] = so3_exp(rng.uniform(-2, 2, 3)), so3_exp(rng.uniform(-2, 2, 3))
    pose[:3, 3], target[:3, 3] = rng.normal(size=3), rng.normal(size=3)
    target_twist, feedforward, stiffness, damping = rng.normal(size=(4, 6))
    wrench = (
        stiffness * reference_pose_error(target, pose)
        + damping * (target_twist - jac @ dq)
        + feedforward
    )
    tau_null = 8.0 * (q_nominal - q) - 2.0 * dq
    projected = np.linalg.solve(jac @ jac.T, jac @ tau_null)
    expected = jac.T @ (wrench - projected) + coriolis + tau_null
    tau = kernels.impedance_torques(
        jac, q, dq, pose, target, target_twist, feedforward, stiffness, damping, q_nominal,
        8.0, 2.0, coriolis,
    )  # fmt: skip
    assert np.allclose(tau, expected, rtol=1e-9, atol=1e-9)
    assert np.allclose(kernels.jacobian_product(jac, dq), jac @ dq, rtol=1e-12, atol=1e-12)


def test_a_jacobian_without_rank_raises_as_numpys_solve_does() -> None:
    jac = np.zeros((6, 7))
    with pytest.raises(np.linalg.LinAlgError, match=r"(?i)singular"):
        np.linalg.solve(jac @ jac.T, np.zeros(6))
    with pytest.raises(np.linalg.LinAlgError, match=r"(?i)singular"):
        kernels.operational_space_torques(jac, np.zeros(6), np.zeros(7), np.ones(7))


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


def test_joint_limit_avoidance_pushes_only_inside_its_zone() -> None:
    lo, hi = PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad
    middle = (lo + hi) / 2
    assert np.all(joint_limit_avoidance(middle, lo, hi, 0.5, 30.0) == 0.0)
    q = middle.copy()
    q[5] = hi[5] - 0.1  # joint 6, 0.4 rad deep in the zone below its upper limit
    q[1] = lo[1] + 0.3  # joint 2, 0.2 rad deep above its lower limit
    tau = joint_limit_avoidance(q, lo, hi, 0.5, 30.0)
    assert np.isclose(tau[5], -12.0) and np.isclose(tau[1], 6.0)
    assert np.count_nonzero(tau) == 2


def test_a_wrench_command_near_a_limit_pushes_back_without_moving_the_task() -> None:
    """The push away from a joint limit goes through eq. 5's null space: the torques differ
    from those far from the limit only by ones that exert no wrench at the hand, and those
    turn joint 6 away from its limit."""
    # Pulling a drawer whose lever turned the hand 40°: joint 6 is 0.33 rad from its limit,
    # and the arm's self-motion moves it.
    q = np.array([-1.32, 0.83, 0.94, -2.31, -1.33, 3.42, 0.15])
    jac = pose_jacobian(q)[1]
    command = Wrench(np.array([-10.0, 0.0, 5.0, 0.0, 0.0, 0.0]))

    def torques(q_max: np.ndarray) -> np.ndarray:
        limits = PandaLimits(q_max_rad=q_max)
        executor = CommandExecutor(np.eye(4), q, limits)
        state = ArmState(0.0, q, np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7), np.eye(4))
        tick = Tick(state, ModelTerms(jac, np.zeros(7)), np.zeros(6), np.zeros(6), 0.0, 1e-3)
        return executor.torques(command, tick)

    far = PANDA_LIMITS.q_max_rad + 1.0  # no joint within the zone
    near = torques(PANDA_LIMITS.q_max_rad) - torques(far)
    assert np.abs(near).max() > 0.1
    assert np.allclose(np.linalg.solve(jac @ jac.T, jac @ near), 0.0, atol=1e-9)
    null = np.linalg.svd(jac)[2][-1]  # the arm's self-motion direction
    assert null[5] * (null @ near) < 0  # along it, the push turns joint 6 down from its limit
