"""The grasp servo as a client of the daemon (augmentation paper, Sec. IV): camera frames
into the detector, each detection to a grasp pose (``vision.grasp_target``), and twists at
camera rate toward the pre-grasp pose (``vision.servo_law``), streamed with deadlines so the
arm holds by itself if this process stops.

``servo_to_pregrasp`` runs the loop until the law says ``reached`` or ``gave_up``, or until
``timeout_s``; it ends every run with a zero twist. The frame's camera pose is the state's
at the frame's exposure (``vision.state_history``), the TCP the newest state's. Where the
box's centre lies on the gripper is calibrated once, from the demonstration's own images
(``demo_views``).

``close_on_grasp`` then goes straight in along the approach to the goal, slowly (the
camera is too near the knob to see it there), and closes the gripper with the Franka Hand's
force; the knob is held by the fingers' friction alone.

A detector is any callable ``(frame, base_T_camera) -> ImageDetections``;
``ModelDetector`` is the trained network's.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from controller.client import ClientError, TetherClient
from vision.camera_feed import CameraFeed, CameraFrame, CameraSilentError, FrameError
from vision.collect import grasp_label, move_spec
from vision.detector import YawFasterRCNN
from vision.evaluation import ImageDetections, detect
from vision.grasp_demo import GraspDemonstration
from vision.grasp_target import DemoView, calibrate_offset
from vision.servo_law import GraspServo, ServoConfig, ServoStatus, ServoStep
from vision.state_history import StateHistory

log = logging.getLogger(__name__)

Detector = Callable[[CameraFrame, NDArray[np.float64]], ImageDetections]
FrameCallback = Callable[[CameraFrame, ServoStep], None]

#: How long one frame is waited for before the step counts the camera as silent [s].
FRAME_WAIT_S = 0.5
#: Twists stay good this long after their stamp [ms]: two frames at the sim's 15 Hz, so a
#: late frame does not stop the arm, and a dead servo stops it within 0.15 s.
TWIST_DEADLINE_MS = 150.0
#: The last stretch, from the pre-grasp to the grasp: slow, so that a knob the fingers meet
#: is pushed gently [m/s], [rad/s].
APPROACH_SPEED_M_PER_S = 0.05
APPROACH_TURN_RAD_PER_S = 0.3
#: The grasp's force [N]: the Franka Hand's default grasp force in libfranka's examples.
GRASP_FORCE_N = 20.0
#: The fingers closed on something when they stopped wider than this [m]: a knob is 8 mm
#: or more (``sim.mechanisms``' smallest), fingers closed on nothing meet at 0.
MIN_HELD_WIDTH_M = 0.003
#: The grasp's tolerance about the demonstrated width either way [m]: wide, since another
#: knob may be thicker or thinner than the demonstrated one; ``MIN_HELD_WIDTH_M`` judges.
GRASP_EPSILON_M = 0.02


class ModelDetector:
    """The trained detector on one frame (colour and, for an rgbd model, depth)."""

    def __init__(self, model: YawFasterRCNN, device: str = "cpu") -> None:
        self.model = model.eval()
        self.device = device

    def __call__(self, frame: CameraFrame, base_T_camera: NDArray[np.float64]) -> ImageDetections:
        depth = [frame.depth_m] if self.model.config.inputs == "rgbd" else None
        return detect(self.model, [frame.color], self.device, depth)[0]


def demo_views(demo: GraspDemonstration) -> list[DemoView]:
    """The demonstration's frames in which the demonstrated grasp has a box, as
    ``calibrate_offset`` takes them (labels from proprioception, as for training)."""
    views = []
    for frame in demo.frames:
        box, _ = grasp_label(demo, frame.base_T_camera, demo.camera_matrix, demo.image_size_wh)
        if box is not None:
            views.append(
                DemoView(
                    box,
                    frame.depth_m,
                    demo.camera_matrix,
                    frame.base_T_camera,
                    demo.base_T_tcp_grasp,
                )
            )
    return views


@dataclass
class ServoResult:
    """How a servo run ended and what it did on the way."""

    status: str
    seconds: float
    frames: int
    #: Frames per status (``tracking``, ``no_detection``, ...).
    statuses: dict[str, int] = field(default_factory=dict)
    #: The filtered grasp pose (4, 4) at the end, or None if none was ever seen.
    goal: list[list[float]] | None = None
    #: Per frame that gave a twist: from the frame's arrival to its twist sent [ms].
    frame_to_twist_ms: list[float] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "status": self.status,
            "seconds": round(self.seconds, 2),
            "frames": self.frames,
            "statuses": self.statuses,
            "goal": self.goal,
            "frame_to_twist_ms": latency_ms(self.frame_to_twist_ms),
        }


def latency_ms(values_ms: list[float]) -> dict[str, float | None]:
    """p50 and p99 [ms] of ``values_ms``, rounded; None for both without a value."""
    if not values_ms:
        return {"p50": None, "p99": None}
    p50, p99 = np.percentile(np.array(values_ms), [50, 99])
    return {"p50": round(float(p50), 2), "p99": round(float(p99), 2)}


class FrameLaw(Protocol):
    """A servo law per camera frame: ``step`` with the frame (None: the camera is silent)
    and the camera's pose at its exposure, and the TCP now; ``goal`` its grasp, if any."""

    @property
    def goal(self) -> NDArray[np.float64] | None: ...

    def step(
        self,
        now_s: float,
        base_T_tcp: NDArray[np.float64],
        frame: CameraFrame | None,
        base_T_camera: NDArray[np.float64] | None,
    ) -> ServoStep: ...


