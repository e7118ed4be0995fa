"""The grasp servo's law on synthetic detections: it reaches the pre-grasp pose of a grasp
it sees, follows the mechanism when it moves, and holds (then gives up) without a detection,
depth or frame, never moving its goal on a guess."""

from __future__ import annotations

import numpy as np
import pytest

from drivers.spatial import pose_error, so3_exp
from tests.vision.plane_scene import DOWN, K, demo_views, depth_image, grasp_at, label
from vision.evaluation import ImageDetections
from vision.grasp_target import calibrate_offset
from vision.servo_law import GraspServo, ServoConfig, ServoStatus, standoff, twist_toward

#: The wrist camera on the hand: 12 cm back along the approach, 5 cm to the side.
TCP_T_CAMERA = np.eye(4)
TCP_T_CAMERA[:3, 3] = [0.05, 0.0, -0.12]
DT_S = 1.0 / 15.0  # camera rate


def _detections(grasp: np.ndarray, camera: np.ndarray) -> ImageDetections:
    seen = label(grasp, camera)
    if seen is None:
        return ImageDetections.empty()
    box, yaw = seen
    return ImageDetections(np.array([box.xyxy]), np.array([0.9]), np.array([yaw]))


def _integrate(tcp: np.ndarray, twist: np.ndarray) -> np.ndarray:
    moved = tcp.copy()
    moved[:3, 3] += twist[:3] * DT_S
    moved[:3, :3] = so3_exp(twist[3:] * DT_S) @ tcp[:3, :3]
    return moved


def _start(truth: np.ndarray) -> np.ndarray:
    tcp = standoff(truth, 0.10)
    tcp[:3, 3] += [0.05, -0.04, 0.06]
    tcp[:3, :3] = so3_exp([0.0, 0.0, 0.4]) @ tcp[:3, :3]
    return tcp


def test_the_servo_reaches_the_pregrasp_and_follows_a_moved_mechanism() -> None:
    servo = GraspServo(calibrate_offset(demo_views(12)), DOWN)
    truth = grasp_at(-30.0)
    tcp = _start(truth)
    statuses = []
    for i in range(int(20 / DT_S)):
        if i == int(1 / DT_S):
            truth = grasp_at(-10.0, (0.64, 0.0))  # the lock moved: 4.5 cm, 20°
        camera = tcp @ TCP_T_CAMERA
        step = servo.step(i * DT_S, tcp, camera, K, _detections(truth, camera), depth_image(camera))
        statuses.append(step.status)
        assert np.linalg.norm(step.twist[:3]) <= servo.config.max_speed_m_s + 1e-12
        assert np.linalg.norm(step.twist[3:]) <= servo.config.max_turn_rad_s + 1e-12
        if step.status is ServoStatus.REACHED:
            break
        tcp = _integrate(tcp, step.twist)
    assert statuses[-1] is ServoStatus.REACHED and len(statuses) * DT_S > 1.0
    assert set(statuses) == {ServoStatus.TRACKING, ServoStatus.REACHED}
    error = pose_error(standoff(truth, servo.config.standoff_m), tcp)
    assert np.linalg.norm(error[:3]) < 0.006 and np.linalg.norm(error[3:]) < 0.04


