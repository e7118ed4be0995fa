"""The grasp servo's law and its state per camera frame (augmentation paper, Sec. IV): each
frame's best detection gives a grasp pose (``vision.grasp_target``), the goal follows it
through a low-pass filter, and the TCP is driven toward the pre-grasp pose, ``standoff_m``
back along the grasp's approach, by a twist proportional to the pose error and capped in
speed. The last metres to the grasp itself are the caller's: the camera is too near to see
the knob there.

Nothing in the law acts on a frame it cannot trust. A frame without a detection above
``min_score``, a box whose centre has no depth, or a silent camera gives a zero twist (hold)
and the status says why; after ``give_up_s`` of holding the status is ``gave_up``, and the
caller stops. A hold never moves the goal, so the arm never lunges at a guess.

A camera that sees but finds nothing searches (``Patience``): after ``search_after_s`` of
holding, the hand goes to a search pose, a grasp it knows backed off ``search_back_m``
past the pre-grasp, and holds there; the goal's first, then, after ``search_dwell_s`` there
with nothing seen, the demonstrated grasp's (the only one before any detection). The
mechanism is near where it was shown, and from a search pose the camera looks at that
place down the grasp's approach, as the demonstration's own views did (``vision.cone``); a
goal taken from a far view can be centimetres off, and the handle out of the frame from
its search pose. A free start can leave the grasped part
at the image's edge, where the detector never saw one; a mechanism the person moved toward
the hand (a drawer moved along the table comes nearer a hand that approaches its front)
is seen again from the distances the detector learned. The search pose lies further back
along the approach than the pre-grasp the servo drives to anyway, so a search never takes
the hand nearer the mechanism than tracking would.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from drivers.schema import Finite, Model
from drivers.spatial import pose_error, so3_exp
from vision.evaluation import ImageDetections
from vision.grasp_target import GraspOffset, grasp_pose
from vision.labels import Box

FloatArray = NDArray[np.float64]
Positive = Annotated[Finite, Field(gt=0.0)]
Fraction = Annotated[Finite, Field(gt=0.0, le=1.0)]


class ServoConfig(Model):
    """Gains, limits and patience of the grasp servo."""

    #: Proportional gain on the pose error [1/s]: the error falls by e in 1/gain seconds.
    gain_per_s: Positive = 1.5
    max_speed_m_s: Positive = 0.10
    max_turn_rad_s: Positive = 0.6
    #: The pre-grasp pose the servo drives to: the grasp backed off along its approach [m].
    #: 0.15 puts the wrist camera (8 cm behind the TCP, 6.5 cm aside) 0.24 m from the grasp,
    #: inside the distances the detector was trained on (0.22–0.40 m, ``vision.cone``).
    standoff_m: Annotated[Finite, Field(ge=0.0, le=0.5)] = 0.15
    #: Reached when the TCP is this near the pre-grasp pose [m, rad] on this many frames in
    #: a row (a third of a second at 15 Hz): a goal that still moves is not reached.
    reached_m: Positive = 0.004
    reached_rad: Positive = 0.03
    settle_frames: Annotated[int, Field(ge=1, le=100)] = 5
    #: Detections scoring less are none.
    min_score: Fraction = 0.5
    #: Weight of a new grasp estimate in the goal (1: take each frame's as it is).
    goal_alpha: Fraction = 0.5
    #: Holding longer than this (no detection, no depth, no frame) gives up [s].
    give_up_s: Positive = 8.0
    #: Holding this long on frames that show nothing usable starts the search [s] ...
    search_after_s: Annotated[Finite, Field(ge=0.0)] = 0.6
    #: ... at the best known grasp backed off this much past ``standoff_m`` [m] ...
    search_back_m: Annotated[Finite, Field(ge=0.0, le=0.3)] = 0.08
    #: ... reached at this speed and turn rate at most [m/s], [rad/s].
    #: A free start is 20-40 cm back from the grasp: its search pose, 23 cm back, is
    #: reached within about 2 s.
    search_speed_m_s: Positive = 0.08
    search_turn_rad_s: Positive = 0.5
    #: A search pose held this long with nothing seen passes the search on to the next
    #: (the goal's, then the demonstrated grasp's) [s].
    search_dwell_s: Annotated[Finite, Field(ge=0.0)] = 0.5
    #: Whether the law searches at all (False: it holds still until giving up).
    search: bool = True

    @property
    def search_standoff_m(self) -> float:
        """How far back from the best known grasp a search pose lies [m]."""
        return self.standoff_m + self.search_back_m


#: A search pose is reached within this much [m], [rad].
SEARCH_THERE_M = 0.01
SEARCH_THERE_RAD = 0.05


class ServoStatus(enum.StrEnum):
    TRACKING = "tracking"
    REACHED = "reached"
    SEARCHING = "searching"
    NO_DETECTION = "no_detection"
    NO_DEPTH = "no_depth"
    CAMERA_SILENT = "camera_silent"
    GAVE_UP = "gave_up"


@dataclass(frozen=True)
class ServoStep:
    """What one frame gave: the status, the twist to send (6,) [m/s, rad/s] in the base
    frame (zero while holding), the filtered grasp goal (4, 4) or None before the first."""

    status: ServoStatus
    twist: FloatArray
    goal: FloatArray | None


class Patience:
    """How long a law has been holding, and its search (see the module): a hold says why
    until ``give_up_s`` has passed since the first of a run of holds, then ``gave_up``; a
    frame acted on ends the run. A hold given the TCP and search poses, on a frame that
    showed nothing usable, searches once ``search_after_s`` has passed: a twist toward the
    search pose of the moment, capped at ``search_speed_m_s`` and ``search_turn_rad_s``,
    the next pose's once this one has been held ``search_dwell_s``."""

    def __init__(self, config: ServoConfig, give_up_s: float | None = None) -> None:
        self.config = config
        self.give_up_s = config.give_up_s if give_up_s is None else give_up_s
        self._since_s: float | None = None
        self._leg = 0
        self._there_since_s: float | None = None
        self._caps = config.model_copy(
            update={
                "max_speed_m_s": config.search_speed_m_s,
                "max_turn_rad_s": config.search_turn_rad_s,
            }
        )

    def hold(
        self,
        now_s: float,
        why: ServoStatus,
        goal: FloatArray | None,
        tcp: FloatArray | None = None,
        search_poses: Sequence[FloatArray] = (),
    ) -> ServoStep:
        """A zero twist with ``why``, a search's twist, or, out of patience, ``gave_up``;
        ``goal`` kept. Without ``tcp`` and search poses (or with a silent camera) it holds."""
        if self._since_s is None:
            self._since_s = now_s
        held_s = now_s - self._since_s
        if held_s > self.give_up_s:
            return ServoStep(ServoStatus.GAVE_UP, np.zeros(6), goal)
        searches = (
            tcp is not None
            and len(search_poses) > 0
            and why is not ServoStatus.CAMERA_SILENT
            and self.config.search
            and held_s >= self.config.search_after_s
        )
        if not searches:
            return ServoStep(why, np.zeros(6), goal)
        assert tcp is not None
        last = len(search_poses) - 1
        target = search_poses[min(self._leg, last)]
        error = pose_error(target, tcp)
        there = bool(
            np.linalg.norm(error[:3]) < SEARCH_THERE_M
            and np.linalg.norm(error[3:]) < SEARCH_THERE_RAD
        )
        if not there or self._leg >= last:
            self._there_since_s = None
        elif self._there_since_s is None:
            self._there_since_s = now_s
        elif now_s - self._there_since_s >= self.config.search_dwell_s:
            self._leg, self._there_since_s = self._leg + 1, None
            target = search_poses[self._leg]
        return ServoStep(ServoStatus.SEARCHING, twist_toward(target, tcp, self._caps), goal)

    def acted(self) -> None:
        self._since_s, self._leg, self._there_since_s = None, 0, None


