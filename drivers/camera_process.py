"""Any camera whose driver can be built from its ``DeviceConfig``, run in a process of its
own that writes every frame into a sink (``drivers.camera.FrameSink``).

A camera read in the process that holds the devices costs that process' interpreter each
frame's copies and its driver's Python (pyrealsense2's frame objects, the alignment's
arrays): there, the 1 kHz loop's (docs/architecture.md, "Processes"). ``ProcessCamera``
spawns a process that builds, connects and reads the camera, and writes each frame into
the sink it is given; the holding process only waits (outside the interpreter lock) to say
when that process died.

Hand-written rather than a ``multiprocessing.Pool`` or ``concurrent.futures`` worker: those
run tasks that return, while this is one long stream whose death must be seen and named,
and whose process must leave when its parent does (``drivers.child_process``).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from multiprocessing.connection import Connection, wait
from typing import Any

import numpy as np
from numpy.typing import NDArray

from drivers.camera import CameraIntrinsics, FrameSink, RgbdCamera, RgbdFrame
from drivers.child_process import PARENT_CHECK_S, exit_with_parent, orphaned
from drivers.config import DeviceConfig
from drivers.errors import DeviceConnectionError, DeviceTimeoutError, DriverError

#: How long the camera may take to connect in its process [s]: the interpreter and the
#: driver's imports, then a RealSense pipeline's start (a few seconds).
CONNECT_TIMEOUT_S = 30.0
#: How long ``close`` waits for the process to close its camera and end [s].
CLOSE_TIMEOUT_S = 5.0
_STOP = "stop"


class ProcessCamera(RgbdCamera):
    """Args:
    config: The camera's kind, backend and parameters, built again in the process
        (``DeviceConfig.create``).
    """

    backend = "process"

    def __init__(self, config: DeviceConfig) -> None:
        super().__init__()
        self._config = config
        self._process: Any = None
        self._conn: Connection | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        self._require_connected()
        return self._started[0]

    @property
    def rate_hz(self) -> float:
        self._require_connected()
        return self._started[1]

    @property
    def flange_to_camera(self) -> NDArray[np.float64]:
        self._require_connected()
        return self._started[2].copy()

    def _connect(self) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._process = ctx.Process(
            target=_capture_main,
            args=(self._config, child, os.getpid()),
            name=f"tether-camera-{self._config.backend}",
            daemon=True,
        )
        self._process.start()
        child.close()
        try:
            if not self._conn.poll(CONNECT_TIMEOUT_S):
                raise DeviceConnectionError(
                    f"the camera's process did not connect it within {CONNECT_TIMEOUT_S:g} s"
                )
            reply = self._conn.recv()
        except (EOFError, OSError):
            reply = ("failed", f"the camera's process ended ({self._ending()})")
        except DriverError:
            self._stop_process()
            raise
        if reply[0] == "failed":
            self._stop_process()
            raise DeviceConnectionError(reply[1])
        self._started: tuple[CameraIntrinsics, float, NDArray[np.float64]] = reply[1:]

    def _stream_into(self, sink: FrameSink) -> bool:
        assert self._conn is not None
        self._conn.send(sink)
        return True

    def _wait_stream(self, timeout_s: float) -> None:
        assert self._conn is not None
        if not wait([self._process.sentinel, self._conn], timeout_s):
            return
        try:
            said = self._conn.recv() if self._conn.poll() else None  # ("stopped", why)
        except (EOFError, OSError):
            said = None  # it ended without a word: killed
        if said is not None:
            raise DeviceConnectionError(str(said[1]))
        raise DeviceConnectionError(f"the camera's process ended ({self._ending()})")

    def _ending(self) -> str:
        """How the process ended, once it has."""
        self._process.join(1.0)
        code = self._process.exitcode
        if code is None:
            return "still running"
        if code < 0:
            return f"killed by {signal.Signals(-code).name}"
        return f"exit status {code}"

    def _read(self, timeout_s: float) -> RgbdFrame:
        raise DriverError("a camera in a process of its own streams into a sink only")

    def _close(self) -> None:
        self._stop_process()

    def _stop_process(self) -> None:
        if self._conn is not None:
            try:
                self._conn.send(_STOP)
            except OSError:
                pass  # it is gone
        self._process.join(CLOSE_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
            self._process.join(CLOSE_TIMEOUT_S)
        if self._conn is not None:
            self._conn.close()


def _capture_main(config: DeviceConfig, conn: Connection, parent_pid: int) -> None:
    """Build and connect the camera, say so, take the sink, and write each frame into it
    until told to stop, the camera fails, or the parent is gone."""
    exit_with_parent(parent_pid)
    try:
        camera = config.create()
        assert isinstance(camera, RgbdCamera)
        camera.connect()
    except Exception as exc:  # whatever it was, the parent is told why
        conn.send(("failed", f"{type(exc).__name__}: {exc}"))
        return
    try:
        conn.send(("started", camera.intrinsics, camera.rate_hz, camera.flange_to_camera))
        while not conn.poll(PARENT_CHECK_S):
            if orphaned(parent_pid):
                return
        sink = conn.recv()
        if sink == _STOP:
            return
        write = sink()
        while not conn.poll():
            try:
                frame = camera.read(timeout_s=1.0)
            except DeviceTimeoutError:
                continue
            write(frame.time_s, frame.sequence, frame.color, frame.depth)
    except DriverError as exc:  # before OSError: a lost connection is both
        conn.send(("stopped", str(exc)))
    except (EOFError, OSError):
        return  # the parent's end is gone
    except Exception as exc:  # a frame the sink refused (another size, say)
        conn.send(("stopped", repr(exc)))
    finally:
        camera.close()
