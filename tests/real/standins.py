"""Wire-level stand-ins shared by the tests of one process, started on first use.

- ``FrankySim``: franky-sim in a subprocess (libfranka's protocol on TCP 1337/1338 of a
  loopback address), with the Panda's reflexes and the Franka Hand's grasp and homing
  emulated (``franky_sim_server.py``).
- ``shared_*()``: one instance of each stand-in for a whole test run (a real robot, too,
  keeps its state between connections), stopped at exit.

Each raises StandinUnavailableError, with the reason, when its packages are missing.
"""

from __future__ import annotations

import atexit
import importlib.util
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
#: Loopback address of the shared franky-sim (all of 127/8 reaches the loopback device).
SHARED_ROBOT_HOST = "127.0.0.11"
#: Loopback address for a franky-sim a test may kill.
DISPOSABLE_ROBOT_HOST = "127.0.0.12"


class StandinUnavailableError(RuntimeError):
    """The stand-in cannot run here; the message says why (use it as a skip reason)."""


def require(*modules: str) -> None:
    missing = [m for m in modules if importlib.util.find_spec(m) is None]
    if missing:
        raise StandinUnavailableError(
            f"{', '.join(missing)} not installed (pip install -e '.[real]')"
        )


def listening(host: str, port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex((host, port)) == 0


def _log_file() -> Any:
    """franky-sim's log goes to $TETHER_FRANKY_SIM_LOG if set (for debugging), else nowhere."""
    path = os.environ.get("TETHER_FRANKY_SIM_LOG")
    return open(path, "ab") if path else subprocess.DEVNULL


class FrankySim:
    """franky-sim in a subprocess on ``host``, with reflexes emulated."""

    def __init__(self, host: str, start_timeout_s: float = 90.0) -> None:
        require("pylibfranka", "franky_sim")
        self.host = host
        if listening(host, 1337):
            raise StandinUnavailableError(f"something already listens on {host}:1337")
        self.process = subprocess.Popen(
            [
                sys.executable,
                str(HERE / "franky_sim_server.py"),
                "--hostname",
                host,
                "--reflexes",
                "--hand",
                "--parent-pid",
                str(os.getpid()),
            ],
            stdout=subprocess.DEVNULL,
            stderr=_log_file(),
            start_new_session=True,
        )
        deadline = time.monotonic() + start_timeout_s
        while not (listening(host, 1337) and listening(host, 1338)):
            if self.process.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise StandinUnavailableError(f"franky-sim did not start on {host}")
            time.sleep(0.1)
        self._await_hand(deadline)

    def _await_hand(self, deadline: float) -> None:
        """Wait for the hand to answer a Connect handshake: the ports listen before the
        server's command loop runs, which can be seconds later on a loaded host."""
        from drivers.errors import DeviceConnectionError  # noqa: PLC0415
        from drivers.franka.hand_link import HandLink  # noqa: PLC0415

        while True:
            left = deadline - time.monotonic()
            try:
                HandLink(self.host, connect_timeout_s=max(1.0, min(10.0, left))).close()
                return
            except DeviceConnectionError:
                if self.process.poll() is not None or time.monotonic() > deadline:
                    self.stop()
                    raise StandinUnavailableError(
                        f"franky-sim's hand did not answer on {self.host}"
                    ) from None

    @property
    def alive(self) -> bool:
        return self.process.poll() is None

    def kill(self) -> None:
        """The server disappears at once, like a robot losing power."""
        if self.alive:
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self) -> None:
        if self.alive:
            os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()


_lock = threading.Lock()
_shared: dict[str, Any] = {}
_closers: dict[str, Any] = {}  # each running instance's stop, by name


def _shared_instance(name: str, make: Any, alive: Any = None) -> Any:
    with _lock:
        current = _shared.get(name)
        if current is None or (alive is not None and not alive(current)):
            current = _shared[name] = make()
            _closers[name] = current.stop if hasattr(current, "stop") else current.close
            atexit.register(_closers[name])
        return current


def release_shared() -> None:
    """Stop every shared stand-in now (the next use starts a new one): franky-sim's server
    and the fake Net F/T box run their 1 kHz loops even with no client, and would take the
    cores from the timing-sensitive tests of other packages."""
    with _lock:
        for name, close in _closers.items():
            close()
            atexit.unregister(close)
            del _shared[name]
        _closers.clear()


def shared_franky_sim() -> FrankySim:
    """The franky-sim server shared by this process's tests (~5 s to start)."""
    return _shared_instance("franky", lambda: FrankySim(SHARED_ROBOT_HOST), lambda s: s.alive)  # type: ignore[no-any-return]


def shared_netft() -> Any:
    """A fake Net F/T box streaming zero load at 1 kHz."""
    from tests.real.standin_netft import FakeNetFt  # noqa: PLC0415

    return _shared_instance("netft", lambda: FakeNetFt(rate_hz=1000.0).__enter__())


def shared_ati_can() -> Any:
    """A fake ATI CAN board on its own virtual bus channel."""
    require("can")
    from tests.real.standin_ati_can import FakeAtiCanBoard  # noqa: PLC0415

    return _shared_instance("ati_can", lambda: FakeAtiCanBoard().__enter__())


def shared_recording() -> Any:
    """A RealSense recording at 30 Hz (see standin_realsense)."""
    require("pyrealsense2")
    from tests.real.standin_realsense import make_recording  # noqa: PLC0415

    def make() -> Any:
        folder = tempfile.TemporaryDirectory(prefix="tether-rs-")
        recording = make_recording(
            Path(folder.name) / "standin.db3", width=64, height=48, frames=60
        )
        _shared["recording-dir"] = folder  # removed at exit with the object
        return recording

    with _lock:
        if "recording" not in _shared:
            _shared["recording"] = make()
        return _shared["recording"]
