"""A recorded grasp demonstration (``tether demo record --grasp``, or a person guiding the arm
while ``tether record`` runs and the gripper closes): what visual augmentation starts from.

The demonstrated grasp pose is the end effector's pose when the fingers closed on the knob:
the first state after the hand reported a grasp (``gripper`` topic, ``is_grasped``), with
the width it closed to. The approach's wrist images are the colour frames logged before the
fingers began to close (the hand's first ``is_moving``), each with its depth and the
camera's pose, which comes from proprioception alone: the state's end-effector pose logged
nearest to the frame, times the hand-eye calibration that the daemon publishes on ``tf``
(``flange`` → ``hand``, the TCP, and ``flange`` → ``wrist_camera_optical``). Nothing here
reads the simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from numpy.typing import NDArray

from controller.protocol import Keys
from controller.protocol.codec import pose_from_msg
from controller.recording import RecordingError, read_messages, read_metadata
from drivers.spatial import matrix_from_quat_xyzw
from vision.camera_feed import FrameError, decode_color, decode_depth

#: tf frame names of the daemon (docs/protocol.md, ``tf``).
FLANGE, TCP, CAMERA_OPTICAL = "flange", "hand", "wrist_camera_optical"
METADATA = "tether.demo"
_Image = TypeVar("_Image", NDArray[np.uint8], NDArray[np.float32])


@dataclass(frozen=True)
class DemoFrame:
    """One wrist frame of the approach.

    Attributes:
        log_time_ns: When the recorder logged it (the device clock).
        color: (H, W, 3) uint8 RGB.
        depth_m: (H, W) float32 z-depth [m]; NaN where the camera had none.
        base_T_camera: The optical frame (4, 4) in the base frame at the nearest state.
    """

    log_time_ns: int
    color: NDArray[np.uint8]
    depth_m: NDArray[np.float32]
    base_T_camera: NDArray[np.float64]


@dataclass(frozen=True)
class GraspDemonstration:
    """Attributes:
    path: The recording.
    base_T_tcp_grasp: End-effector pose (4, 4) when the fingers closed, base frame.
    grasp_width_m: The width the fingers closed to [m].
    grasp_time_s: The device time of that state [s].
    tcp_T_camera: The wrist camera's optical frame (4, 4) in TCP coordinates.
    camera_matrix: K (3, 3) [px]; ``image_size_wh`` its image size.
    frames: The approach's wrist frames, in time order, until the fingers began to close.
    metadata: The recording's ``tether.demo`` record (scene, seed, task, ...).
    """

    path: Path
    base_T_tcp_grasp: NDArray[np.float64]
    grasp_width_m: float
    grasp_time_s: float
    tcp_T_camera: NDArray[np.float64]
    camera_matrix: NDArray[np.float64]
    image_size_wh: tuple[int, int]
    frames: list[DemoFrame] = field(repr=False)
    metadata: dict[str, str]

    @property
    def base_T_camera_at_start(self) -> NDArray[np.float64]:
        """Where the camera was at the approach's first frame (4, 4)."""
        return self.frames[0].base_T_camera


def transform_matrix(msg: FrameTransform) -> NDArray[np.float64]:
    """A foxglove ``FrameTransform`` as the 4x4 pose of its child in its parent."""
    out = np.eye(4)
    r, t = msg.rotation, msg.translation
    out[:3, :3] = matrix_from_quat_xyzw((r.x, r.y, r.z, r.w))
    out[:3, 3] = (t.x, t.y, t.z)
    return out


def tcp_to_camera(transforms: Iterable[FrameTransform]) -> NDArray[np.float64] | None:
    """The optical frame in TCP coordinates (4, 4) from the daemon's ``tf`` transforms,
    or None until both the TCP and the camera have been seen on the flange."""
    on_flange = {
        t.child_frame_id: transform_matrix(t) for t in transforms if t.parent_frame_id == FLANGE
    }
    if TCP not in on_flange or CAMERA_OPTICAL not in on_flange:
        return None
    out: NDArray[np.float64] = np.linalg.inv(on_flange[TCP]) @ on_flange[CAMERA_OPTICAL]
    return out


