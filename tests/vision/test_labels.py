"""The grasp labels: yaw wrapping, boxes of known poses, and the projected box and yaw against
MuJoCo's rendering of the rig's own fingers (which proves K, the optical frame and the pixel
convention agree with the sim's camera)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from drivers.camera import D435I_640X480
from drivers.panda.kinematics import HAND_TCP_OFFSET_M
from drivers.panda.shape import FINGER_BASE_M, FINGER_CENTER_M, FINGER_HALF_M, PALM_HALF_M
from drivers.spatial import so3_exp
from sim.rig.names import RigNames
from sim.rig.scene import build_rig_spec
from sim.rig.transforms import quat_wxyz_from_matrix
from vision.cone import ConeSpec, sample_camera_poses
from vision.labels import (
    Box,
    grasp_yaw_rad,
    gripper_volume_points,
    project_box,
    wrap_yaw_rad,
    yaw_difference_rad,
)

INTRINSICS = D435I_640X480.scaled(320, 240)
K = INTRINSICS.matrix
SIZE = (INTRINSICS.width, INTRINSICS.height)
WIDTH_M = 0.03


def pose(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = rotation
    out[:3, 3] = position
    return out


def camera_behind_tcp(base_T_tcp: np.ndarray, distance_m: float) -> np.ndarray:
    """A camera with the TCP's axes, ``distance_m`` back along its approach: it looks at the
    grasp point along TCP z, TCP x right and TCP y down in the image."""
    return pose(base_T_tcp[:3, :3], base_T_tcp[:3, 3] - distance_m * base_T_tcp[:3, 2])


# -- yaw -------------------------------------------------------------------------------------


def test_wrap_yaw_is_pi_periodic_in_half_open_range() -> None:
    angles = np.linspace(-10, 10, 2001)
    wrapped = wrap_yaw_rad(angles)
    assert np.all(wrapped >= -np.pi / 2) and np.all(wrapped < np.pi / 2)
    assert np.allclose(np.sin(2 * wrapped), np.sin(2 * angles))  # same line
    assert wrap_yaw_rad(np.pi / 2) == pytest.approx(-np.pi / 2)
    assert wrap_yaw_rad(-np.pi / 2) == pytest.approx(-np.pi / 2)
    assert wrap_yaw_rad(-np.pi / 2 - 1e-17) < np.pi / 2  # rounding stays in range
    assert wrap_yaw_rad(0.3 + 3 * np.pi) == pytest.approx(0.3)


def test_yaw_difference_is_the_smallest_pi_periodic_gap() -> None:
    assert yaw_difference_rad(0.1, 0.1 + np.pi) == pytest.approx(0.0, abs=1e-12)
    assert yaw_difference_rad(np.pi / 2 - 0.05, -np.pi / 2 + 0.05) == pytest.approx(0.1)
    assert yaw_difference_rad(0.0, np.pi / 2) == pytest.approx(np.pi / 2)
    rng = np.random.default_rng(0)
    a, b = rng.uniform(-9, 9, 500), rng.uniform(-9, 9, 500)
    d = yaw_difference_rad(a, b)
    assert np.all((d >= 0) & (d <= np.pi / 2 + 1e-12))
    assert np.allclose(d, yaw_difference_rad(b, a))


def test_yaw_of_a_camera_along_the_approach_follows_the_grasp_turn() -> None:
    for turn in np.linspace(-3, 3, 13):
        grasp = pose(so3_exp([0.0, 0.0, turn]), np.array([0.5, 0.1, 0.2]))
        camera = camera_behind_tcp(pose(np.eye(3), grasp[:3, 3]), 0.3)
        # TCP y turned by `turn` about the line of sight: (-sin, cos) in (u, v).
        expected = wrap_yaw_rad(np.pi / 2 + turn)
        assert yaw_difference_rad(grasp_yaw_rad(grasp, camera, K), expected) < 1e-9


def test_yaw_is_the_same_for_the_gripper_turned_by_pi() -> None:
    rng = np.random.default_rng(1)
    grasp = pose(so3_exp([0.2, -0.1, 0.4]), np.array([0.5, 0.0, 0.1]))
    axis = -grasp[:3, 2]
    for camera in sample_camera_poses(grasp[:3, 3], axis, ConeSpec(), 20, rng):
        flipped = grasp.copy()
        flipped[:3, :3] = grasp[:3, :3] @ so3_exp([0.0, 0.0, np.pi])
        a, b = grasp_yaw_rad(grasp, camera, K), grasp_yaw_rad(flipped, camera, K)
        assert -np.pi / 2 <= a < np.pi / 2
        assert yaw_difference_rad(a, b) < 1e-9


def test_yaw_refuses_a_grasp_behind_the_camera() -> None:
    grasp = pose(np.eye(3), np.zeros(3))
    camera = pose(np.eye(3), np.array([0.0, 0.0, 0.3]))  # looks along +z, away from it
    with pytest.raises(ValueError, match="not in front of the camera"):
        grasp_yaw_rad(grasp, camera, K)


# -- the volume and its box --------------------------------------------------------------------


def test_volume_is_the_fingers_at_the_opening_and_optionally_the_palm() -> None:
    fingers = gripper_volume_points(WIDTH_M)
    assert fingers.shape == (16, 3)
    outer_y = WIDTH_M / 2 + FINGER_CENTER_M[1] + FINGER_HALF_M[1]
    assert np.max(fingers[:, 1]) == pytest.approx(outer_y)
    assert np.min(fingers[:, 1]) == pytest.approx(-outer_y)
    assert np.min(fingers[:, 2]) == pytest.approx(FINGER_BASE_M - HAND_TCP_OFFSET_M)
    assert np.max(fingers[:, 2]) < 0  # the finger boxes end short of the TCP
    with_palm = gripper_volume_points(WIDTH_M, include_palm=True)
    assert with_palm.shape == (24, 3)
    assert np.max(with_palm[:, 1]) == pytest.approx(PALM_HALF_M[1])
    with pytest.raises(ValueError, match="width_m"):
        gripper_volume_points(0.2)


def test_box_of_a_camera_on_the_approach_axis() -> None:
    grasp = pose(np.eye(3), np.array([0.4, 0.0, 0.1]))
    distance = 0.3
    box = project_box(grasp, camera_behind_tcp(grasp, distance), K, SIZE, WIDTH_M)
    assert box is not None
    # The fingers' near face is the widest: z = distance + (finger base - TCP offset).
    near_z = distance + FINGER_BASE_M - HAND_TCP_OFFSET_M
    half_u = INTRINSICS.fx * FINGER_HALF_M[0] / near_z
    half_v = INTRINSICS.fy * (WIDTH_M / 2 + FINGER_CENTER_M[1] + FINGER_HALF_M[1]) / near_z
    cu, cv = INTRINSICS.cx + 0.5, INTRINSICS.cy + 0.5  # continuous convention
    assert box.xyxy == pytest.approx((cu - half_u, cv - half_v, cu + half_u, cv + half_v))
    assert box.center == pytest.approx((160.0, 120.0))
    assert box.xywh[2:] == pytest.approx((2 * half_u, 2 * half_v))
    assert box.area == pytest.approx(4 * half_u * half_v)


def test_box_is_none_behind_the_camera_or_out_of_view() -> None:
    grasp = pose(np.eye(3), np.array([0.4, 0.0, 0.1]))
    camera = camera_behind_tcp(grasp, 0.3)
    behind = camera.copy()
    behind[:3, :3] = camera[:3, :3] @ so3_exp([np.pi, 0.0, 0.0])  # looks the other way
    assert project_box(grasp, behind, K, SIZE, WIDTH_M) is None
    inside = camera_behind_tcp(grasp, 0.03)  # the camera among the fingers
    assert project_box(grasp, inside, K, SIZE, WIDTH_M) is None
    aside = camera.copy()
    aside[:3, :3] = camera[:3, :3] @ so3_exp([0.0, 0.8, 0.0])  # grasp 46° off the axis
    assert project_box(grasp, aside, K, SIZE, WIDTH_M) is None


def test_box_is_clipped_and_dropped_by_the_visible_share() -> None:
    grasp = pose(np.eye(3), np.array([0.4, 0.0, 0.1]))
    camera = camera_behind_tcp(grasp, 0.3)
    full = project_box(grasp, camera, K, SIZE, WIDTH_M)
    assert full is not None
    # Shift the principal point so the box's centre sits a quarter of its width beyond the
    # right edge: 75 % of it is outside.
    shifted = K.copy()
    shifted[0, 2] += SIZE[0] - full.center[0] + 0.25 * full.xywh[2]
    assert project_box(grasp, camera, shifted, SIZE, WIDTH_M) is None
    clipped = project_box(grasp, camera, shifted, SIZE, WIDTH_M, min_visible_fraction=0.2)
    assert clipped is not None
    assert clipped.x_max == SIZE[0]
    assert clipped.xywh[2] == pytest.approx(0.25 * full.xywh[2])


def test_box_rejects_bad_input_by_name() -> None:
    grasp = pose(np.eye(3), np.zeros(3))
    with pytest.raises(ValueError, match="base_T_camera"):
        project_box(grasp, np.eye(3), K, SIZE, WIDTH_M)
    with pytest.raises(ValueError, match="camera_matrix"):
        project_box(grasp, camera_behind_tcp(grasp, 0.3), np.eye(4), SIZE, WIDTH_M)
    with pytest.raises(ValueError, match="max below min"):
        Box(10.0, 0.0, 5.0, 1.0)


# -- against MuJoCo's camera -------------------------------------------------------------------

LABEL_GROUP = 5  # the geoms a segmentation draws, alone


Rig = tuple[mujoco.MjModel, mujoco.MjData, dict[str, list[int]]]


@pytest.fixture(scope="module")
def rig() -> Rig:
    """The rig with a free world camera, the arm at a ready posture and the hand open to
    WIDTH_M, and the geom ids of the finger boxes and the palm."""
    spec = build_rig_spec()
    spec.worldbody.add_camera(name="probe", fovy=INTRINSICS_FOVY_DEG)
    model = spec.compile()
    data = mujoco.MjData(model)
    for name, q in zip(RigNames.ARM_JOINTS, (0.0, -0.5, 0.0, -2.2, 0.0, 1.9, 0.785), strict=True):
        data.qpos[model.joint(name).qposadr[0]] = q
    for name in RigNames.FINGER_JOINTS:
        data.qpos[model.joint(name).qposadr[0]] = WIDTH_M / 2
    mujoco.mj_kinematics(model, data)
    parts: dict[str, list[int]] = {"left": [], "right": [], "palm": []}
    fingers = [model.body(name).id for name in RigNames.FINGERS]
    hand = model.body(RigNames.HAND).id
    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        size = model.geom_size[g]
        if model.geom_bodyid[g] in fingers and np.allclose(size, FINGER_HALF_M):
            side = "left" if model.geom_bodyid[g] == fingers[0] else "right"
            parts[side].append(g)
        elif model.geom_bodyid[g] == hand and np.allclose(size, PALM_HALF_M):
            parts["palm"].append(g)
    assert all(len(v) == 1 for v in parts.values()), parts
    return model, data, parts


INTRINSICS_FOVY_DEG = math.degrees(2 * math.atan(INTRINSICS.height / 2 / INTRINSICS.fy))


def tcp_pose(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    site = model.site(RigNames.EE_SITE).id
    return pose(data.site_xmat[site].reshape(3, 3), data.site_xpos[site])


def render_ids(
    model: mujoco.MjModel, data: mujoco.MjData, base_T_camera: np.ndarray, shown: list[int]
) -> np.ndarray:
    """The geom id seen at each pixel (H, W), -1 for none, from a camera at ``base_T_camera``
    (optical frame), with only the geoms ``shown`` drawn (seen from the cone, the palm hides
    the fingers)."""
    cam = model.camera("probe").id
    model.cam_pos[cam] = base_T_camera[:3, 3]
    # MuJoCo's camera looks along -z with y up: the optical frame turned by pi about x.
    model.cam_quat[cam] = quat_wxyz_from_matrix(base_T_camera[:3, :3] @ np.diag([1, -1, -1]))
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)  # cameras' poses: mj_kinematics leaves them
    option = mujoco.MjvOption()
    option.geomgroup[:] = 0
    option.geomgroup[LABEL_GROUP] = 1
    option.sitegroup[:] = 0  # the TCP's site would hide a finger's corner
    groups = model.geom_group.copy()
    model.geom_group[shown] = LABEL_GROUP
    try:
        with mujoco.Renderer(model, INTRINSICS.height, INTRINSICS.width) as renderer:
            renderer.enable_segmentation_rendering()
            renderer.update_scene(data, camera=cam, scene_option=option)
            seg = renderer.render()
    finally:
        model.geom_group[:] = groups
    return np.where(seg[:, :, 1] == mujoco.mjtObj.mjOBJ_GEOM, seg[:, :, 0], -1)


def pixel_box(mask: np.ndarray) -> tuple[float, float, float, float]:
    """The continuous-convention box of a pixel mask: column i covers [i, i + 1)."""
    rows, cols = np.nonzero(mask)
    return (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_projected_box_and_yaw_match_the_rendered_fingers(rig: Rig, seed: int) -> None:
    model, data, parts = rig
    grasp = tcp_pose(model, data)
    spec = ConeSpec(distance_min_m=0.25, distance_max_m=0.35)
    camera = sample_camera_poses(grasp[:3, 3], -grasp[:3, 2], spec, 1, np.random.default_rng(seed))[
        0
    ]
    ids = render_ids(model, data, camera, parts["left"] + parts["right"])
    fingers = np.isin(ids, parts["left"] + parts["right"])
    assert fingers.sum() > 200, "the fingers should fill part of the image"
    box = project_box(grasp, camera, K, SIZE, WIDTH_M)
    assert box is not None
    assert box.xyxy == pytest.approx(pixel_box(fingers), abs=1.5)
    # The line from the right finger's pixels to the left's runs along TCP y.
    left = np.argwhere(np.isin(ids, parts["left"])).mean(axis=0)  # (row, col)
    right = np.argwhere(np.isin(ids, parts["right"])).mean(axis=0)
    seen = math.atan2(left[0] - right[0], left[1] - right[1])
    assert yaw_difference_rad(grasp_yaw_rad(grasp, camera, K), seen) < math.radians(3)


def test_projected_box_with_palm_matches_the_rendered_hand(rig: Rig) -> None:
    model, data, parts = rig
    grasp = tcp_pose(model, data)
    spec = ConeSpec(distance_min_m=0.5, distance_max_m=0.5, roll_deg=30)
    camera = sample_camera_poses(grasp[:3, 3], -grasp[:3, 2], spec, 1, np.random.default_rng(3))[0]
    ids = render_ids(model, data, camera, parts["left"] + parts["right"] + parts["palm"])
    box = project_box(grasp, camera, K, SIZE, WIDTH_M, include_palm=True)
    assert box is not None
    assert box.xyxy == pytest.approx(pixel_box(ids >= 0), abs=1.5)
