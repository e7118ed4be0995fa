"""A camera in a capture process of its own (``drivers.camera_process``): built again from
its config there, it writes every frame into the sink it is given; a camera that cannot
start says why; a capture process that dies is named, with how it ended."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator

import numpy as np
import pytest

from controller.ipc import records
from controller.ipc.frame_sink import RingFrameSink
from controller.ipc.ring import RecordRing
from drivers.camera_process import ProcessCamera
from drivers.config import DeviceConfig
from drivers.errors import DeviceConnectionError, DriverError

W, H = 64, 48
MOCK = DeviceConfig("camera", "mock", {"width": W, "height": H, "wall_distance_m": 0.4})


@pytest.fixture
def ring() -> Iterator[RecordRing]:
    ring = RecordRing.create(records.frame_dtype(H, W), 16)
    yield ring
    ring.close()
    ring.unlink()


def _sink(ring: RecordRing, camera: ProcessCamera) -> RingFrameSink:
    pose = tuple(float(x) for x in camera.flange_to_camera.ravel())
    return RingFrameSink(ring.name, H, W, pose)


def test_the_frames_of_a_camera_in_its_process_reach_the_sink(ring: RecordRing) -> None:
    with ProcessCamera(MOCK) as camera:
        assert (camera.intrinsics.width, camera.intrinsics.height, camera.rate_hz) == (W, H, 30)
        assert camera.stream_into(_sink(ring, camera))
        with pytest.raises(DriverError, match="streams into a sink only"):
            camera.read(timeout_s=0.1)
        deadline = time.monotonic() + 10.0
        while ring.written < 5 and time.monotonic() < deadline:
            camera.wait_stream(timeout_s=0.1)  # alive: returns
        out = np.zeros(16, ring.dtype)
        got = out[: ring.reader(from_start=True).read(out).count]
    assert len(got) >= 5
    assert list(got["sequence"]) == list(range(1, len(got) + 1))  # none lost, in order
    assert (got["depth"] == 400).all()  # the mock's wall, 0.4 m away, in mm counts
    assert np.array_equal(got["flange_to_camera"][0], np.eye(4))


def test_a_camera_that_cannot_start_says_why() -> None:
    camera = ProcessCamera(DeviceConfig("camera", "no-such-camera", {}))
    with pytest.raises(DeviceConnectionError, match="no-such-camera"):
        camera.connect()
    assert not camera.is_connected


def test_a_killed_capture_process_is_named_with_how_it_ended(ring: RecordRing) -> None:
    with ProcessCamera(MOCK) as camera:
        camera.stream_into(_sink(ring, camera))
        pid = camera._process.pid
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(DeviceConnectionError, match="killed by SIGKILL"):
            camera.wait_stream(timeout_s=5.0)