class _Reader:
    """What the recording's messages say, gathered in one pass."""

    def __init__(self, path: Path, keys: Keys) -> None:
        self.path = path
        self.state_topic, self.gripper_topic = keys.state, keys.gripper
        self.tf_topic = f"{keys.prefix}/tf"
        self.color_topic = keys.camera("wrist", "color")
        self.depth_topic = keys.camera("wrist", "depth")
        self.info_topic = keys.camera("wrist", "info")
        self.state_ns: list[int] = []
        self.poses: list[NDArray[np.float64]] = []
        self.widths: list[float] = []
        self.times: list[float] = []
        self.grasp_ns: int | None = None
        self.closing_ns: int | None = None  # when the fingers began to close
        self.hand_eye: NDArray[np.float64] | None = None
        self.colors: list[tuple[int, NDArray[np.uint8]]] = []
        self.depths: dict[int, NDArray[np.float32]] = {}
        self.camera_matrix: NDArray[np.float64] | None = None
        self.size = (0, 0)

    @property
    def topics(self) -> list[str]:
        return [
            self.state_topic,
            self.gripper_topic,
            self.tf_topic,
            self.color_topic,
            self.depth_topic,
            self.info_topic,
        ]

    def add(self, topic: str, log_ns: int, msg: Any) -> None:
        if topic == self.state_topic:
            self.state_ns.append(log_ns)
            self.poses.append(pose_from_msg(msg.ee_pose))
            self.widths.append(float(msg.gripper_width_m))
            self.times.append(float(msg.header.time_s))
        elif topic == self.gripper_topic:
            if self.closing_ns is None and msg.is_moving:
                self.closing_ns = log_ns
            if self.grasp_ns is None and msg.is_grasped:
                self.grasp_ns = log_ns
        elif topic == self.tf_topic:
            if self.hand_eye is None:
                self.hand_eye = tcp_to_camera(msg.transforms)
        elif topic == self.info_topic:
            if self.camera_matrix is None:
                self.camera_matrix = np.array(msg.K, dtype=np.float64).reshape(3, 3)
                self.size = (int(msg.width), int(msg.height))
        elif self.closing_ns is None:  # the approach: the frames before the fingers move
            if topic == self.color_topic:
                self.colors.append((log_ns, _decoded(self.path, topic, msg, decode_color)))
            else:
                self.depths[log_ns] = _decoded(self.path, topic, msg, decode_depth)


def load_grasp_demonstration(path: str | Path, robot: str = "panda") -> GraspDemonstration:
    """Read a grasp demonstration. Raises RecordingError (a ValueError naming the file)
    when it is not a complete MCAP, holds no grasp, or lacks the camera or its calibration."""
    path = Path(path)
    got = _Reader(path, Keys(robot))
    for record in read_messages(path, got.topics):
        got.add(record.topic, record.log_time_ns, record.message)
    if got.grasp_ns is None or not got.state_ns:
        raise RecordingError(f"{path}: the hand never reported a grasp (gripper topic)")
    if got.hand_eye is None:
        raise RecordingError(f"{path}: tf never gave the wrist camera on the flange")
    if got.camera_matrix is None or not got.colors:
        raise RecordingError(f"{path}: no wrist camera frames or calibration before the grasp")
    logged = np.array(got.state_ns, dtype=np.int64)
    at_grasp = min(int(np.searchsorted(logged, got.grasp_ns)), len(logged) - 1)
    frames = [
        DemoFrame(
            log_ns, color, got.depths[log_ns], got.poses[_nearest(logged, log_ns)] @ got.hand_eye
        )
        for log_ns, color in got.colors
        if log_ns in got.depths  # a colour image whose depth was not logged has no use
    ]
    if not frames:
        raise RecordingError(f"{path}: no colour frame of the approach has its depth")
    return GraspDemonstration(
        path=path,
        base_T_tcp_grasp=got.poses[at_grasp],
        grasp_width_m=got.widths[at_grasp],
        grasp_time_s=got.times[at_grasp],
        tcp_T_camera=got.hand_eye,
        camera_matrix=got.camera_matrix,
        image_size_wh=got.size,
        frames=frames,
        metadata=read_metadata(path).get(METADATA, {}),
    )


def _nearest(logged: NDArray[np.int64], log_ns: int) -> int:
    right = min(int(np.searchsorted(logged, log_ns)), len(logged) - 1)
    left = max(right - 1, 0)
    return left if abs(log_ns - logged[left]) <= abs(logged[right] - log_ns) else right


def _decoded(path: Path, topic: str, msg: Any, decode: Callable[[Any], _Image]) -> _Image:
    """``decode(msg)`` (the camera feed's own decoders), a bad frame named with its file."""
    try:
        return decode(msg)
    except FrameError as exc:
        raise RecordingError(f"{path}: a {topic} frame does not decode ({exc})") from None
