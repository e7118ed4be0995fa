"""The augmentation cone: every pose looks at the grasp point from inside the cone, at a
distance in range, turned about its optical axis so that the yaw varies; and a short tour."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from drivers.camera import D435I_640X480
from drivers.schema import validate
from drivers.spatial import so3_exp
from drivers.spec_error import SpecError
from tether.commands.vision_collect import demo_cone
from vision.cone import ConeSpec, cone_axis, order_for_travel, sample_camera_poses
from vision.figures import cone_figure
from vision.labels import grasp_yaw_rad, project_box, yaw_difference_rad

TARGET = np.array([0.55, 0.05, 0.12])
AXIS = np.array([-0.6, 0.0, 0.8])  # toward the robot and up
K = D435I_640X480.scaled(320, 240).matrix


def off_target_deg(poses: np.ndarray) -> np.ndarray:
    """Angle between each optical axis and the line from the camera to TARGET [deg]."""
    to_target = TARGET - poses[:, :3, 3]
    to_target /= np.linalg.norm(to_target, axis=1, keepdims=True)
    cos = np.einsum("ni,ni->n", poses[:, :3, 2], to_target)
    return np.asarray(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def test_poses_look_at_the_target_from_inside_the_cone() -> None:
    spec = ConeSpec(aim_jitter_deg=0.0)
    poses = sample_camera_poses(TARGET, AXIS, spec, 300, np.random.default_rng(0))
    assert poses.shape == (300, 4, 4)
    rot = poses[:, :3, :3]
    assert np.allclose(np.einsum("nji,njk->nik", rot, rot), np.eye(3), atol=1e-9)
    assert np.allclose(np.linalg.det(rot), 1.0)
    assert np.all(off_target_deg(poses) < 1e-4)
    offset = poses[:, :3, 3] - TARGET
    distance = np.linalg.norm(offset, axis=1)
    assert np.all((distance >= spec.distance_min_m) & (distance <= spec.distance_max_m))
    axis = AXIS / np.linalg.norm(AXIS)
    angle = np.degrees(np.arccos(offset @ axis / distance))
    assert np.all(angle <= spec.half_angle_deg + 1e-9)
    assert angle.max() > 0.8 * spec.half_angle_deg  # the cap is filled, not its centre alone


def test_aim_jitter_tips_the_axis_off_the_target_by_at_most_its_angle() -> None:
    spec = ConeSpec()
    poses = sample_camera_poses(TARGET, AXIS, spec, 300, np.random.default_rng(1))
    off = off_target_deg(poses)
    assert np.all(off <= spec.aim_jitter_deg + 1e-9)
    assert off.max() > 0.7 * spec.aim_jitter_deg


def test_the_grasp_stays_in_view_with_the_default_cone() -> None:
    grasp = np.eye(4)
    grasp[:3, :3] = so3_exp(np.array([0.0, np.pi - math.atan2(0.6, 0.8), 0.0]))
    grasp[:3, 3] = TARGET
    assert np.allclose(-grasp[:3, 2], AXIS / np.linalg.norm(AXIS))
    poses = sample_camera_poses(TARGET, AXIS, ConeSpec(), 200, np.random.default_rng(2))
    boxes = [project_box(grasp, pose, K, (320, 240), 0.03) for pose in poses]
    assert all(box is not None for box in boxes)


def test_roll_varies_the_yaw_over_its_whole_period() -> None:
    grasp = np.eye(4)
    grasp[:3, :3] = so3_exp(np.array([0.0, np.pi - math.atan2(0.6, 0.8), 0.0]))
    grasp[:3, 3] = TARGET

    def yaws(roll_deg: float) -> np.ndarray:
        spec = ConeSpec(roll_deg=roll_deg)
        poses = sample_camera_poses(TARGET, AXIS, spec, 400, np.random.default_rng(3))
        return np.array([grasp_yaw_rad(grasp, pose, K) for pose in poses])

    fixed, rolled = yaws(0.0), yaws(90.0)
    # Without roll the yaw moves only with the view's tilt; with ±90° it fills [-pi/2, pi/2).
    assert yaw_difference_rad(fixed, np.full_like(fixed, fixed[0])).max() < math.radians(35)
    counts, _ = np.histogram(rolled, bins=6, range=(-np.pi / 2, np.pi / 2))
    assert counts.min() > 0.5 * len(rolled) / 6


def test_zero_roll_on_the_axis_keeps_the_image_upright() -> None:
    spec = ConeSpec(half_angle_deg=0.0, roll_deg=0.0, aim_jitter_deg=0.0)
    horizontal = sample_camera_poses(TARGET, [-1, 0, 0], spec, 1, np.random.default_rng(0))[0]
    assert np.allclose(-horizontal[:3, 1], [0, 0, 1])  # image up is base up
    down = sample_camera_poses(TARGET, [0, 0, 1], spec, 1, np.random.default_rng(0))[0]
    assert np.allclose(down[:3, 2], [0, 0, -1]) and np.allclose(-down[:3, 1], [1, 0, 0])


def test_sampling_is_reproducible_and_checks_its_input() -> None:
    a = sample_camera_poses(TARGET, AXIS, ConeSpec(), 5, np.random.default_rng(7))
    b = sample_camera_poses(TARGET, AXIS, ConeSpec(), 5, np.random.default_rng(7))
    assert np.array_equal(a, b)
    with pytest.raises(ValueError, match="axis_base"):
        sample_camera_poses(TARGET, [0, 0, 0], ConeSpec(), 5, np.random.default_rng(0))
    with pytest.raises(ValueError, match="target_point_base"):
        sample_camera_poses([0, np.nan, 0], AXIS, ConeSpec(), 5, np.random.default_rng(0))


def test_cone_spec_names_a_bad_field() -> None:
    with pytest.raises(SpecError, match="distance_max_m"):
        validate(ConeSpec, {"distance_min_m": 0.4, "distance_max_m": 0.3}, SpecError)
    with pytest.raises(SpecError, match="half_angle_deg"):
        validate(ConeSpec, {"half_angle_deg": 95.0}, SpecError)
    with pytest.raises(SpecError, match="axis"):
        validate(ConeSpec, {"axis": "sideways"}, SpecError)


def test_cone_axis_choices() -> None:
    grasp = np.eye(4)
    grasp[:3, :3] = so3_exp(np.array([np.pi, 0.0, 0.0]))  # approach straight down
    grasp[:3, 3] = TARGET
    camera = np.eye(4)
    camera[:3, 3] = TARGET + np.array([-0.1, 0.0, 0.3])
    assert np.allclose(cone_axis(ConeSpec(axis="approach"), grasp), [0, 0, 1])
    assert ConeSpec().axis == "approach"
    toward = cone_axis(ConeSpec(axis="demonstration"), grasp, camera)
    assert np.allclose(toward, np.array([-0.1, 0.0, 0.3]) / math.hypot(0.1, 0.3))
    with pytest.raises(ValueError, match="base_T_camera_demo"):
        cone_axis(ConeSpec(axis="demonstration"), grasp)


def test_travel_order_is_a_permutation_shorter_than_the_sampled_order(tmp_path: Path) -> None:
    poses = sample_camera_poses(TARGET, AXIS, ConeSpec(), 200, np.random.default_rng(4))
    order = order_for_travel(poses, start=5)
    assert order[0] == 5 and sorted(order.tolist()) == list(range(200))

    def travel_m(sequence: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(poses[sequence, :3, 3], axis=0), axis=1).sum())

    assert travel_m(order) < 0.5 * travel_m(np.arange(200))
    assert order_for_travel(poses[:0]).shape == (0,)
    out = cone_figure(poses, TARGET, tmp_path / "cone.png")
    assert out.stat().st_size > 10_000


def test_the_collection_s_zero_roll_is_the_demonstrated_view_s() -> None:
    # A drawer's upright handle: the closing axis nearly vertical, so the wrist camera's image
    # (its x along the closing axis) is a quarter turn from upright. Views at zero roll must
    # keep that, not turn upright.
    grasp = np.eye(4)
    grasp[:3, :3] = so3_exp(np.array([0.0, math.radians(130.0), 0.0])) @ so3_exp(
        np.array([0.0, 0.0, math.radians(90.0)])
    )
    grasp[:3, 3] = TARGET
    tcp_T_camera = np.eye(4)
    tcp_T_camera[:3, :3] = so3_exp(np.array([0.0, 0.0, math.radians(90.0)]))
    tcp_T_camera[:3, 3] = [0.05, 0.0, -0.1]
    demo = SimpleNamespace(base_T_tcp_grasp=grasp, tcp_T_camera=tcp_T_camera)
    cone = demo_cone(demo, 0.0, 0.0).model_copy(update={"aim_jitter_deg": 0.0})  # type: ignore[arg-type]
    upright = ConeSpec(roll_deg=0.0, half_angle_deg=0.0, aim_jitter_deg=0.0)
    axis = cone_axis(cone, grasp)
    (view,) = sample_camera_poses(TARGET, axis, cone, 1, np.random.default_rng(0))
    demonstrated_up = -(grasp @ tcp_T_camera)[:3, 1]
    seen_up = -view[:3, 1]
    across = demonstrated_up - (demonstrated_up @ view[:3, 2]) * view[:3, 2]
    assert seen_up @ across / np.linalg.norm(across) > math.cos(math.radians(5.0))
    (turned,) = sample_camera_poses(TARGET, axis, upright, 1, np.random.default_rng(0))
    assert abs(-turned[:3, 1] @ across) / np.linalg.norm(across) < 0.1  # a quarter turn off
