"""The SIFT visual-servoing baseline of the augmentation paper (Sec. V: "matches SIFT features
from the input image to the target image captured in the demonstrated grasp pose, then uses
an image-based visual servoing controller that moves the robot towards the grasp pose").

The target is the demonstration's wrist frame taken nearest our servo's pre-grasp pose
(``ServoConfig.standoff_m`` back along the approach), not the last one at the grasp: from
the grasp, 13 cm from the knob, the view shares almost no features at the scale of a start
20-40 cm away, and a baseline must not be set up to lose. Converged on that view, the hand
goes in as ours does, to the grasp the demonstration shows relative to it
(``relative_grasp``). Each frame's SIFT matches to it (``vision.sift_match``: Lowe's ratio
and RANSAC, OpenCV's usual values) give point features; their depths are read from the
frame's depth image; the classic IBVS law (``vision.ibvs``) gives the camera's twist, which
becomes the TCP's in the base frame, capped like our servo's (``vision.servo_law.cap_twist``).
Converged means a mean feature error below ``converged_px`` for ``settle_frames`` frames in
a row. Too few matches with depth holds, and then searches, as our servo does
(``vision.servo_law.Patience``), and ``give_up_s`` of that gives up.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from drivers.schema import Finite, Model
from vision.camera_feed import CameraFrame
from vision.collect import target_tcp_pose
from vision.grasp_demo import GraspDemonstration
from vision.ibvs import camera_twist_to_base, ibvs_camera_twist, normalized_points
from vision.servo_law import (
    Patience,
    ServoConfig,
    ServoStatus,
    ServoStep,
    cap_twist,
    standoff,
)
from vision.sift_match import SiftMatcher

Positive = Annotated[Finite, Field(gt=0.0)]


class SiftServoConfig(Model):
    """The IBVS law's gain, its end, and its patience; speed caps as ``ServoConfig``'s."""

    #: λ of v = -λ L⁺ e [1/s].
    gain_per_s: Positive = 0.8
    #: Converged below this mean distance of the matched features from their goals [px] ...
    converged_px: Positive = 3.0
    #: ... on this many frames in a row.
    settle_frames: Annotated[int, Field(ge=1, le=100)] = 5
    #: Fewer matches with depth than this are none (IBVS needs 3; 6 for some redundancy).
    min_matches: Annotated[int, Field(ge=3, le=1000)] = 6
    give_up_s: Positive = 8.0
    #: The speed caps and the search, as our servo's.
    caps: ServoConfig = Field(default_factory=ServoConfig)


class SiftLaw:
    """The baseline as a ``vision.servo.FrameLaw``: it has no grasp goal while it servos;
    reached, at the target view, its goal is the grasp seen from there (``relative_grasp``
    (4, 4), the grasp in the TCP's frame at the demonstration's target frame)."""

    goal: NDArray[np.float64] | None = None

    def __init__(self, demo: GraspDemonstration, config: SiftServoConfig | None = None) -> None:
        self.config = config or SiftServoConfig()
        grasp = demo.base_T_tcp_grasp
        tcps = [target_tcp_pose(f.base_T_camera, demo.tcp_T_camera) for f in demo.frames]
        back = [float((grasp[:3, 3] - t[:3, 3]) @ grasp[:3, 2]) for t in tcps]
        index = int(np.argmin(np.abs(np.array(back) - self.config.caps.standoff_m)))
        target = demo.frames[index]
        self.relative_grasp: NDArray[np.float64] = np.linalg.inv(tcps[index]) @ grasp
        self.search_pose = standoff(grasp, self.config.caps.search_standoff_m)
        self.matcher = SiftMatcher(target.color)
        self._patience = Patience(self.config.caps, self.config.give_up_s)
        self._settled = 0

    def step(
        self,
        now_s: float,
        base_T_tcp: NDArray[np.float64],
        frame: CameraFrame | None,
        base_T_camera: NDArray[np.float64] | None,
    ) -> ServoStep:
        if frame is None or base_T_camera is None:
            return self._patience.hold(now_s, ServoStatus.CAMERA_SILENT, None)
        matches = self.matcher.match(frame.color)
        depth = _depth_at(frame.depth_m, matches.frame_px)
        keep = np.isfinite(depth) & (depth > 0)
        if keep.sum() < self.config.min_matches:
            # It searches as ours does before a detection, from the demonstrated grasp.
            tcp = np.asarray(base_T_tcp, dtype=np.float64)
            return self._patience.hold(
                now_s, ServoStatus.NO_DETECTION, None, tcp, [self.search_pose]
            )
        self._patience.acted()
        now_px, goal_px = matches.frame_px[keep], matches.target_px[keep]
        error_px = float(np.mean(np.linalg.norm(now_px - goal_px, axis=1)))
        self._settled = self._settled + 1 if error_px < self.config.converged_px else 0
        if self._settled >= self.config.settle_frames:
            self.goal = base_T_tcp @ self.relative_grasp
            return ServoStep(ServoStatus.REACHED, np.zeros(6), self.goal)
        k = frame.camera_matrix
        twist_c = ibvs_camera_twist(
            normalized_points(now_px, k),
            normalized_points(goal_px, k),
            depth[keep],
            self.config.gain_per_s,
        )
        twist = camera_twist_to_base(twist_c, base_T_camera, base_T_tcp[:3, 3])
        return ServoStep(ServoStatus.TRACKING, cap_twist(twist, self.config.caps), None)


def _depth_at(depth_m: NDArray[np.floating], points_px: NDArray[np.float64]) -> NDArray[np.float64]:
    """The depth [m] at each keypoint's pixel (NaN outside the image or without depth)."""
    height, width = depth_m.shape
    cols = np.floor(points_px[:, 0]).astype(int)
    rows = np.floor(points_px[:, 1]).astype(int)
    inside = (cols >= 0) & (cols < width) & (rows >= 0) & (rows < height)
    out = np.full(len(points_px), np.nan)
    out[inside] = depth_m[rows[inside], cols[inside]]
    return out