def test_without_a_detection_depth_or_frame_it_holds_then_gives_up() -> None:
    config = ServoConfig(give_up_s=1.0, search=False)
    servo = GraspServo(calibrate_offset(demo_views(12)), DOWN, config)
    truth = grasp_at(0.0)
    tcp = _start(truth)
    camera = tcp @ TCP_T_CAMERA
    first = servo.step(0.0, tcp, camera, K, _detections(truth, camera), depth_image(camera))
    assert first.status is ServoStatus.TRACKING and np.linalg.norm(first.twist) > 0
    assert first.goal is not None
    goal = first.goal.copy()
    nothing = ImageDetections.empty()
    weak = _detections(truth, camera)
    weak = ImageDetections(weak.boxes, np.array([0.2]), weak.yaws_rad)
    holed = np.full_like(depth_image(camera), np.nan)
    frames = [
        (0.1, nothing, depth_image(camera), ServoStatus.NO_DETECTION),
        (0.3, weak, depth_image(camera), ServoStatus.NO_DETECTION),
        (0.5, _detections(truth, camera), holed, ServoStatus.NO_DEPTH),
        (0.8, None, None, ServoStatus.CAMERA_SILENT),
        (1.2, nothing, depth_image(camera), ServoStatus.GAVE_UP),  # held 1.1 s > 1.0 s
    ]
    for now, detections, depth, expected in frames:
        step = servo.step(now, tcp, camera, K, detections, depth)
        assert step.status is expected
        assert np.array_equal(step.twist, np.zeros(6))
        assert step.goal is not None and np.array_equal(step.goal, goal)  # a hold keeps it
    again = servo.step(1.3, tcp, camera, K, _detections(truth, camera), depth_image(camera))
    assert again.status is ServoStatus.TRACKING  # a detection ends the hold


def _search(
    servo: GraspServo, tcp: np.ndarray, start_s: float, seconds: float
) -> tuple[np.ndarray, list[ServoStatus], list[float]]:
    """Frames that show nothing for ``seconds``: the hand where the twists take it, the
    statuses, and how far back along the approach from the grasp it was at each [m]."""
    config = servo.config
    nothing = ImageDetections.empty()
    statuses, backs = [], []
    for i in range(int(seconds / DT_S)):
        now = start_s + i * DT_S
        camera = tcp @ TCP_T_CAMERA
        step = servo.step(now, tcp, camera, K, nothing, depth_image(camera))
        statuses.append(step.status)
        assert np.linalg.norm(step.twist[:3]) <= config.search_speed_m_s + 1e-12
        assert np.linalg.norm(step.twist[3:]) <= config.search_turn_rad_s + 1e-12
        if step.status is ServoStatus.SEARCHING:
            assert now - start_s >= config.search_after_s - 1e-9
        else:
            assert step.status is ServoStatus.NO_DETECTION and not step.twist.any()
        tcp = _integrate(tcp, step.twist)
        backs.append(-float((tcp[:3, 3] - grasp_at(0.0)[:3, 3]) @ DOWN))
    return tcp, statuses, backs


def test_finding_nothing_it_searches_from_further_back_along_the_known_grasp() -> None:
    config = ServoConfig(give_up_s=12.0, search_after_s=0.5, search_back_m=0.06)
    servo = GraspServo(calibrate_offset(demo_views(12)), DOWN, config)
    truth = grasp_at(0.0)
    tcp = _start(truth)
    camera = tcp @ TCP_T_CAMERA
    goal = servo.step(0.0, tcp, camera, K, _detections(truth, camera), depth_image(camera)).goal
    assert goal is not None
    tcp, statuses, backs = _search(servo, tcp, DT_S, 10.0)
    assert servo.goal is not None and np.array_equal(servo.goal, goal)  # kept, not guessed
    assert ServoStatus.SEARCHING in statuses
    # It ends at the goal backed off past the pre-grasp, looking down the approach, and
    # was never nearer the grasp than where it began (16 cm back).
    search = standoff(goal, config.standoff_m + config.search_back_m)
    error = pose_error(search, tcp)
    assert np.linalg.norm(error[:3]) < 0.003 and np.linalg.norm(error[3:]) < 0.01
    assert min(backs) >= 0.16 - 0.002
    # A silent camera does not search; patience runs out all the same.
    assert servo.step(10.5, tcp, None).status is ServoStatus.CAMERA_SILENT
    assert servo.step(12.1, tcp, None).status is ServoStatus.GAVE_UP
    # A detection ends the search.
    camera = tcp @ TCP_T_CAMERA
    seen = servo.step(12.2, tcp, camera, K, _detections(truth, camera), depth_image(camera))
    assert seen.status is ServoStatus.TRACKING


