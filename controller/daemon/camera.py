"""The wrist camera's topics, published from a thread of their own.

``camera/<name>/color`` and ``camera/<name>/depth`` carry Foxglove ``RawImage`` (``rgb8`` and
``16UC1`` in millimetres, as REP 118 has it, whatever unit the camera counts in) and
``camera/<name>/info`` a ``CameraCalibration`` with every frame, all three stamped with the
frame's exposure on the device clock (docs/protocol.md). The thread waits in
``camera.read`` (which releases the interpreter lock), so it costs the loop only the
encoding of each frame. The camera is connected in this thread too: the sim camera starts a
render process, which takes a second or two, while the loop already holds the arm; the
daemon says it is ready once the camera streams (or failed, or ``CAMERA_START_S`` passed),
so that a vision client started with it does not meet a silent camera.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from google.protobuf.timestamp_pb2 import Timestamp
from numpy.typing import NDArray

from controller.daemon.publishers import Output, device_ns
from drivers.camera import CameraIntrinsics, RgbdCamera, RgbdFrame
from drivers.errors import DeviceTimeoutError, DriverError

FRAME_ID = "wrist_camera_optical"
#: How long the camera may take to connect [s]: the sim's renderer starts in 1-3 s, a
#: RealSense pipeline in a few.
CAMERA_START_S = 30.0
#: The depth topic's unit [m].
MM = 0.001


def calibration(intrinsics: CameraIntrinsics, stamp: Timestamp) -> CameraCalibration:
    i = intrinsics
    return CameraCalibration(
        timestamp=stamp,
        frame_id=FRAME_ID,
        width=i.width,
        height=i.height,
        distortion_model="plumb_bob",
        D=list(i.distortion),
        K=[i.fx, 0.0, i.cx, 0.0, i.fy, i.cy, 0.0, 0.0, 1.0],
        R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        P=[i.fx, 0.0, i.cx, 0.0, 0.0, i.fy, i.cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    )


def _millimetres(frame: RgbdFrame) -> NDArray[np.uint16]:
    """The frame's depth in mm counts (0: no data); a D405 counts in 0.1 mm, say."""
    scale = frame.intrinsics.depth_scale_m
    if scale == MM:
        return frame.depth
    counts = np.rint(frame.depth.astype(np.float64) * (scale / MM))
    return np.clip(counts, 0, np.iinfo(np.uint16).max).astype(np.uint16)


class CameraPublisher:
    """Args:
    camera: The camera, not yet connected (connected in the thread).
    color, depth, info: The three topics.
    report: Called with a one-line message if the camera fails to start or dies.
    """

    def __init__(
        self,
        camera: RgbdCamera,
        color: Output,
        depth: Output,
        info: Output,
        report: Callable[[str], None],
        clock: Callable[[], float],
    ) -> None:
        self.camera = camera
        self._clock = clock
        self._color, self._depth, self._info = color, depth, info
        self._report = report
        self._stop = threading.Event()
        self.frames = 0
        self.started = threading.Event()
        self.settled = threading.Event()  # connected, or failed to
        self._thread = threading.Thread(target=self._run, name="camera", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            self.camera.connect()
        except (DriverError, OSError) as exc:
            self._report(f"camera did not start: {exc}")
            return
        finally:
            self.settled.set()
        self.started.set()
        while not self._stop.is_set():
            try:
                frame = self.camera.read(timeout_s=1.0)
            except DeviceTimeoutError:
                continue  # fast pace with the loop suspended, or a slow renderer
            except DriverError as exc:
                if not self._stop.is_set():
                    self._report(f"camera stopped: {exc}")
                return
            self._publish(frame)

    def _publish(self, frame: RgbdFrame) -> None:
        log_ns = round(self._clock() * 1e9)  # the loop's device clock: every topic's
        # Stamped with the exposure on the device clock, as tf is: a client pairs the
        # frame with the state of that instant (the camera's pose when it was taken).
        stamp = Timestamp()
        stamp.FromNanoseconds(device_ns(frame.time_s))
        i = frame.intrinsics
        color = RawImage(
            timestamp=stamp,
            frame_id=FRAME_ID,
            width=i.width,
            height=i.height,
            encoding="rgb8",
            step=3 * i.width,
            data=frame.color.tobytes(),
        )
        self._color.put(color.SerializeToString(), log_ns)
        depth = RawImage(
            timestamp=stamp,
            frame_id=FRAME_ID,
            width=i.width,
            height=i.height,
            encoding="16UC1",
            step=2 * i.width,
            data=_millimetres(frame).tobytes(),
        )
        self._depth.put(depth.SerializeToString(), log_ns)
        self._info.put(calibration(i, stamp).SerializeToString(), log_ns)
        self.frames += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(3.0)
        if self.camera.is_connected:
            self.camera.close()
