"""Pictures of the whole scene from its fixed camera (``RigNames.SCENE_CAMERA``), for the
figures of a trial: what a person beside the table saw, next to the wrist camera's frames.

Each picture renders in a render process (``sim.render.RenderWorker``), never on the loop's
interpreter (docs/architecture.md, Processes): the state is copied under the world's lock,
the worker renders it, and the caller (a service thread) waits. The worker holds a copy of
the model, so it starts again when the world reloads (a new scene or look), which takes a
second or two; pictures are for figures, taken a few times a trial.
"""

from __future__ import annotations

import threading
import time

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.render import RenderConfig, RenderWorker
from sim.rig.names import RigNames
from sim.world import SimWorld

#: Sizes a picture may have [px]: 4:3, up to the offscreen buffer's 640×480.
MIN_WIDTH_PX, MAX_WIDTH_PX = 32, 640
RENDER_TIMEOUT_S = 10.0


class SceneSnapshots:
    """``take(width, height)``: the scene camera's colour image now (H, W, 3) uint8, with
    the sim time [s] it shows."""

    def __init__(self, world: SimWorld) -> None:
        self._world = world
        self._lock = threading.Lock()  # one picture at a time
        self._worker: RenderWorker | None = None
        self._model: mujoco.MjModel | None = None

    def take(self, width: int = 320, height: int = 240) -> tuple[float, NDArray[np.uint8]]:
        """Raises ValueError naming a bad size; OSError if the renderer fails."""
        if width * 3 != height * 4 or not MIN_WIDTH_PX <= width <= MAX_WIDTH_PX:
            raise ValueError(f"{width}×{height} is not a 4:3 size from 32×24 to 640×480")
        with self._lock:
            world = self._world
            with world.lock:
                model = world.model
                now = float(world.data.time)
                qpos = world.data.qpos.copy()
                mocap_pos = world.data.mocap_pos.copy()
                mocap_quat = world.data.mocap_quat.copy()
            worker = self._worker_for(model, width, height)
            if not worker.request(now, qpos, mocap_pos, mocap_quat):
                raise OSError("the scene camera's renderer is gone")
            deadline = time.monotonic() + RENDER_TIMEOUT_S
            while worker.poll() is None:
                if time.monotonic() > deadline or not worker.alive:
                    self.close()
                    raise OSError(f"the scene camera rendered nothing in {RENDER_TIMEOUT_S} s")
                time.sleep(0.002)
            return now, worker.frame()[0]

    def _worker_for(self, model: mujoco.MjModel, width: int, height: int) -> RenderWorker:
        worker = self._worker
        size = (width, height)
        if worker is not None and (
            self._model is not model or (worker.config.width, worker.config.height) != size
        ):
            self.close()
            worker = None
        if worker is None:
            config = RenderConfig(RigNames.SCENE_CAMERA, width, height, color_noise_std=0.0)
            worker = RenderWorker(model, config)
            self._worker, self._model = worker, model
        return worker

    def close(self) -> None:
        if self._worker is not None:
            self._worker.close()
        self._worker, self._model = None, None