class DetectorLaw:
    """``GraspServo`` on the detections of ``detector``."""

    def __init__(self, servo: GraspServo, detector: Detector) -> None:
        self.servo = servo
        self.detector = detector

    @property
    def goal(self) -> NDArray[np.float64] | None:
        return self.servo.goal

    def step(
        self,
        now_s: float,
        base_T_tcp: NDArray[np.float64],
        frame: CameraFrame | None,
        base_T_camera: NDArray[np.float64] | None,
    ) -> ServoStep:
        if frame is None or base_T_camera is None:
            return self.servo.step(now_s, base_T_tcp)
        detections = self.detector(frame, base_T_camera)
        return self.servo.step(
            now_s, base_T_tcp, base_T_camera, frame.camera_matrix, detections, frame.depth_m
        )


def servo_to_pregrasp(
    client: TetherClient,
    feed: CameraFeed,
    detector: Detector,
    demo: GraspDemonstration,
    config: ServoConfig | None = None,
    timeout_s: float = 30.0,
    on_frame: FrameCallback | None = None,
) -> ServoResult:
    """Servo the hand to the pre-grasp pose of the grasp the detector sees (the module).
    The caller holds the command lease (``client.control()``)."""
    return run_servo(client, feed, detector_law(detector, demo, config), demo, timeout_s, on_frame)


def detector_law(
    detector: Detector, demo: GraspDemonstration, config: ServoConfig | None = None
) -> DetectorLaw:
    """Our servo's law on ``detector``, calibrated on the demonstration (the module)."""
    offset = calibrate_offset(demo_views(demo))
    grasp = demo.base_T_tcp_grasp
    return DetectorLaw(GraspServo(offset, grasp[:3, 2], config, prior_grasp=grasp), detector)


