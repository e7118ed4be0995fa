"""The camera feed a vision process reads: frames decoded and paired, bad frames named, and
a camera that goes quiet reported as silent, then as back, against a stand-in publisher."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
import zenoh
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from google.protobuf.timestamp_pb2 import Timestamp

from controller.daemon.camera import _millimetres
from controller.protocol.keys import Keys
from controller.protocol.wire import encoding_of
from controller.transport import TransportConfig
from drivers.camera import CameraIntrinsics, RgbdFrame
from tether.commands.vision import watch
from vision.camera_feed import (
    CameraFeed,
    CameraSilentError,
    FrameError,
    camera_matrix,
    decode_color,
    decode_depth,
)

W, H = 8, 6


def color_image(width: int = W, height: int = H, encoding: str = "rgb8") -> RawImage:
    data = np.arange(width * height * 3, dtype=np.uint8).tobytes()
    return RawImage(width=width, height=height, encoding=encoding, step=3 * width, data=data)


def depth_image(millimetres: int = 750) -> RawImage:
    depth = np.full((H, W), millimetres, np.uint16)
    depth[0, 0] = 0  # a hole
    return RawImage(width=W, height=H, encoding="16UC1", step=2 * W, data=depth.tobytes())


def test_images_decode_to_rgb_and_metres_with_holes_as_nan() -> None:
    rgb = decode_color(color_image())
    assert rgb.shape == (H, W, 3) and rgb[0, 1, 0] == 3
    depth = decode_depth(depth_image(750))
    assert depth.shape == (H, W) and np.isnan(depth[0, 0]) and np.isclose(depth[1, 1], 0.75)
    metres = np.full((H, W), 1.25, np.float32)
    floats = RawImage(width=W, height=H, encoding="32FC1", step=4 * W, data=metres.tobytes())
    assert np.isclose(decode_depth(floats)[2, 3], 1.25)


@pytest.mark.parametrize(
    ("image", "reason"),
    [
        (color_image(encoding="bgr8"), "encoding 'bgr8'"),
        (RawImage(width=W, height=H, encoding="rgb8", step=3 * W, data=b"\0" * 10), "10 bytes"),
        (RawImage(width=W, height=H, encoding="rgb8", step=5, data=b""), "step 5"),
        (RawImage(width=0, height=H, encoding="rgb8", step=0, data=b""), "is no image"),
    ],
)
def test_a_bad_colour_image_is_named(image: RawImage, reason: str) -> None:
    with pytest.raises(FrameError, match=reason):
        decode_color(image)


def test_a_calibration_without_a_camera_matrix_is_named() -> None:
    assert camera_matrix(CameraCalibration(K=[500, 0, 4, 0, 500, 3, 0, 0, 1]))[0, 0] == 500
    with pytest.raises(FrameError, match="not a camera matrix"):
        camera_matrix(CameraCalibration(K=[0.0] * 9))
    with pytest.raises(FrameError, match="not a camera matrix"):
        camera_matrix(CameraCalibration())


class StandInCamera:
    """Publishes colour, depth and calibration on a robot's camera keys at ``rate_hz``
    while ``running`` is set, stamped with the wall clock plus ``offset_ns``."""

    def __init__(self, session: zenoh.Session, keys: Keys, rate_hz: float = 20.0) -> None:
        self._pubs = {
            stream: session.declare_publisher(
                keys.camera("wrist", stream),
                encoding=encoding_of(CameraCalibration if stream == "info" else RawImage),
            )
            for stream in ("color", "depth", "info")
        }
        self.running = threading.Event()
        self.running.set()
        self._closed = threading.Event()
        self._period = 1.0 / rate_hz
        self.offset_ns = 0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._closed.is_set():
            if self.running.is_set():
                stamp = Timestamp()
                stamp.FromNanoseconds(time.time_ns() + self.offset_ns)
                color, depth = color_image(), depth_image()
                color.timestamp.CopyFrom(stamp)
                depth.timestamp.CopyFrom(stamp)
                info = CameraCalibration(timestamp=stamp, K=[500, 0, 4, 0, 500, 3, 0, 0, 1])
                for stream, message in (("color", color), ("depth", depth), ("info", info)):
                    self._pubs[stream].put(message.SerializeToString())
            time.sleep(self._period)

    def close(self) -> None:
        self._closed.set()
        self._thread.join(2.0)
        for pub in self._pubs.values():
            pub.undeclare()


@pytest.fixture
def camera_and_feed() -> Iterator[tuple[StandInCamera, CameraFeed]]:
    keys = Keys("feedtest")
    endpoint = "tcp/127.0.0.1:17911"
    with (
        TransportConfig(listen=(endpoint,)).open("daemon") as pub_side,
        TransportConfig(connect=(endpoint,)).open("client") as sub_side,
    ):
        camera = StandInCamera(pub_side, keys)
        feed = CameraFeed(sub_side, keys, silence_s=0.5)
        try:
            yield camera, feed
        finally:
            feed.close()
            camera.close()


def test_a_feed_pairs_frames_and_reports_a_silence_and_the_return(
    camera_and_feed: tuple[StandInCamera, CameraFeed],
) -> None:
    camera, feed = camera_and_feed
    frame = feed.frame(timeout_s=5.0)
    assert frame.color.shape == (H, W, 3) and np.isclose(frame.depth_m[1, 1], 0.75)
    assert frame.camera_matrix[0, 0] == 500
    assert not feed.status().silent
    camera.running.clear()
    with pytest.raises(CameraSilentError, match="camera silent"):
        feed.frame(timeout_s=1.0)
    status = feed.status()
    assert status.silent and status.silent_for_s > 0.5
    camera.running.set()
    feed.frame(timeout_s=5.0)
    assert not feed.status().silent


def test_a_frame_pairs_when_the_device_clock_went_back(
    camera_and_feed: tuple[StandInCamera, CameraFeed],
) -> None:
    """A sim reset puts the device clock back: the depth images still queued from before
    have later stamps than the first colour image after it, and must not count as its
    depth lost."""
    camera, feed = camera_and_feed
    first = feed.frame(timeout_s=5.0)
    time.sleep(0.3)  # a few frames' depth images queue up unread
    camera.running.clear()
    time.sleep(0.1)
    camera.offset_ns = -10_000_000_000
    camera.running.set()
    after = feed.frame(timeout_s=5.0)
    assert after.stamp_ns < first.stamp_ns and feed.status().rejected == 0


def test_watch_tells_of_each_silence_once(
    camera_and_feed: tuple[StandInCamera, CameraFeed],
) -> None:
    camera, feed = camera_and_feed
    feed.frame(timeout_s=5.0)
    lines: list[str] = []
    pause = threading.Timer(0.5, camera.running.clear)
    resume = threading.Timer(2.0, camera.running.set)
    pause.start()
    resume.start()
    summary = watch(feed, seconds=3.5, every_s=100.0, say=lines.append)
    assert [line.split(":")[0].split(" after")[0] for line in lines] == [
        "camera silent",
        "camera resumed",
    ], lines
    assert len(summary.silences) == 1 and 1.0 < summary.silences[0]["duration_s"] < 2.5
    assert summary.frames > 10 and summary.rejected == 0


def test_depth_counted_in_tenths_of_a_millimetre_reaches_the_feed_in_metres() -> None:
    """A D405 counts depth in 0.1 mm; the daemon publishes millimetres, as REP 118 has it."""
    intrinsics = CameraIntrinsics(W, H, 500.0, 500.0, 4.0, 3.0, depth_scale_m=1e-4)
    counts = np.full((H, W), 7500, np.uint16)
    counts[0, 0] = 0
    frame = RgbdFrame(0.0, 1, np.zeros((H, W, 3), np.uint8), counts, intrinsics)
    published = RawImage(
        width=W, height=H, encoding="16UC1", step=2 * W, data=_millimetres(frame).tobytes()
    )
    depth = decode_depth(published)
    assert np.isclose(depth[1, 1], 0.75) and np.isnan(depth[0, 0])
