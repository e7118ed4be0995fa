"""The DH-only IK a client plans with (drivers/panda/ik.py): it lands on reachable poses,
inside the limits less its margin, and says None where the arm cannot go."""

from __future__ import annotations

import numpy as np

from drivers.panda.ik import solve_ik
from drivers.panda.kinematics import flange_pose, pose_jacobian
from drivers.panda.limits import PANDA_LIMITS

READY_Q = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])


def test_reachable_poses_are_reached_inside_the_margin() -> None:
    rng = np.random.default_rng(3)
    tcp = np.eye(4)
    tcp[2, 3] = 0.1034
    lo, hi = PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad
    reached = 0
    for _ in range(20):
        q_true = rng.uniform(lo + 0.4, hi - 0.4)
        target, _ = pose_jacobian(q_true, tcp)
        q = solve_ik(target, q_true + rng.normal(0.0, 0.15, 7), tcp, margin_rad=0.3)
        if q is None:
            continue
        reached += 1
        pose, _ = pose_jacobian(q, tcp)
        assert np.abs(pose[:3, 3] - target[:3, 3]).max() < 2e-4
        assert np.all(q >= lo + 0.3 - 1e-12) and np.all(q <= hi - 0.3 + 1e-12)
    assert reached >= 18


def test_a_pose_out_of_reach_or_needing_a_joint_past_the_margin_is_none() -> None:
    far = np.eye(4)
    far[:3, 3] = (1.5, 0.0, 0.5)  # the Panda reaches 0.855 m
    assert solve_ik(far, READY_Q) is None
    # Joint 6 at 0.15 rad of its upper limit: reached with a 0.1 rad margin, not with 0.3.
    q = READY_Q.copy()
    q[5] = PANDA_LIMITS.q_max_rad[5] - 0.15
    target = flange_pose(q)
    assert solve_ik(target, q, margin_rad=0.1) is not None
    assert solve_ik(target, q, margin_rad=0.3) is None


def test_the_redundancy_is_pulled_to_the_posture_not_the_seed() -> None:
    # One flange pose, solved from one seed off it, pulled to two postures a turn of joint 3
    # apart: reached either way, each solution nearer its own posture in that joint.
    target = flange_pose(READY_Q)
    seed = READY_Q + np.array([0.3, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0])
    turned = READY_Q + np.array([0.0, 0.0, 0.6, 0.0, 0.0, 0.0, 0.0])
    to_ready = solve_ik(target, seed, posture=READY_Q)
    to_turned = solve_ik(target, seed, posture=turned)
    assert to_ready is not None and to_turned is not None
    assert np.allclose(flange_pose(to_turned)[:3, 3], target[:3, 3], atol=2e-4)
    assert to_turned[2] > to_ready[2] + 0.01