def run_servo(
    client: TetherClient,
    feed: CameraFeed,
    law: FrameLaw,
    demo: GraspDemonstration,
    timeout_s: float = 30.0,
    on_frame: FrameCallback | None = None,
) -> ServoResult:
    """Stream ``law``'s twists at camera rate until it says ``reached`` or ``gave_up``, or
    ``timeout_s`` passes; a zero twist ends every run. ``on_frame`` sees each frame and its
    step, after the twist went out."""
    statuses: Counter[str] = Counter()
    latencies: list[float] = []
    began = time.monotonic()
    step: ServoStep | None = None
    with (
        client.subscribe_state(capacity=20_000) as states,
        client.twist_streamer(deadline_ms=TWIST_DEADLINE_MS) as streamer,
    ):
        history = StateHistory()
        history.extend([client.state(timeout_s=5.0)])
        try:
            while time.monotonic() - began < timeout_s:
                stepped = _one_frame(law, feed, states, history, demo)
                if stepped is None:
                    continue  # a frame whose pose is unknown: the last twist stands
                step, frame = stepped
                statuses[step.status.value] += 1
                streamer.send(step.twist)
                if frame is not None:
                    latencies.append((time.time_ns() - frame.received_ns) * 1e-6)
                    if on_frame is not None:
                        on_frame(frame, step)
                if step.status in (ServoStatus.REACHED, ServoStatus.GAVE_UP):
                    break
        finally:
            streamer.send(np.zeros(6))
    ended = step is not None and step.status in (ServoStatus.REACHED, ServoStatus.GAVE_UP)
    status = step.status.value if ended and step is not None else "timeout"
    seconds = time.monotonic() - began
    goal = None if law.goal is None else law.goal.tolist()
    log.info("servo ended %s after %.1f s (%s)", status, seconds, dict(statuses))
    return ServoResult(status, seconds, sum(statuses.values()), dict(statuses), goal, latencies)


def _one_frame(
    law: FrameLaw,
    feed: CameraFeed,
    states: Any,
    history: StateHistory,
    demo: GraspDemonstration,
) -> tuple[ServoStep, CameraFrame | None] | None:
    """One step of the law on the next frame (None: a frame taken where no state says
    where the hand was), or on none if the camera is silent or its frame is broken."""
    try:
        frame: CameraFrame | None = feed.frame(timeout_s=FRAME_WAIT_S)
    except (CameraSilentError, FrameError):
        frame = None
    history.extend(states.drain())
    tcp = history.latest()
    assert tcp is not None  # seeded with a state before the first step
    now_s = time.monotonic()
    if frame is None:
        return law.step(now_s, tcp, None, None), None
    exposed_at = history.at(frame.stamp_ns * 1e-9)
    if exposed_at is None:
        return None
    return law.step(now_s, tcp, frame, exposed_at @ demo.tcp_T_camera), frame


@dataclass
class GraspOutcome:
    """What ``close_on_grasp`` did: ``closed`` when the fingers stopped on something
    (wider than ``MIN_HELD_WIDTH_M``); ``reason`` when a step failed."""

    reached: bool
    closed: bool
    width_m: float
    reason: str = ""

    def to_json(self) -> dict[str, Any]:
        return {**self.__dict__, "width_m": round(self.width_m, 4)}


def approach_spec(base_T_tcp: NDArray[np.float64]) -> dict[str, Any]:
    """A slow ``move_to_pose`` to the grasp (``APPROACH_SPEED_M_PER_S``)."""
    spec = move_spec(base_T_tcp)
    spec["params"]["max_speed_m_per_s"] = APPROACH_SPEED_M_PER_S
    spec["params"]["max_angular_speed_rad_per_s"] = APPROACH_TURN_RAD_PER_S
    return spec


def close_on_grasp(
    client: TetherClient, goal: NDArray[np.float64], demo: GraspDemonstration
) -> GraspOutcome:
    """From the pre-grasp pose, straight in to ``goal`` (4, 4) and close the fingers."""
    try:
        client.run_skill(approach_spec(goal))
    except ClientError as exc:
        width = float(client.state(timeout_s=5.0).gripper_width_m)
        return GraspOutcome(False, False, width, f"approach: {exc}")
    return close_fingers(client, demo)


def close_fingers(client: TetherClient, demo: GraspDemonstration) -> GraspOutcome:
    """Close the fingers where the hand is, with the hand's force (``GRASP_FORCE_N``)."""
    client.gripper_grasp(
        demo.grasp_width_m,
        force_n=GRASP_FORCE_N,
        epsilon_inner_m=GRASP_EPSILON_M,
        epsilon_outer_m=GRASP_EPSILON_M,
    )
    width = float(client.state(timeout_s=5.0).gripper_width_m)
    closed = width > MIN_HELD_WIDTH_M
    return GraspOutcome(True, closed, width, "" if closed else "the fingers closed on nothing")
