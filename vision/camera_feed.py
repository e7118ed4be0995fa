"""The wrist camera as a vision process sees it: the daemon's camera topics, decoded and
paired, with silence noticed.

The daemon publishes, for each frame, ``camera/<name>/color`` (Foxglove ``RawImage``,
``rgb8``), ``camera/<name>/depth`` (``16UC1`` in millimetres, as REP 118 has it, or
``32FC1`` in metres) and ``camera/<name>/info`` (``CameraCalibration``), all three with the
frame's timestamp. ``CameraFeed`` subscribes to them like any client and hands out
``CameraFrame``s: colour and the depth of the same timestamp, in metres, with K.

A camera that stops (a cable, a dead render process, a daemon whose camera thread died) is
only an absence of messages, so the feed keeps the time of the last frame and says how long
it has been silent (``FeedStatus``). A vision process must hold rather than act on an old
frame: ``frame`` raises ``CameraSilentError`` naming the silence instead of returning one.
A frame that does not decode (wrong size, unknown encoding, an image without its depth) is
counted and its reason kept, never raised from the subscriber.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from google.protobuf.message import DecodeError
from numpy.typing import NDArray

from controller.protocol.keys import Keys
from controller.streams import Stream

#: No frame for this long [s] is a silent camera (the sim renders at 5-15 Hz, a D435i at 30).
DEFAULT_SILENCE_S = 1.0
#: How long a colour image waits for the depth image of its timestamp [s].
PAIRING_S = 0.5


class CameraSilentError(TimeoutError):
    """No frame arrived within the silence threshold; the message says for how long."""


@dataclass(frozen=True)
class CameraFrame:
    """Attributes:
    color: (H, W, 3) uint8 RGB.
    depth_m: (H, W) float32 z-depth [m]; NaN where the camera has no data.
    camera_matrix: K (3, 3) [px] of both images (depth is aligned to colour).
    frame_id: The optical frame the images are in.
    stamp_ns: The frame's exposure [ns] on the device clock (a state's ``time_s``).
    received_ns: This process's wall clock when its colour image arrived [ns].
    """

    color: NDArray[np.uint8]
    depth_m: NDArray[np.float32]
    camera_matrix: NDArray[np.float64]
    frame_id: str
    stamp_ns: int
    received_ns: int


@dataclass(frozen=True)
class FeedStatus:
    """Attributes:
    frames: Frames decoded so far.
    rejected: Messages that did not decode; ``last_error`` says why the last one did not.
    silent_for_s: Time since the last colour image (since the feed opened, before one).
    silent: Whether that exceeds the feed's threshold.
    """

    frames: int
    rejected: int
    silent_for_s: float
    silent: bool
    last_error: str = ""


class FrameError(ValueError):
    """A camera message that does not make a frame; the message says which and why."""


def decode_color(image: RawImage) -> NDArray[np.uint8]:
    """(H, W, 3) RGB from an ``rgb8`` RawImage; raises FrameError naming what is wrong."""
    if image.encoding != "rgb8":
        raise FrameError(f"color: encoding {image.encoding!r}, expected 'rgb8'")
    return _pixels(image, np.uint8, 3, "color")


def decode_depth(image: RawImage) -> NDArray[np.float32]:
    """(H, W) depth [m] from a ``16UC1`` (mm) or ``32FC1`` (m) RawImage, NaN for no data
    (0 or NaN); raises FrameError naming what is wrong."""
    if image.encoding == "16UC1":
        depth = _pixels(image, np.uint16, 1, "depth").astype(np.float32) * np.float32(1e-3)
    elif image.encoding == "32FC1":
        depth = _pixels(image, np.float32, 1, "depth").astype(np.float32)
    else:
        raise FrameError(f"depth: encoding {image.encoding!r}, expected '16UC1' or '32FC1'")
    depth[~(depth > 0)] = np.nan
    return depth


def _pixels(image: RawImage, dtype: type, channels: int, what: str) -> NDArray[Any]:
    width, height = int(image.width), int(image.height)
    row = width * channels * np.dtype(dtype).itemsize
    if width <= 0 or height <= 0:
        raise FrameError(f"{what}: {width}×{height} is no image")
    if image.step != row:
        raise FrameError(f"{what}: step {image.step}, expected {row} for width {width}")
    if len(image.data) != row * height:
        raise FrameError(f"{what}: {len(image.data)} bytes, expected {row * height}")
    shape = (height, width, channels) if channels > 1 else (height, width)
    return np.frombuffer(image.data, dtype=dtype).reshape(shape)


def camera_matrix(info: CameraCalibration) -> NDArray[np.float64]:
    """K (3, 3) from a CameraCalibration; raises FrameError if it is not a camera matrix."""
    k = np.asarray(info.K, dtype=np.float64)
    if k.size != 9 or not np.all(np.isfinite(k)) or k[0] <= 0 or k[4] <= 0:
        raise FrameError(f"info: K {list(info.K)} is not a camera matrix")
    return k.reshape(3, 3)


def _parse(cls: type[RawImage] | type[CameraCalibration]):  # type: ignore[no-untyped-def]
    def decode(data: bytes, received_ns: int) -> tuple[object, int]:
        message = cls()
        try:
            message.ParseFromString(data)
        except DecodeError as exc:
            return FrameError(f"{cls.DESCRIPTOR.name}: does not parse ({exc})"), received_ns
        return message, received_ns

    return decode


class CameraFeed:
    """The frames of one of the daemon's cameras.

    Args:
        session: An open zenoh session (``TetherClient.session``).
        keys: The robot's keys (``TetherClient.keys``).
        camera: The camera's name (``wrist``).
        silence_s: No frame for this long [s] counts as silence.
    """

    def __init__(
        self,
        session: zenoh.Session,
        keys: Keys,
        camera: str = "wrist",
        silence_s: float = DEFAULT_SILENCE_S,
    ) -> None:
        if not silence_s > 0:
            raise ValueError(f"silence_s: {silence_s} is not a positive number of seconds")
        self.silence_s = silence_s
        self._color = Stream(session, keys.camera(camera, "color"), _parse(RawImage), 2, RawImage)
        self._depth = Stream(session, keys.camera(camera, "depth"), _parse(RawImage), 4, RawImage)
        self._info = Stream(
            session, keys.camera(camera, "info"), _parse(CameraCalibration), 2, CameraCalibration
        )
        self._lock = threading.Lock()
        self._opened_ns = time.time_ns()
        self._frames = 0
        self._rejected = 0
        self._last_error = ""

    def status(self) -> FeedStatus:
        newest = self._color.last_arrival_ns
        silent_for = (time.time_ns() - (newest or self._opened_ns)) / 1e9
        with self._lock:
            return FeedStatus(
                self._frames,
                self._rejected,
                silent_for,
                silent_for > self.silence_s,
                self._last_error,
            )

    def frame(self, timeout_s: float | None = None) -> CameraFrame:
        """The next frame that arrives, waiting up to ``timeout_s`` (default: the silence
        threshold). Raises CameraSilentError if none does, and FrameError if it arrives
        but does not decode (it is counted in ``status`` too)."""
        wait = self.silence_s if timeout_s is None else timeout_s
        try:
            color, received = self._color.fresh(timeout_s=wait)
        except TimeoutError:
            silent = self.status().silent_for_s
            raise CameraSilentError(
                f"camera silent: no frame on {self._color.key} for {silent:.1f} s"
            ) from None
        try:
            frame = self._assemble(color, received)
        except FrameError as exc:
            with self._lock:
                self._rejected += 1
                self._last_error = str(exc)
            raise
        with self._lock:
            self._frames += 1
        return frame

    def _assemble(self, color: object, received_ns: int) -> CameraFrame:
        if isinstance(color, FrameError):
            raise color
        assert isinstance(color, RawImage)
        rgb = decode_color(color)
        stamp = color.timestamp.ToNanoseconds()
        depth = self._depth_at(stamp, received_ns)
        if depth.shape != rgb.shape[:2]:
            raise FrameError(f"depth: {depth.shape} does not match color {rgb.shape[:2]}")
        try:
            info, _ = self._info.latest(timeout_s=PAIRING_S)
        except TimeoutError:
            raise FrameError("info: no calibration arrived with the images") from None
        if isinstance(info, FrameError):
            raise info
        assert isinstance(info, CameraCalibration)
        return CameraFrame(rgb, depth, camera_matrix(info), color.frame_id, stamp, received_ns)

    def _depth_at(self, stamp_ns: int, color_received_ns: int) -> NDArray[np.float32]:
        """The depth image of ``stamp_ns``: it follows its colour image on the wire, so
        older ones are passed over and a newer one that came after the colour image means
        it was lost. One that came before it is an earlier frame's whatever its stamp: the
        device clock goes back when the sim resets."""
        deadline = time.monotonic() + PAIRING_S
        while True:
            try:
                item, received_ns = self._depth.next(
                    timeout_s=max(0.0, deadline - time.monotonic())
                )
            except TimeoutError:
                break
            if not isinstance(item, RawImage):
                continue  # did not parse: this stamp's depth may still come
            stamp = item.timestamp.ToNanoseconds()
            if stamp == stamp_ns:
                return decode_depth(item)
            if stamp > stamp_ns and received_ns >= color_received_ns:
                break
        raise FrameError(f"depth: no image with the colour image's stamp {stamp_ns}")

    def close(self) -> None:
        for stream in (self._color, self._depth, self._info):
            stream.close()

    def __enter__(self) -> CameraFeed:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