def twist_toward(target: Any, current: Any, config: ServoConfig) -> FloatArray:
    """gain × pose error, capped (``cap_twist``)."""
    error = pose_error(np.asarray(target, dtype=np.float64), np.asarray(current, dtype=np.float64))
    return cap_twist(config.gain_per_s * error, config)


def cap_twist(twist: Any, config: ServoConfig) -> FloatArray:
    """The twist (6,) with its linear part capped at ``max_speed_m_s`` and its angular at
    ``max_turn_rad_s``, each scaled as a whole, so the direction is kept."""
    out = np.array(twist, dtype=np.float64)
    for part, cap in ((slice(0, 3), config.max_speed_m_s), (slice(3, 6), config.max_turn_rad_s)):
        norm = float(np.linalg.norm(out[part]))
        if norm > cap:
            out[part] *= cap / norm
    return out


def standoff(grasp: Any, distance_m: float) -> FloatArray:
    """The grasp pose (4, 4) moved ``distance_m`` back along its approach (its z)."""
    pose = np.array(grasp, dtype=np.float64)
    pose[:3, 3] -= distance_m * pose[:3, 2]
    return pose


def blend(goal: FloatArray, estimate: FloatArray, alpha: float) -> FloatArray:
    """``alpha`` of the way from ``goal`` to ``estimate`` (4, 4): positions linearly, the
    rotation along the geodesic."""
    out = np.array(goal)
    out[:3, 3] += alpha * (estimate[:3, 3] - goal[:3, 3])
    error = pose_error(estimate, goal)[3:]
    out[:3, :3] = so3_exp(alpha * error) @ goal[:3, :3]
    return out


