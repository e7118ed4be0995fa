"""From a detection to a grasp pose: the offset calibrated on demonstration views, then the
grasp recovered from a new view's label box, yaw and depth; and depth holes give no pose."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.vision.plane_scene import DOWN, K, camera_looking_at, demo_views, grasp_at, view
from vision.grasp_target import (
    DemoView,
    calibrate_offset,
    centre_depth_m,
    grasp_pose,
    grasp_rotation,
    grasp_turn,
)
from vision.labels import Box


def test_a_grasp_is_recovered_from_a_new_view_within_millimetres() -> None:
    offset = calibrate_offset(demo_views(12))
    assert offset.images == 12
    for turn in (-50.0, 35.0):  # the mechanism turned since the demonstration
        truth = grasp_at(turn)
        camera = camera_looking_at(truth, 15.0, 40.0, 30.0)
        box, yaw, depth = view(truth, camera)
        pose = grasp_pose(box, yaw, depth, K, camera, DOWN, offset, closing_hint_base=truth[:3, 1])
        assert pose is not None
        assert np.linalg.norm(pose[:3, 3] - truth[:3, 3]) < 0.002
        angle = math.degrees(math.acos(np.clip(pose[:3, 1] @ truth[:3, 1], -1, 1)))
        assert angle < 0.5
        assert np.allclose(pose[:3, 2], DOWN)


def test_the_closing_axis_follows_the_hint_of_the_two_it_could_be() -> None:
    grasp = grasp_at(10.0)
    camera = camera_looking_at(grasp, 0.0, 0.0, 0.0)
    _, yaw, _ = view(grasp, camera)
    point = np.array([0.0, 0.0, 0.3])
    one = grasp_rotation(yaw, point, K, camera, DOWN, closing_hint_base=grasp[:3, 1])
    other = grasp_rotation(yaw, point, K, camera, DOWN, closing_hint_base=-grasp[:3, 1])
    assert np.allclose(one[:, 1], -other[:, 1])
    assert np.allclose(np.linalg.det(one), 1.0) and np.allclose(one.T @ one, np.eye(3))


def test_a_hole_at_the_centre_gives_no_depth_and_no_pose() -> None:
    grasp = grasp_at(0.0)
    camera = camera_looking_at(grasp, 10.0, 0.0, 0.0)
    box, yaw, depth = view(grasp, camera)
    assert centre_depth_m(depth, box) == pytest.approx(np.median(depth[117:124, 157:164]), abs=0.01)
    cu, cv = int((box.x_min + box.x_max) / 2), int((box.y_min + box.y_max) / 2)
    holed = depth.copy()
    holed[cv - 4 : cv + 5, cu - 4 : cu + 5] = np.nan
    assert centre_depth_m(holed, box) is None
    other = camera_looking_at(grasp, 15.0, 90.0, 0.0)
    other_box, _, other_depth = view(grasp, other)
    offset = calibrate_offset(
        [DemoView(box, depth, K, camera, grasp), DemoView(other_box, other_depth, K, other, grasp)]
    )
    assert grasp_pose(box, yaw, holed, K, camera, DOWN, offset) is None
    blind = np.full_like(depth, np.nan)
    with pytest.raises(ValueError, match="depth"):
        calibrate_offset(
            [DemoView(box, blind, K, camera, grasp), DemoView(other_box, blind, K, other, grasp)]
        )
    with pytest.raises(ValueError, match="at least 2"):
        calibrate_offset([DemoView(box, depth, K, camera, grasp)])


@pytest.mark.parametrize("turn_deg", [0.0, 25.0, -30.0, 80.0])
def test_the_turn_between_two_grasps_is_the_mechanisms_modulo_half_a_turn(
    turn_deg: float,
) -> None:
    demonstrated, found = grasp_at(10.0), grasp_at(10.0 + turn_deg)
    flipped = found.copy()
    flipped[:3, :2] *= -1.0  # the same grasp, the closing axis the other way
    for grasp in (found, flipped):
        turn = grasp_turn(demonstrated, grasp)
        assert np.allclose(turn @ demonstrated[:3, 1], found[:3, 1], atol=1e-9) or np.allclose(
            turn @ demonstrated[:3, 1], -found[:3, 1], atol=1e-9
        )
        angle = math.degrees(math.acos(np.clip((np.trace(turn) - 1) / 2, -1, 1)))
        assert angle == pytest.approx(abs(turn_deg), abs=1e-6)
        assert np.allclose(turn @ DOWN, DOWN)  # about the approach


def test_the_depth_at_a_box_s_centre_is_the_nearest_surface_there() -> None:
    # A drawer handle's end under the box's centre: the handle 20 cm away on the left half
    # of the window, the drawer's front 16 cm behind it on the right.
    depth = np.full((240, 320), 0.36)
    depth[:, :160] = 0.20
    box = Box(150.0, 110.0, 172.0, 130.0)  # centre (161, 120): the window straddles the edge
    assert centre_depth_m(depth, box) == pytest.approx(0.20)
    depth[:, :160] = 0.0  # the handle's pixels a hole: only the front is left
    assert centre_depth_m(depth, box) == pytest.approx(0.36)
