"""The daemon shuts down cleanly on SIGTERM and SIGINT: it holds the robot, finishes its
recordings and releases the hardware."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from controller.client import TetherClient
from tether.daemon_process import DaemonProcess, free_endpoint


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_holds_the_robot_closes_recordings_and_exits_cleanly(
    sig: int, tmp_path: Path
) -> None:
    daemon = DaemonProcess(
        ["--no-camera", "--pace", "realtime", "--record-dir", str(tmp_path)]
    ).start()
    path = tmp_path / "open.mcap"
    try:
        with TetherClient(transport=daemon.transport) as client:
            with client.events() as events:
                client.start_recording(path.name)
                client.state()
                status = daemon.stop(sig)
                shutdown_events = events.drain()
    finally:
        daemon.kill()
    output = "\n".join(daemon.output)
    assert status == 0, f"exit status {status}:\n{output}"
    assert "holding the robot and shutting down" in output
    assert "stopped: robot held, recordings closed, devices released" in output
    # The last mode change before exit is to hold.
    changes = [e for e in shutdown_events if e.kind == "MODE_CHANGED"]
    assert not changes or changes[-1].details["to"] == "hold"
    with Path(path).open("rb") as stream:
        summary = make_reader(stream).get_summary()  # a finished file has its summary
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count > 0


def test_a_daemon_is_ready_when_its_liveliness_token_is_seen_not_when_it_prints() -> None:
    """A process that prints the old ready line but serves nothing is not ready; a daemon that
    is ready answers a client at once."""
    impostor = DaemonProcess()
    impostor.command = [
        sys.executable,
        "-c",
        "import time; print('tether controller: ready', flush=True); time.sleep(30)",
    ]
    with pytest.raises(RuntimeError, match="did not get ready"):
        impostor.start(timeout_s=2.0)
    assert not impostor.alive
    with DaemonProcess(["--no-camera"]) as daemon:
        with TetherClient(transport=daemon.transport, connect_timeout_s=0.5) as client:
            assert client.info().protocol == "tether.v1"


#: ``tether controller`` with a signal raised at a point of its start-up: ``after`` it (a
#: client that sees the daemon's liveliness token may signal it before ``Daemon.run`` is
#: reached), or ``during`` it (as its services are made, the loop process holding the arm).
SIGNAL_IN_START_UP = """
import signal, sys
import controller.daemon.daemon as module
from tether.cli import main

def signal_now():
    signal.raise_signal(signal.SIG{name})

if "{when}" == "after":
    start = module.Daemon.start

    def start_then_signal(self):
        took = start(self)
        signal_now()
        return took

    module.Daemon.start = start_then_signal
else:
    services = module.Services

    def signal_then_services(*args):
        signal_now()
        return services(*args)

    module.Services = signal_then_services
sys.exit(main(["controller", "--no-camera", "--processes", "{processes}", "--listen", "{at}"]))
"""


def _controller_signalled(name: str, when: str, processes: str) -> tuple[int, str]:
    script = SIGNAL_IN_START_UP.format(
        name=name, when=when, processes=processes, at=free_endpoint()
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        check=False,
        capture_output=True,
        text=True,
        timeout=90,
        env={**os.environ, "MUJOCO_GL": "egl"},
    )
    return done.returncode, done.stdout + done.stderr


@pytest.mark.parametrize(
    ("name", "processes"), [("INT", "split"), ("TERM", "split"), ("INT", "one")]
)
def test_a_signal_right_after_start_up_holds_the_robot_and_exits_cleanly(
    name: str, processes: str
) -> None:
    status, output = _controller_signalled(name, "after", processes)
    assert status == 0, f"exit status {status}:\n{output}"
    assert f"SIG{name}: holding the robot and shutting down" in output
    assert "stopped: robot held, recordings closed, devices released" in output
    assert "Traceback" not in output


@pytest.mark.parametrize(("name", "processes"), [("TERM", "split"), ("INT", "one")])
def test_a_signal_during_start_up_gives_it_up_and_closes_what_it_opened(
    name: str, processes: str
) -> None:
    """So that a start that hangs can be given up: the daemon never served, and says so."""
    status, output = _controller_signalled(name, "during", processes)
    assert status == 130, f"exit status {status}:\n{output}"
    assert f"start-up given up (SIG{name} during the start-up)" in output
    assert "ready in" not in output
    assert "Traceback" not in output
