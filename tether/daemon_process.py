"""Start ``tether controller`` in a subprocess and wait until it serves (demo, benchmarks,
integration tests).

Each daemon listens on an endpoint of its own (a free loopback port by default), so several
can run beside a user's daemon; clients reach it with ``transport``. It is ready when its
liveliness token (``@alive/daemon``) can be seen on that endpoint, which it declares once
every service and topic is up: what a client waits for, not a line it happens to print.
"""

from __future__ import annotations

import ctypes
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Sequence
from types import TracebackType
from typing import Any

from controller.protocol.keys import Keys
from controller.transport import TlsSettings, TransportConfig

PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _stop_with_parent() -> None:
    """In the child, before exec: ask Linux for SIGTERM when the parent dies, so a daemon
    never outlives the process that started it (the daemon shuts down cleanly on it)."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def free_endpoint() -> str:
    """A zenoh TCP endpoint on a loopback port that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"


class DaemonProcess:
    """Args:
    args: Extra ``tether controller`` arguments (e.g. ``["--scene", "empty"]``).
    endpoint: Where it listens (default: a free loopback port; ``tls/...`` with ``--tls``).
    client_tls: The identity a client (and the readiness check) connects with over TLS.
    """

    def __init__(
        self,
        args: Sequence[str] = (),
        endpoint: str | None = None,
        client_tls: TlsSettings | None = None,
    ) -> None:
        self.endpoint = endpoint or free_endpoint()
        self.client_tls = client_tls
        self.command = [
            sys.executable,
            "-m",
            "tether",
            "controller",
            "--listen",
            self.endpoint,
            *args,
        ]
        self.process: subprocess.Popen[str] | None = None
        self.output: deque[str] = deque(maxlen=200)
        self.start_s = float("nan")
        robot = args[list(args).index("--robot") + 1] if "--robot" in args else "panda"
        self.keys = Keys(robot)

    @property
    def transport(self) -> TransportConfig:
        """How a client reaches this daemon."""
        return TransportConfig(connect=(self.endpoint,), tls=self.client_tls)

    @property
    def pid(self) -> int:
        assert self.process is not None
        return self.process.pid

    def start(self, timeout_s: float = 60.0) -> DaemonProcess:
        """Launch and wait for the ready line. Raises RuntimeError with the daemon's output if
        it exits or does not get ready in time."""
        env = dict(os.environ)
        env.setdefault("MUJOCO_GL", "egl")
        began = time.perf_counter()
        self.process = subprocess.Popen(
            self.command,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
            preexec_fn=_stop_with_parent,  # noqa: PLW1509 (only a prctl between fork and exec)
        )
        threading.Thread(target=self._read, name="daemon-output", daemon=True).start()
        deadline = time.monotonic() + timeout_s
        with self.transport.open("client") as session:
            while not self._alive_in(session):
                if self.process.poll() is not None or time.monotonic() > deadline:
                    self.kill()
                    tail = "\n".join(self.output)
                    raise RuntimeError(f"tether controller did not get ready:\n{tail}")
                time.sleep(0.05)
        self.start_s = time.perf_counter() - began
        return self

    def _alive_in(self, session: Any) -> bool:
        replies = session.liveliness().get(self.keys.alive_daemon, timeout=0.25)
        return any(reply.ok is not None for reply in replies)

    def _read(self) -> None:
        assert self.process is not None and self.process.stdout is not None
        for raw in self.process.stdout:
            self.output.append(raw.rstrip("\n"))

    @property
    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 20.0) -> int:
        """Signal the daemon and wait for it to exit; returns its exit code (kills it after
        ``timeout_s``)."""
        if self.process is None:
            return 0
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.kill()
        return int(self.process.returncode)

    def kill(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait(5)

    def __enter__(self) -> DaemonProcess:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