def best_detection(detections: ImageDetections, min_score: float) -> int | None:
    """Index of the highest-scoring detection at or above ``min_score``, or None."""
    if len(detections.scores) == 0:
        return None
    best = int(np.argmax(detections.scores))
    return best if detections.scores[best] >= min_score else None


class GraspServo:
    """The servo's state across frames (see the module). ``step`` per camera frame."""

    def __init__(
        self,
        offset: GraspOffset,
        approach_base: Any,
        config: ServoConfig | None = None,
        prior_grasp: Any | None = None,
    ) -> None:
        self.offset = offset
        self.approach = np.asarray(approach_base, dtype=np.float64)
        self.config = config or ServoConfig()
        #: Where the grasp is thought to be before any detection (the demonstrated grasp,
        #: (4, 4)), searched from; None: no search before the first detection.
        self.prior_grasp = None if prior_grasp is None else np.asarray(prior_grasp, np.float64)
        self.goal: FloatArray | None = None
        self._patience = Patience(self.config)
        self._settled = 0

    def step(
        self,
        now_s: float,
        base_T_tcp: Any,
        base_T_camera: Any | None = None,
        camera_matrix: Any | None = None,
        detections: ImageDetections | None = None,
        depth_m: Any | None = None,
    ) -> ServoStep:
        """One frame: its detections and depth, where the camera was when it was taken,
        and the TCP now. Without a frame (``detections`` None) the camera is silent."""
        tcp = np.asarray(base_T_tcp, dtype=np.float64)
        if detections is None:
            return self._patience.hold(now_s, ServoStatus.CAMERA_SILENT, self.goal)
        best = best_detection(detections, self.config.min_score)
        if best is None:
            return self._hold(now_s, ServoStatus.NO_DETECTION, tcp)
        box = Box(*(float(v) for v in detections.boxes[best]))
        estimate = grasp_pose(
            box,
            float(detections.yaws_rad[best]),
            depth_m,
            camera_matrix,
            base_T_camera,
            self.approach,
            self.offset,
            closing_hint_base=tcp[:3, 1],
        )
        if estimate is None:
            return self._hold(now_s, ServoStatus.NO_DEPTH, tcp)
        self._patience.acted()
        alpha = self.config.goal_alpha
        self.goal = estimate if self.goal is None else blend(self.goal, estimate, alpha)
        target = standoff(self.goal, self.config.standoff_m)
        error = pose_error(target, tcp)
        near = (
            np.linalg.norm(error[:3]) < self.config.reached_m
            and np.linalg.norm(error[3:]) < self.config.reached_rad
        )
        self._settled = self._settled + 1 if near else 0
        if self._settled >= self.config.settle_frames:
            return ServoStep(ServoStatus.REACHED, np.zeros(6), self.goal)
        return ServoStep(ServoStatus.TRACKING, twist_toward(target, tcp, self.config), self.goal)

    def _hold(self, now_s: float, why: ServoStatus, tcp: FloatArray) -> ServoStep:
        """A hold on a frame that showed nothing usable, searching from the goal's search
        pose, then the demonstrated grasp's."""
        known = [g for g in (self.goal, self.prior_grasp) if g is not None]
        search = [standoff(g, self.config.search_standoff_m) for g in known]
        return self._patience.hold(now_s, why, self.goal, tcp, search)
