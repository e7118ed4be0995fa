"""The SIFT-IBVS baseline's law (``vision.sift_servo.SiftLaw``) on synthetic frames: it
servos to the demonstration's view nearest the pre-grasp standoff, moves the camera the way
that brings the matched features home, holds and then gives up without matches that have
depth, and, converged, takes the grasp the demonstration shows from that view."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drivers.spatial import pose_error
from tests.vision.textures import blobs
from vision.camera_feed import CameraFrame
from vision.grasp_demo import DemoFrame, GraspDemonstration
from vision.ibvs import interaction_matrix, normalized_points
from vision.servo_law import ServoStatus
from vision.sift_servo import SiftLaw, SiftServoConfig

K = np.array([[300.0, 0.0, 160.0], [0.0, 300.0, 120.0], [0.0, 0.0, 1.0]])
#: The textured plane's distance from every camera pose the test uses [m].
PLANE_DEPTH_M = 0.3


def _texture(seed: int) -> np.ndarray:
    """``textures.blobs`` as RGB."""
    return np.repeat(blobs(seed)[:, :, None], 3, axis=2)


def _at(z_m: float) -> np.ndarray:
    """A pose (4, 4) with the base's axes at (0, 0, ``z_m``): the camera looks along +z."""
    pose = np.eye(4)
    pose[2, 3] = z_m
    return pose


def _depth(value_m: float = PLANE_DEPTH_M) -> np.ndarray:
    return np.full((240, 320), value_m, np.float32)


def _demo() -> GraspDemonstration:
    """Three approach frames, each of its own texture, 0.30, 0.16 and 0.05 m back from a
    grasp at z = 0.35 m; the camera sits on the TCP (``tcp_T_camera`` the identity)."""
    grasp = _at(0.35)
    frames = [
        DemoFrame(i, _texture(10 + i), _depth(), _at(0.35 - back))
        for i, back in enumerate((0.30, 0.16, 0.05))
    ]
    return GraspDemonstration(
        path=Path("synthetic.mcap"),
        base_T_tcp_grasp=grasp,
        grasp_width_m=0.02,
        grasp_time_s=1.0,
        tcp_T_camera=np.eye(4),
        camera_matrix=K,
        image_size_wh=(320, 240),
        frames=frames,
        metadata={},
    )


def _frame(color: np.ndarray, depth: np.ndarray | None = None) -> CameraFrame:
    return CameraFrame(color, _depth() if depth is None else depth, K, "camera", 0, 0)


def _shifted(image: np.ndarray, right_px: int) -> np.ndarray:
    """The image with its scene ``right_px`` to the right, the strip uncovered left grey."""
    out = np.full_like(image, 90)
    out[:, right_px:] = image[:, :-right_px]
    return out


def test_the_target_is_the_demonstrated_view_nearest_the_standoff() -> None:
    demo = _demo()
    law = SiftLaw(demo)  # standoff 0.15 m: the second frame, 0.16 m back
    assert np.allclose(law.relative_grasp, _at(0.16))
    seen = law.step(0.0, _at(0.19), _frame(demo.frames[1].color), _at(0.19))
    assert seen.status is ServoStatus.TRACKING
    other = law.step(0.1, _at(0.19), _frame(demo.frames[0].color), _at(0.19))
    assert other.status is ServoStatus.NO_DETECTION  # the far view is not the target
    assert not other.twist.any()


def test_the_twist_brings_the_matched_features_home() -> None:
    demo = _demo()
    law = SiftLaw(demo, SiftServoConfig(gain_per_s=0.8))
    camera = _at(0.19)
    step = law.step(0.0, camera, _frame(_shifted(demo.frames[1].color, 12)), camera)
    assert step.status is ServoStatus.TRACKING
    assert step.goal is None  # no grasp until converged
    # The scene sits right of its goal: the camera goes right (and turns the same way).
    assert step.twist[0] > 0 and abs(step.twist[1]) < 0.2 * step.twist[0]
    # Predicted through the interaction matrix, every feature moves toward its goal: the
    # camera's frame is the base's here, and the TCP is the camera.
    matches = law.matcher.match(_shifted(demo.frames[1].color, 12))
    xy = normalized_points(matches.frame_px, K)
    velocity = interaction_matrix(xy, PLANE_DEPTH_M) @ step.twist
    error = (xy - normalized_points(matches.target_px, K)).reshape(-1)
    assert float(velocity @ error) < 0
    assert np.linalg.norm(step.twist[:3]) <= law.config.caps.max_speed_m_s + 1e-12


def test_it_holds_without_depth_then_backs_off_and_gives_up_after_its_patience() -> None:
    demo = _demo()
    law = SiftLaw(demo, SiftServoConfig(give_up_s=1.0))
    camera = _at(0.19)
    no_depth = _frame(demo.frames[1].color, np.full((240, 320), np.nan, np.float32))
    held = [law.step(t, camera, no_depth, camera) for t in (0.0, 0.3, 0.5)]
    assert {s.status for s in held} == {ServoStatus.NO_DETECTION}
    assert all(not s.twist.any() for s in held)
    searching = law.step(0.9, camera, no_depth, camera)  # past search_after_s (0.6 s)
    assert searching.status is ServoStatus.SEARCHING
    speed = law.config.caps.search_speed_m_s
    assert np.allclose(searching.twist, [0.0, 0.0, -speed, 0.0, 0.0, 0.0])  # back along z
    assert law.step(1.1, camera, None, None).status is ServoStatus.GAVE_UP
    # A frame it can act on ends the run of holds, and patience starts anew.
    law.step(1.2, camera, _frame(demo.frames[1].color), camera)
    assert law.step(1.3, camera, None, None).status is ServoStatus.CAMERA_SILENT


def test_converged_it_takes_the_grasp_the_demonstration_shows_from_its_view() -> None:
    demo = _demo()
    law = SiftLaw(demo, SiftServoConfig(settle_frames=3))
    tcp = _at(0.19)
    tcp[:3, 3] += (0.02, -0.01, 0.0)  # the scene itself moved: the same offset applies
    statuses = [law.step(0.1 * i, tcp, _frame(demo.frames[1].color), tcp).status for i in range(3)]
    assert statuses == [ServoStatus.TRACKING, ServoStatus.TRACKING, ServoStatus.REACHED]
    assert law.goal is not None
    assert np.allclose(pose_error(law.goal, tcp @ _at(0.16)), 0.0)


def test_a_demonstration_without_texture_is_refused() -> None:
    demo = _demo()
    for frame in demo.frames:
        frame.color[:] = 90
    with pytest.raises(ValueError, match="keypoints"):
        SiftLaw(demo)
