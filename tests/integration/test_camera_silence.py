"""Fault: the camera goes quiet (its render process stopped, as a RealSense stalls on its
USB link). The vision process says so, and the 1 kHz loop does not notice."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

from controller.client import TetherClient
from tether.daemon_process import DaemonProcess
from vision.camera_feed import CameraFeed, CameraSilentError

SILENCE_S = 1.0
STOPPED_S = 3.0


def _render_worker(daemon_pid: int) -> int:
    """The PID of the daemon's render process (multiprocessing's spawned child: of the
    daemon, or of its loop process when the loop has one)."""
    parents = [daemon_pid]
    while parents:
        pid = parents.pop()
        for task in Path(f"/proc/{pid}/task").iterdir():
            for child in (task / "children").read_text().split():
                cmdline = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ")
                if b"spawn_main" in cmdline:
                    return int(child)
                parents.append(int(child))
    pytest.fail(f"the daemon (pid {daemon_pid}) has no render process")


def test_a_silent_camera_is_reported_and_the_loop_runs_on(
    robot: TetherClient, daemon: DaemonProcess
) -> None:
    renderer = _render_worker(daemon.pid)
    with CameraFeed(robot.session, robot.keys, silence_s=SILENCE_S) as feed:
        feed.frame(timeout_s=10.0)
        # The reference: the sim clock's pace against the wall with the camera running, on
        # this host under its present load (a loaded CI host keeps less than real time).
        paced = _pace(robot, STOPPED_S)
        states = robot.subscribe_state(capacity=5000)
        events = robot.events()
        os.kill(renderer, signal.SIGSTOP)
        try:
            began = time.monotonic()
            sim_began = robot.state().time_s
            late_frames = 0  # one rendered as it stopped may still come
            while time.monotonic() - began < STOPPED_S:
                try:
                    feed.frame(timeout_s=0.5)
                    late_frames += time.monotonic() - began > 0.5
                except CameraSilentError as exc:
                    assert "camera silent" in str(exc)
            stopped = (robot.state().time_s - sim_began) / (time.monotonic() - began)
            status = feed.status()
            assert late_frames == 0 and status.silent, status
            assert status.silent_for_s > STOPPED_S - 1.0, status
            seen = states.drain()
        finally:
            os.kill(renderer, signal.SIGCONT)
        feed.frame(timeout_s=10.0)
        assert not feed.status().silent
    # The loop went on: its sim clock kept at least half the pace it kept with the camera
    # running (a stopped renderer that held the physics left it 6 %), in the same mode, no stop.
    assert stopped > 0.5 * paced, (stopped, paced)
    assert len(seen) > 0.5 * paced * STOPPED_S * robot.info().state_rate_hz, (len(seen), paced)
    assert {s.mode for s in seen} == {"hold"}
    stops = [e for e in events.drain() if e.kind in ("SAFETY_STOP", "WATCHDOG")]
    assert stops == []
    states.close()
    events.close()


def _pace(robot: TetherClient, wall_s: float) -> float:
    """Sim seconds per wall second over ``wall_s`` of wall time."""
    began, sim_began = time.monotonic(), robot.state().time_s
    time.sleep(wall_s)
    return (robot.state().time_s - sim_began) / (time.monotonic() - began)
