"""The wrist RealSense D435i in MuJoCo behind the ``RgbdCamera`` interface.

Frames are captured at ``rate_hz`` of sim time. A capture posts the scene's state to a
render process (sim.render); the frame is delivered ``latency_s`` of sim time after its
capture, or when rendering finishes if that is later. In real-time pace a capture that
comes while the renderer is still busy is dropped, as a USB camera drops frames under load.
In fast pace, where sim time runs as fast as the host lets it, the capture waits for the
renderer instead: how many frames a run holds would otherwise depend on the host's speed
(and on whether the loop shares its interpreter), and a seeded run would not hold the same
frames every time.

Streaming into a sink (``stream_into``), the render process keeps the pixels and writes each
frame into the sink when it is delivered: the physics side only posts captures and says
which frame is due, a few bytes on a pipe, so no frame passes through its interpreter.
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from drivers.camera import D435I_640X480, CameraIntrinsics, FrameSink, RgbdCamera, RgbdFrame
from drivers.errors import DeviceConnectionError, DeviceTimeoutError, DriverError
from sim.appearance.look import CameraNoise
from sim.backends._world_device import WorldAttachment
from sim.render import RenderConfig, RenderWorker
from sim.rig.hand import flange_to_hand
from sim.rig.names import RigNames
from sim.world import Pace

#: How long a fast-paced capture waits for the renderer's previous frame [s of wall time].
RENDER_WAIT_S = 2.0
#: How often ``wait_stream`` looks again while the renderer restarts on a new model [s].
RESTART_CHECK_S = 0.1
#: A finished capture waiting for delivery: its time [s], its render's number, and its
#: colour and depth unless the renderer keeps them (streaming into a sink).
Pending = tuple[float, int, tuple[NDArray[np.uint8], NDArray[np.uint16]] | None]


class SimCamera(RgbdCamera):
    """Args:
    world, scene, pace, seed: The shared sim world (see ``sim.backends``).
    width, height: Image size [px]; the D435i lens is scaled to it (640×480 native).
    rate_hz: Capture rate [Hz], at most 30.
    latency_s: Exposure-to-delivery delay [s] in sim time.
    """

    portable = False  # it renders its world, which lives in the process holding it

    def __init__(
        self,
        world: str = "default",
        scene: str | Path | None = None,
        pace: Pace | str | None = None,
        seed: int | None = None,
        width: int = 320,
        height: int = 240,
        rate_hz: float = 30.0,
        latency_s: float = 0.05,
    ) -> None:
        super().__init__()
        if not 0 < rate_hz <= 30.0:
            raise ValueError(f"rate_hz: {rate_hz} outside (0, 30]")
        if width * 3 != height * 4 or not 32 <= width <= 640:
            raise ValueError(f"width, height: {width}×{height} is not a 4:3 size up to 640×480")
        self._attachment = WorldAttachment(world, scene, pace, seed)
        self._intrinsics = D435I_640X480.scaled(width, height)
        self._rate_hz = float(rate_hz)
        self._latency_s = float(latency_s)
        self._frame: RgbdFrame | None = None
        self._pending: deque[Pending] = deque()
        self._sink: FrameSink | None = None
        self._new_frame = threading.Condition()
        self._sequence = 0
        self._restarting = False
        self.dropped_frames = 0

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    @property
    def rate_hz(self) -> float:
        return self._rate_hz

    @property
    def flange_to_camera(self) -> NDArray[np.float64]:
        """Known once connected: the scene's rig holds the camera's mount."""
        self._require_connected()
        return flange_to_hand() @ self._hand_to_optical

    def _connect(self) -> None:
        self._world = self._attachment.open()
        os.environ.setdefault("MUJOCO_GL", "egl")
        try:
            self._start_worker()
            # The worker took seconds to start, outside the world's lock: a scene or a look
            # loaded meanwhile is not in its copy of the model, and this camera was not yet
            # told. Hooked in under the lock, it starts again on the model now loaded.
            with self._world.lock:
                self._world.add_step_hook(self._tick)
                self._world.add_reset_listener(self._on_reset)
                if self._worker_model is not self._world.model:  # rare: holds the lock
                    self._on_reset(reloaded=True)
        except Exception:
            self._attachment.release()
            raise

    def _on_reset(self, reloaded: bool) -> None:
        self._pending.clear()
        self._next_capture = float(self._world.data.time)
        if self._sink is not None and not reloaded:
            self._worker.drop()
        if reloaded:  # the renderer holds a copy of the old model
            self._restarting = True  # a renderer closed on purpose has not died
            try:
                self._worker.close()
                self._start_worker()
            finally:
                self._restarting = False

    def _start_worker(self) -> None:
        world = self._world
        self._hand_to_optical = world.scene.rig.camera.hand_to_optical()
        look = world.scene.look  # a randomized look draws the camera's noise too
        noise = look.camera if look is not None and look.camera is not None else CameraNoise()
        config = RenderConfig(
            RigNames.CAMERA,
            self._intrinsics.width,
            self._intrinsics.height,
            self._intrinsics.depth_scale_m,
            int(world.rng("camera").integers(2**31)),
            color_noise_std=noise.color_std,
            depth_noise_scale=noise.depth_scale,
        )
        try:
            self._worker_model = world.model
            self._worker = RenderWorker(world.model, config)
        except OSError as exc:
            raise DeviceConnectionError(f"sim camera could not start its renderer: {exc}") from exc
        if self._sink is not None:
            self._worker.stream_into(self._sink)
        self._next_capture = float(world.data.time)

    def _close(self) -> None:
        self._world.remove_reset_listener(self._on_reset)
        self._world.remove_step_hook(self._tick)
        self._worker.close()
        self._sink = None
        self._attachment.release()

    def _stream_into(self, sink: FrameSink) -> bool:
        with self._world.lock:  # not between a tick's poll and its delivery
            self._sink = sink
            self._worker.stream_into(sink)
        return True

    def _wait_stream(self, timeout_s: float) -> None:
        if self._sink is None:
            raise DriverError("the sim camera streams into no sink")
        worker = self._worker
        if not worker.wait_exit(timeout_s):
            return
        if self._restarting or self._worker is not worker:  # replaced on a new model
            time.sleep(min(timeout_s, RESTART_CHECK_S))
        else:
            raise DeviceConnectionError("the sim camera's renderer died")

    def _tick(self) -> None:
        """Step hook: capture on schedule, collect finished renders, deliver on time."""
        d = self._world.data
        now = float(d.time)
        capture = now + 1e-9 >= self._next_capture
        wait_s = RENDER_WAIT_S if capture and self._world.pace is Pace.FAST else 0.0
        captured = self._worker.poll(wait_s)
        # A frame captured after now was posted before a reset, in the old world: delivered,
        # it would hold every later frame back until the new clock caught up with it.
        if captured is not None and captured <= now + 1e-9:
            pixels = None if self._sink is not None else self._worker.frame()
            self._pending.append((captured, self._worker.render_number, pixels))
        if self._pending and self._pending[0][0] + self._latency_s <= now + 1e-9:
            captured, number, pixels = self._pending.popleft()
            self._sequence += 1
            if pixels is None:
                self._worker.deliver(number, self._sequence)
            else:
                with self._new_frame:
                    frame = RgbdFrame(captured, self._sequence, *pixels, self._intrinsics)
                    self._frame = frame
                    self._new_frame.notify_all()
        if capture:
            self._next_capture += 1.0 / self._rate_hz
            if not self._worker.request(now, d.qpos, d.mocap_pos, d.mocap_quat):
                self.dropped_frames += 1

    def _read(self, timeout_s: float) -> RgbdFrame:
        if self._sink is not None:
            raise DriverError("the sim camera streams into a sink: its frames are there")
        deadline = time.perf_counter() + timeout_s
        last = self._frame.sequence if self._frame is not None else 0
        with self._new_frame:
            while self._frame is None or self._frame.sequence == last:
                if not self._worker.alive and not self._restarting:  # gone: not just late
                    raise DeviceConnectionError("the sim camera's renderer died")
                remaining = deadline - time.perf_counter()
                if remaining <= 0:
                    raise DeviceTimeoutError(f"no camera frame within {timeout_s} s")
                self._new_frame.wait(min(remaining, 0.05))
            return self._frame
