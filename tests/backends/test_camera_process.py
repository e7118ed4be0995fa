"""A camera in a capture process of its own (``drivers.camera_process``): built again from
its config there, it writes every frame into the sink it is given; a camera that cannot
start says why; a capture process that dies is named, with how it ended."""

from __future__ import annotations

import os
import signal
import time
from types import SimpleNamespace

import numpy as np
import pytest

from controller.daemon.loop_process import LoopHost, StartCamera
from controller.ipc.frame_sink import RingFrameSink
from controller.ipc.ring import RecordRing
from drivers.camera_process import ProcessCamera
from drivers.config import DeviceConfig
from drivers.errors import DeviceConnectionError, DriverError
from tests.frame_ring import H, W

MOCK = DeviceConfig("camera", "mock", {"width": W, "height": H, "wall_distance_m": 0.4})


def test_the_frames_of_a_camera_in_its_process_reach_the_sink(frame_ring: RecordRing) -> None:
    ring = frame_ring
    with ProcessCamera(MOCK) as camera:
        assert (camera.intrinsics.width, camera.intrinsics.height, camera.rate_hz) == (W, H, 30)
        assert camera.stream_into(RingFrameSink.for_camera(ring.name, camera))
        with pytest.raises(DriverError, match="streams into a sink only"):
            camera.read(timeout_s=0.1)
        deadline = time.monotonic() + 10.0
        while ring.written < 5 and time.monotonic() < deadline:
            camera.wait_stream(timeout_s=0.1)  # alive: returns
        out = np.zeros(ring.capacity, ring.dtype)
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


def test_a_killed_capture_process_is_named_with_how_it_ended(frame_ring: RecordRing) -> None:
    ring = frame_ring
    with ProcessCamera(MOCK) as camera:
        camera.stream_into(RingFrameSink.for_camera(ring.name, camera))
        pid = camera._process.pid
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(DeviceConnectionError, match="killed by SIGKILL"):
            camera.wait_stream(timeout_s=5.0)


def test_the_loop_process_starts_its_camera_once(frame_ring: RecordRing) -> None:
    devices = SimpleNamespace(camera=ProcessCamera(MOCK), camera_config=MOCK)
    events = SimpleNamespace(publish=lambda *args: None)
    host = LoopHost(None, devices, None, None, events)  # type: ignore[arg-type]
    try:
        assert StartCamera(frame_ring.name).run(host) == ""
        assert StartCamera(frame_ring.name).run(host) == (
            "the camera was started already (the daemon starts it once)"
        )
    finally:
        host.stopping.set()
        camera = host.devices.camera
        assert camera is not None
        camera.close()
