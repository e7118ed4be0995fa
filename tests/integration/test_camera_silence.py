"""Fault: the camera goes quiet (its render process stopped, as a RealSense stalls on its
USB link). The vision process says so, and the 1 kHz loop does not notice."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from controller.client import TetherClient
from tether.daemon_process import DaemonProcess
from vision.camera_feed import CameraFeed, CameraSilentError

SILENCE_S = 1.0
STOPPED_S = 3.0


def _render_worker(daemon_pid: int) -> int:
    """The PID of the daemon's render process (multiprocessing's spawned child)."""
    for task in Path(f"/proc/{daemon_pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ")
            if b"spawn_main" in cmdline:
                return int(child)
    pytest.fail(f"the daemon (pid {daemon_pid}) has no render process")


def test_a_silent_camera_is_reported_and_the_loop_runs_on(
    robot: TetherClient, daemon: DaemonProcess
) -> None:
    renderer = _render_worker(daemon.pid)
    with CameraFeed(robot.session, robot.keys, silence_s=SILENCE_S) as feed:
        feed.frame(timeout_s=10.0)
        states = robot.subscribe_state(capacity=5000)
        events = robot.events()
        os.kill(renderer, signal.SIGSTOP)
        try:
            began = time.monotonic()
            late_frames = 0  # one rendered as it stopped may still come
            while time.monotonic() - began < STOPPED_S:
                try:
                    feed.frame(timeout_s=0.5)
                    late_frames += time.monotonic() - began > 0.5
                except CameraSilentError as exc:
                    assert "camera silent" in str(exc)
            status = feed.status()
            assert late_frames == 0 and status.silent, status
            assert status.silent_for_s > STOPPED_S - 1.0, status
            seen = states.drain()
        finally:
            os.kill(renderer, signal.SIGCONT)
        feed.frame(timeout_s=10.0)
        assert not feed.status().silent
    # The loop went on: its sim clock kept pace with the wall (half of it is far above the
    # 6 % it kept while a stopped renderer held the physics), in the same mode, no stop.
    times = np.array([s.time_s for s in seen])
    assert times[-1] - times[0] > 0.5 * STOPPED_S, (times[0], times[-1])
    assert len(seen) > 0.5 * STOPPED_S * robot.info().state_rate_hz, len(seen)
    assert {s.mode for s in seen} == {"hold"}
    stops = [e for e in events.drain() if e.kind in ("SAFETY_STOP", "WATCHDOG")]
    assert stops == []
    states.close()
    events.close()