def test_before_any_detection_it_searches_from_the_demonstrated_grasp_if_it_has_one() -> None:
    config = ServoConfig(give_up_s=12.0, search_after_s=0.5)
    shown = grasp_at(-30.0)
    tcp = _start(grasp_at(0.0))
    blind = GraspServo(calibrate_offset(demo_views(12)), DOWN, config)
    held, statuses, _ = _search(blind, tcp, 0.0, 2.0)
    assert set(statuses) == {ServoStatus.NO_DETECTION} and np.array_equal(held, tcp)
    prior = GraspServo(calibrate_offset(demo_views(12)), DOWN, config, prior_grasp=shown)
    searched, statuses, _ = _search(prior, tcp, 0.0, 10.0)
    assert prior.goal is None  # the prior is searched from, never taken for a detection
    error = pose_error(standoff(shown, config.standoff_m + config.search_back_m), searched)
    assert np.linalg.norm(error[:3]) < 0.003 and np.linalg.norm(error[3:]) < 0.01


def test_a_search_from_the_goal_that_finds_nothing_goes_on_to_the_demonstrated_grasp() -> None:
    config = ServoConfig(give_up_s=30.0, search_after_s=0.5, search_dwell_s=0.5)
    shown = grasp_at(0.0)
    wrong = grasp_at(0.0, (0.62, 0.04))  # a goal taken 4 cm off, from a far view
    servo = GraspServo(calibrate_offset(demo_views(12)), DOWN, config, prior_grasp=shown)
    tcp = _start(shown)
    camera = tcp @ TCP_T_CAMERA
    assert (
        servo.step(0.0, tcp, camera, K, _detections(wrong, camera), depth_image(camera)).goal
        is not None
    )
    back = config.standoff_m + config.search_back_m
    assert servo.goal is not None
    at_goal, at_shown = standoff(servo.goal, back), standoff(shown, back)
    nearest = []
    for i in range(1, int(12.0 / DT_S)):
        camera = tcp @ TCP_T_CAMERA
        step = servo.step(i * DT_S, tcp, camera, K, ImageDetections.empty(), depth_image(camera))
        assert step.status in (ServoStatus.NO_DETECTION, ServoStatus.SEARCHING)
        tcp = _integrate(tcp, step.twist)
        nearest.append(np.linalg.norm(pose_error(at_goal, tcp)[:3]))
    # It went to the goal's search pose first, and on from there to the demonstrated one's.
    assert min(nearest) < 0.01
    error = pose_error(at_shown, tcp)
    assert np.linalg.norm(error[:3]) < 0.003 and np.linalg.norm(error[3:]) < 0.01


def test_the_twist_is_capped_keeping_its_direction() -> None:
    config = ServoConfig()
    target = np.eye(4)
    target[:3, 3] = [0.3, 0.4, 0.0]  # 0.5 m away
    twist = twist_toward(target, np.eye(4), config)
    assert np.allclose(twist[:3], [0.06, 0.08, 0.0]) and np.allclose(twist[3:], 0.0)
    near = np.eye(4)
    near[:3, 3] = [0.01, 0.0, 0.0]
    assert twist_toward(near, np.eye(4), config)[0] == pytest.approx(0.015)


def test_reached_only_after_the_goal_stays_put_for_the_settle_frames() -> None:
    servo = GraspServo(calibrate_offset(demo_views(12)), DOWN)
    truth = grasp_at(0.0)
    tcp = _start(truth)
    camera = tcp @ TCP_T_CAMERA
    detections, depth = _detections(truth, camera), depth_image(camera)
    goal = servo.step(0.0, tcp, camera, K, detections, depth).goal
    assert goal is not None
    there = standoff(goal, servo.config.standoff_m)  # the hand at the pre-grasp already
    statuses = [
        servo.step(0.1 * (i + 1), there, camera, K, detections, depth).status for i in range(6)
    ]
    settle = servo.config.settle_frames
    assert statuses[: settle - 1] == [ServoStatus.TRACKING] * (settle - 1)
    assert statuses[settle - 1] is ServoStatus.REACHED
