"""Offscreen RGB-D rendering of the wrist camera, in a worker process.

Rendering shares the GIL with the 1 kHz loop if it runs in a thread, and wrecks the loop's
timing (docs/architecture.md, Processes), so the camera renders in its own process: the physics side
posts the generalised positions of a capture, the worker renders colour and z-depth into
shared memory, adds D435i-like noise, and signals completion.

Streaming into a sink (``drivers.camera.FrameSink``), the worker keeps each frame it
rendered and writes it into the sink itself when the physics side says it is delivered
(``deliver``): the pixels then never enter the physics side's interpreter, which is the
1 kHz loop's in the daemon. Otherwise the physics side copies each frame out (``frame``).

Requests and completions travel as bytes on two pipes, never through multiprocessing's
Event: its set() waits for every waiter to wake and acknowledge, and its is_set() takes a
lock the other side may hold, so a renderer that stalls (stopped, swapped out, stuck in a
driver) would stall the physics step that posts to it, and with it the 1 kHz loop. A pipe
write of a few bytes to an idle reader never blocks, and the physics side only polls.

The worker exits when its parent does, however the parent ends (``drivers.child_process``).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import struct
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.shared_memory import SharedMemory
from multiprocessing.synchronize import Event

import mujoco
import numpy as np
from numpy.typing import NDArray

from drivers.camera import FrameSink, FrameWriter
from drivers.child_process import PARENT_CHECK_S, exit_with_parent, orphaned

#: RealSense D435 depth noise model: sigma_z = z² · subpixel / (focal · baseline).
D435_BASELINE_M = 0.050
D435_DEPTH_FOCAL_PX = 383.0
D435_SUBPIXEL = 0.08
D435_MIN_Z_M = 0.105
D435_MAX_Z_M = 10.0
COLOR_NOISE_STD = 2.0  # [intensity levels]
STARTUP_TIMEOUT_S = 60.0
_RENDER, _STOP = b"r", b"s"
#: Streaming: the sink (pickled) follows; a delivered frame's render number and sequence
#: follow; drop the frames kept. A render request carries its number.
_STREAM, _DELIVER, _DROP = b"i", b"d", b"c"
_NUMBER, _DELIVERY = struct.Struct("<q"), struct.Struct("<qq")
#: Rendered frames a streaming worker keeps for delivery: the loop delivers each some 50 ms
#: after its capture, so two or three are ever waiting.
KEPT_FRAMES = 8


@dataclass(frozen=True)
class RenderConfig:
    """``color_noise_std`` [intensity levels] and ``depth_noise_scale`` (a factor on the
    D435 model's sigma) are the camera's noise; a randomized look draws them
    (sim.appearance)."""

    camera: str
    width: int
    height: int
    depth_scale_m: float = 0.001
    seed: int = 0
    color_noise_std: float = COLOR_NOISE_STD
    depth_noise_scale: float = 1.0


def depth_noise_std_m(depth_m: NDArray[np.float32], width: int) -> NDArray[np.float32]:
    """Per-pixel depth noise [m] of a D435 at ``depth_m``, for an image ``width`` px wide."""
    focal = D435_DEPTH_FOCAL_PX * width / 640.0
    return (depth_m**2) * (D435_SUBPIXEL / (focal * D435_BASELINE_M))


class FrameRenderer:
    """Renders colour (H, W, 3) uint8 and z-depth (H, W) uint16 counts for a model state."""

    def __init__(self, model: mujoco.MjModel, config: RenderConfig) -> None:
        self._model = model
        self._data = mujoco.MjData(model)
        self._config = config
        self._color = mujoco.Renderer(model, config.height, config.width)
        self._depth = mujoco.Renderer(model, config.height, config.width)
        self._depth.enable_depth_rendering()
        self._rng = np.random.default_rng(config.seed)

    def render(
        self,
        qpos: NDArray[np.float64],
        mocap_pos: NDArray[np.float64],
        mocap_quat_wxyz: NDArray[np.float64],
    ) -> tuple[NDArray[np.uint8], NDArray[np.uint16]]:
        d = self._data
        d.qpos[:] = qpos
        d.mocap_pos[:] = mocap_pos
        d.mocap_quat[:] = mocap_quat_wxyz
        mujoco.mj_kinematics(self._model, d)
        mujoco.mj_camlight(self._model, d)
        cfg = self._config
        self._color.update_scene(d, camera=cfg.camera)
        color = self._color.render().astype(np.float32)
        self._depth.update_scene(d, camera=cfg.camera)
        depth = self._depth.render()
        color += self._rng.normal(0.0, cfg.color_noise_std, color.shape).astype(np.float32)
        depth = depth + self._rng.standard_normal(depth.shape).astype(np.float32) * (
            cfg.depth_noise_scale * depth_noise_std_m(depth, cfg.width)
        )
        counts = np.rint(depth / cfg.depth_scale_m)
        counts[(depth < D435_MIN_Z_M) | (depth > D435_MAX_Z_M)] = 0
        return (
            np.clip(color, 0, 255).astype(np.uint8),
            counts.astype(np.uint16),
        )

    def close(self) -> None:
        self._color.close()
        self._depth.close()


class RenderWorker:
    """A process owning a FrameRenderer. ``request`` posts a state; ``poll`` collects."""

    def __init__(self, model: mujoco.MjModel, config: RenderConfig) -> None:
        self.config = config
        h, w = config.height, config.width
        nq, nmocap = model.nq, model.nmocap
        self._state_shm = SharedMemory(create=True, size=8 * (nq + 7 * nmocap + 1))
        self._color_shm = SharedMemory(create=True, size=h * w * 3)
        self._depth_shm = SharedMemory(create=True, size=h * w * 2)
        self._state = np.ndarray((nq + 7 * nmocap + 1,), np.float64, self._state_shm.buf)
        self._color = np.ndarray((h, w, 3), np.uint8, self._color_shm.buf)
        self._depth = np.ndarray((h, w), np.uint16, self._depth_shm.buf)
        ctx = mp.get_context("spawn")
        wake, self._request = ctx.Pipe(duplex=False)  # physics -> worker: "render" or "stop"
        self._done, done = ctx.Pipe(duplex=False)  # worker -> physics: a frame is ready
        ready = ctx.Event()
        self._nq, self._nmocap = nq, nmocap
        self.busy = False
        #: The number of the last render requested: the one ``poll`` finishes.
        self.render_number = 0
        self._process = ctx.Process(
            target=_worker_main,
            args=(
                model,
                config,
                self._state_shm.name,
                self._color_shm.name,
                self._depth_shm.name,
                wake,
                done,
                ready,
                os.getpid(),
            ),
            name=f"tether-render-{config.camera}",
            daemon=True,
        )
        self._process.start()
        wake.close()  # the worker's ends
        done.close()
        # Like a camera pipeline's start(): return once frames can be produced.
        if not ready.wait(STARTUP_TIMEOUT_S):
            self.close()
            raise OSError(f"render worker did not start within {STARTUP_TIMEOUT_S} s")

    def request(
        self,
        time_s: float,
        qpos: NDArray[np.float64],
        mocap_pos: NDArray[np.float64],
        mocap_quat_wxyz: NDArray[np.float64],
    ) -> bool:
        """Post a capture if the worker is idle. Returns False (frame dropped) if busy."""
        if self.busy:
            return False
        nq, nm = self._nq, self._nmocap
        self._state[0] = time_s
        self._state[1 : 1 + nq] = qpos
        self._state[1 + nq : 1 + nq + 3 * nm] = mocap_pos.reshape(-1)
        self._state[1 + nq + 3 * nm :] = mocap_quat_wxyz.reshape(-1)
        try:
            self._request.send_bytes(_RENDER + _NUMBER.pack(self.render_number + 1))
        except OSError:
            return False  # the worker is gone: ``alive`` says so
        self.render_number += 1
        self.busy = True
        return True

    def poll(self, timeout_s: float = 0.0) -> float | None:
        """The capture time [s] of the frame finished within ``timeout_s`` [s], else None.
        Its pixels are ``frame()``, or kept by a streaming worker for ``deliver``."""
        if not self.busy:
            return None
        try:
            if not self._done.poll(timeout_s):
                return None
            self._done.recv_bytes()
        except (EOFError, OSError):  # the worker died mid-frame: ``alive`` says so
            return None
        self.busy = False
        return float(self._state[0])

    def frame(self) -> tuple[NDArray[np.uint8], NDArray[np.uint16]]:
        """Copies of the colour and depth of the frame ``poll`` last returned (not
        streaming)."""
        return self._color.copy(), self._depth.copy()

    def stream_into(self, sink: FrameSink) -> None:
        """From the next capture on, keep each frame for ``deliver`` into ``sink``."""
        self._send(_STREAM + pickle.dumps(sink))

    def deliver(self, render_number: int, sequence: int) -> None:
        """Write the kept frame of render ``render_number`` into the sink as frame
        ``sequence``; frames kept from earlier renders were never delivered (captured
        before a reset) and are dropped."""
        self._send(_DELIVER + _DELIVERY.pack(render_number, sequence))

    def drop(self) -> None:
        """Drop the kept frames (a reset: they show the world before it)."""
        self._send(_DROP)

    def _send(self, message: bytes) -> None:
        try:
            self._request.send_bytes(message)
        except OSError:
            pass  # the worker is gone: ``alive`` says so

    @property
    def alive(self) -> bool:
        return self._process.is_alive()

    def wait_exit(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` [s] (outside the interpreter lock) for the worker to
        end; True if it has."""
        return bool(wait([self._process.sentinel], timeout_s))

    def close(self) -> None:
        try:
            self._request.send_bytes(_STOP)
        except OSError:
            pass  # the worker is gone
        self._process.join(timeout=5)
        if self._process.is_alive():
            self._process.kill()
        self._request.close()
        self._done.close()
        for shm in (self._state_shm, self._color_shm, self._depth_shm):
            shm.close()
            shm.unlink()


#: A frame rendered for delivery: its render number, capture time [s], colour and depth.
Kept = tuple[int, float, NDArray[np.uint8], NDArray[np.uint16]]


def _deliver(kept: deque[Kept], number: int, sequence: int, write: FrameWriter) -> None:
    """Write the kept frame of render ``number``. Earlier ones were never delivered
    (captured before a reset) and go; a later one stays (``number`` was rendered before the
    sink came, and is not kept)."""
    while kept and kept[0][0] <= number:
        rendered, captured, color, depth = kept.popleft()
        if rendered == number:
            write(captured, sequence, color, depth)


def _schedule_as_batch() -> None:
    """SCHED_BATCH for this process' threads and the llvmpipe threads it starts. Rendering is
    CPU-bound (some 0.7 of a core at 15 Hz); a batch task keeps its share of the CPU but does
    not preempt a running task when it wakes, here the control loop spinning to its next 1 ms
    slot. Five A/B pairs of ``tether bench loop --camera``: a late fraction of 0.0059–0.0137
    against 0.0079–0.0136, lower in four, the camera at 15 Hz in all (docs/architecture.md,
    "The loop in a process of its own"). No privilege is needed; where the policy is
    refused, the renderer runs as a normal task."""
    try:
        threads = [int(tid) for tid in os.listdir("/proc/self/task")]  # numpy's pool's too
        for tid in threads:
            os.sched_setscheduler(tid, os.SCHED_BATCH, os.sched_param(0))
    except (AttributeError, OSError):  # not Linux
        pass


def _worker_main(
    model: mujoco.MjModel,
    config: RenderConfig,
    state_name: str,
    color_name: str,
    depth_name: str,
    wake: Connection,
    done: Connection,
    ready: Event,
    parent_pid: int,
) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    _schedule_as_batch()
    h, w = config.height, config.width
    nq, nm = model.nq, model.nmocap
    state_shm, color_shm, depth_shm = (
        SharedMemory(name=state_name),
        SharedMemory(name=color_name),
        SharedMemory(name=depth_name),
    )
    state = np.ndarray((nq + 7 * nm + 1,), np.float64, state_shm.buf)
    color_out = np.ndarray((h, w, 3), np.uint8, color_shm.buf)
    depth_out = np.ndarray((h, w), np.uint16, depth_shm.buf)
    renderer = FrameRenderer(model, config)
    exit_with_parent(parent_pid)
    ready.set()
    write: FrameWriter | None = None  # streaming into a sink
    kept: deque[Kept] = deque(maxlen=KEPT_FRAMES)
    try:
        while True:
            if not wake.poll(PARENT_CHECK_S):
                if orphaned(parent_pid):
                    break
                continue
            message = wake.recv_bytes()
            kind = message[:1]
            if kind == _STOP or orphaned(parent_pid):
                break
            if kind == _STREAM:
                write = pickle.loads(message[1:])()
            elif kind == _DROP:
                kept.clear()
            elif kind == _DELIVER and write is not None:
                number, sequence = _DELIVERY.unpack(message[1:])
                _deliver(kept, number, sequence, write)
            elif kind == _RENDER:
                (number,) = _NUMBER.unpack(message[1:])
                qpos = state[1 : 1 + nq]
                mocap_pos = state[1 + nq : 1 + nq + 3 * nm].reshape(nm, 3)
                mocap_quat_wxyz = state[1 + nq + 3 * nm :].reshape(nm, 4)
                color, depth = renderer.render(qpos, mocap_pos, mocap_quat_wxyz)
                if write is None:
                    color_out[:] = color
                    depth_out[:] = depth
                else:
                    kept.append((number, float(state[0]), color, depth))
                done.send_bytes(_RENDER)
    finally:
        renderer.close()
        del state, color_out, depth_out
        for shm in (state_shm, color_shm, depth_shm):
            shm.close()
