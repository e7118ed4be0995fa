"""The IBVS law of the SIFT baseline: its interaction matrix against finite differences of a
moving camera, its convergence, and the camera-to-base twist."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tests.vision.textures import blobs
from vision.ibvs import (
    camera_twist_to_base,
    ibvs_camera_twist,
    interaction_matrix,
    normalized_points,
)
from vision.sift_match import SiftMatcher


def _project(points_c: np.ndarray) -> np.ndarray:
    projected: np.ndarray = points_c[:, :2] / points_c[:, 2:3]
    return projected


def _move(points_c: np.ndarray, twist: np.ndarray, dt: float) -> np.ndarray:
    """Fixed points seen from a camera moving by ``twist`` (its own frame) for ``dt``."""
    camera = np.eye(4)
    camera[:3, :3] = Rotation.from_rotvec(twist[3:] * dt).as_matrix()
    camera[:3, 3] = twist[:3] * dt  # first order is all the test needs
    inverse = np.linalg.inv(camera)
    moved: np.ndarray = points_c @ inverse[:3, :3].T + inverse[:3, 3]
    return moved


def test_the_interaction_matrix_matches_finite_differences() -> None:
    rng = np.random.default_rng(0)
    points = np.column_stack((rng.uniform(-0.1, 0.1, (5, 2)), rng.uniform(0.2, 0.6, 5)))
    matrix = interaction_matrix(_project(points), points[:, 2])
    for _ in range(5):
        twist = rng.normal(0.0, [0.1, 0.1, 0.1, 0.5, 0.5, 0.5])
        dt = 1e-6
        rate = (_project(_move(points, twist, dt)) - _project(points)) / dt
        assert np.allclose(rate.reshape(-1), matrix @ twist, rtol=1e-4, atol=1e-6)


def test_the_law_drives_the_features_to_their_goal() -> None:
    rng = np.random.default_rng(1)
    goal_points = np.column_stack((rng.uniform(-0.05, 0.05, (6, 2)), np.full(6, 0.3)))
    goal = _project(goal_points)
    # The same points seen from a camera 4 cm off, 10° turned about its axis.
    offset = np.eye(4)
    offset[:3, :3] = Rotation.from_euler("z", 10, degrees=True).as_matrix()
    offset[:3, 3] = [0.03, -0.02, -0.04]
    points = goal_points @ offset[:3, :3].T + offset[:3, 3]
    errors = []
    for _ in range(200):
        xy = _project(points)
        errors.append(np.abs(xy - goal).max())
        points = _move(points, ibvs_camera_twist(xy, goal, points[:, 2], gain=1.0), 0.05)
    assert errors[-1] < 1e-3 * errors[0]
    assert np.all(np.diff(errors[:40]) < 0)  # it closes in without overshoot


def test_the_law_refuses_too_few_points_and_bad_depth() -> None:
    with pytest.raises(ValueError, match="at least 3"):
        ibvs_camera_twist(np.zeros((2, 2)), np.zeros((2, 2)), [0.3, 0.3], 1.0)
    with pytest.raises(ValueError, match="depths"):
        interaction_matrix(np.zeros((3, 2)), [0.3, np.nan, 0.3])
    with pytest.raises(ValueError, match="goals"):
        ibvs_camera_twist(np.zeros((3, 2)), np.zeros((4, 2)), 0.3, 1.0)


def test_normalized_points_undo_the_intrinsics() -> None:
    k = np.array([[300.0, 0, 160], [0, 310.0, 120], [0, 0, 1]])
    assert np.allclose(normalized_points([[460.0, 120.0], [160.0, 430.0]], k), [[1, 0], [0, 1]])


def test_the_camera_twist_becomes_the_tcps_in_the_base_frame() -> None:
    base_T_camera = np.eye(4)
    base_T_camera[:3, :3] = Rotation.from_euler("xyz", [180, 0, 30], degrees=True).as_matrix()
    base_T_camera[:3, 3] = [0.5, 0.1, 0.4]
    tcp = np.array([0.52, 0.05, 0.3])  # rigidly on the hand, 10 cm ahead of the camera
    twist_c = np.array([0.01, -0.02, 0.03, 0.2, -0.1, 0.3])
    twist_b = camera_twist_to_base(twist_c, base_T_camera, tcp)
    # Move the hand for dt and see where the TCP and the camera's axes go.
    dt = 1e-6
    step = np.eye(4)
    step[:3, :3] = Rotation.from_rotvec(twist_c[3:] * dt).as_matrix()
    step[:3, 3] = twist_c[:3] * dt
    moved = base_T_camera @ step
    tcp_in_camera = np.linalg.inv(base_T_camera) @ np.append(tcp, 1.0)
    tcp_moved = (moved @ tcp_in_camera)[:3]
    assert np.allclose((tcp_moved - tcp) / dt, twist_b[:3], atol=1e-5)
    turn = Rotation.from_matrix(moved[:3, :3] @ base_T_camera[:3, :3].T).as_rotvec() / dt
    assert np.allclose(turn, twist_b[3:], atol=1e-5)


def test_sift_matches_recover_a_known_shift_and_refuse_an_unrelated_frame() -> None:
    target = blobs(0)
    frame = np.full_like(target, 90)
    frame[:, 12:] = target[:, :-12]  # the scene 12 px to the right
    frame[7:, :] = frame[:-7, :].copy()  # and 7 px down
    matcher = SiftMatcher(target)
    matches = matcher.match(frame)
    assert len(matches) >= 10
    assert np.allclose(matches.frame_px - matches.target_px, [12, 7], atol=1.0)
    assert len(matcher.match(np.full_like(target, 90))) == 0  # a blank frame: no match
    with pytest.raises(ValueError, match="keypoints"):
        SiftMatcher(np.full_like(target, 90))
