"""The sim camera streaming into a sink: its renderer writes every frame there itself, the
very frames ``read`` would have given (same capture times, sequence numbers and pixels, in
a seeded fast-paced run), none from before a reset; and a renderer that dies is said to
have died, by ``wait_stream``."""

from __future__ import annotations

import os
import signal
import time
from typing import Any

import numpy as np
import pytest

from controller.ipc.frame_sink import RingFrameSink
from controller.ipc.ring import RecordRing
from drivers.arm import ControlMode, TorqueCommand
from drivers.errors import DeviceConnectionError, DriverError
from sim.backends.arm import SimArm
from sim.backends.camera import SimCamera
from tests.frame_ring import H, W

STEPS = 400  # 0.4 s of sim time: 12 captures at 30 Hz
RESET_AT_S, LATENCY_S = 0.2, 0.05  # the sim time of the reset; the camera's latency


def _run(world: str, steps: int, ring: RecordRing | None, reset_at: int | None = None) -> Any:
    """Steps a seeded scene with its camera; the frames it delivered to ``read``, by
    sequence (``ring`` None), or how many it delivered (streaming into ``ring``)."""
    seen: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}
    with SimArm(world=world, scene="latch_lock_1", pace="fast", seed=0) as arm:
        with SimCamera(world=world, width=W, height=H, rate_hz=30) as camera:
            if ring is not None:
                assert camera.stream_into(RingFrameSink.for_camera(ring.name, camera))
                with pytest.raises(DriverError, match="streams into a sink"):
                    camera.read(timeout_s=0.1)
            arm.start_control(ControlMode.TORQUE)
            for step in range(steps):
                if step == reset_at:
                    arm.stop_control()
                    arm.reset_simulation(seed=1)
                    arm.start_control(ControlMode.TORQUE)
                arm.read_once()
                arm.write_once(TorqueCommand(np.zeros(7)))
                frame = camera._frame
                if ring is None and frame is not None:
                    seen[frame.sequence] = (frame.time_s, frame.color, frame.depth)
            arm.stop_control()
            delivered = camera._sequence
    return seen if ring is None else delivered


def _ring_frames(ring: RecordRing, count: int) -> np.ndarray:
    deadline = time.monotonic() + 10.0
    while ring.written < count and time.monotonic() < deadline:
        time.sleep(0.01)  # the renderer writes a delivered frame a moment later
    out = np.zeros(ring.capacity, ring.dtype)
    result = ring.reader(from_start=True).read(out)
    return out[: result.count]


def test_a_streamed_run_holds_the_frames_read_would_give(frame_ring: RecordRing) -> None:
    ring = frame_ring
    read = _run("stream-read", STEPS, None)
    delivered = _run("stream-sink", STEPS, ring)
    streamed = _ring_frames(ring, delivered)
    assert len(read) >= 10 and delivered == len(read)
    assert [int(r["sequence"]) for r in streamed] == sorted(read)
    for r in streamed:
        time_s, color, depth = read[int(r["sequence"])]
        assert float(r["time_s"]) == time_s
        assert np.array_equal(r["color"], color) and np.array_equal(r["depth"], depth)


def test_no_frame_from_before_a_reset_is_streamed_after_it(frame_ring: RecordRing) -> None:
    ring = frame_ring
    delivered = _run("stream-reset", STEPS, ring, reset_at=round(RESET_AT_S * 1000))
    streamed = _ring_frames(ring, delivered)
    times = [float(r["time_s"]) for r in streamed]
    assert len(streamed) == delivered
    restart = next(i for i in range(1, len(times)) if times[i] < times[i - 1])
    before, after = times[:restart], times[restart:]
    assert after[0] == before[0], times  # the new world's first capture
    # Each delivered some 50 ms after its capture: none captured later went out before the
    # reset, and none from before the reset after it.
    assert max(before) <= RESET_AT_S - LATENCY_S + 1e-9, times
    assert before == sorted(before) and after == sorted(after), times


def test_a_dead_renderer_is_told_by_wait_stream(frame_ring: RecordRing) -> None:
    ring = frame_ring
    with SimArm(world="stream-kill", scene="empty", pace="fast", seed=0):
        with SimCamera(world="stream-kill", width=W, height=H) as camera:
            camera.stream_into(RingFrameSink.for_camera(ring.name, camera))
            camera.wait_stream(timeout_s=0.05)  # alive: returns
            pid = camera._worker._process.pid
            assert pid is not None
            os.kill(pid, signal.SIGKILL)
            with pytest.raises(DeviceConnectionError, match="renderer died"):
                camera.wait_stream(timeout_s=5.0)
