"""The daemon in a subprocess, shared by the integration tests, and a client connected to it.

Every test starts from a reset sim (the robot holding at the scene's start), so tests do not
depend on each other's motions.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh
from numpy.typing import NDArray

from controller.client import TetherClient
from controller.streams import Event, RobotState, Stream
from sim.plugin.client import SimClient
from tether.daemon_process import DaemonProcess

#: ``TETHER_TEST_PROCESSES=one`` runs the package against a daemon with its loop on its
#: main thread (``tether controller --processes one``); the default is the split.
PROCESSES = os.environ.get("TETHER_TEST_PROCESSES", "split")
DAEMON_ARGS = [
    *("--backend", "sim", "--scene", "empty", "--pace", "realtime", "--camera-hz", "5"),
    *("--processes", PROCESSES),
]


@pytest.fixture(scope="package")
def record_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The shared daemon's recordings folder."""
    return tmp_path_factory.mktemp("recordings")


@pytest.fixture(scope="package")
def daemon(record_dir: Path) -> Iterator[DaemonProcess]:
    """One daemon for the integration tests, stopped after them: its real-time loop takes a
    core, which the tests of other packages (franky-sim's, say) need."""
    process = DaemonProcess([*DAEMON_ARGS, "--record-dir", str(record_dir)]).start()
    yield process
    process.stop()


@pytest.fixture(scope="package")
def client(daemon: DaemonProcess) -> Iterator[TetherClient]:
    with TetherClient(transport=daemon.transport, name="pytest") as c:
        yield c


@pytest.fixture(scope="package")
def sim(client: TetherClient) -> SimClient:
    """The sim's services, through the shared client."""
    return SimClient(client)


@pytest.fixture
def robot(client: TetherClient, sim: SimClient, daemon: DaemonProcess) -> TetherClient:
    """The client, with the sim reset and the robot holding still."""
    assert daemon.alive, "the daemon died in an earlier test"
    sim.reset(seed=0)
    wait_for(lambda: client.state().mode == "hold", 5.0)
    return client


def wait_for(predicate: Callable[[], bool], timeout_s: float, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not met within {timeout_s} s")
        time.sleep(0.01)


def wait_event(
    events: Stream[Event], match: Callable[[Event], bool], timeout_s: float = 5.0
) -> Event:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            event = events.next(timeout_s=0.1)
        except TimeoutError:
            continue
        if match(event):
            return event
    raise AssertionError("expected event did not arrive")


def put_until_event(
    client: TetherClient,
    events: Stream[Event],
    key: str,
    payload: bytes,
    match: Callable[[Event], bool],
    tries: int = 5,
    encoding: zenoh.Encoding | None = None,
) -> Event:
    """Put ``payload`` (with ``encoding``) on ``key`` until an event matching ``match`` comes
    back. A fresh events subscription may reach the daemon after the first put on a loaded
    host; each copy of a bad command is rejected alike, so sending it again changes nothing
    else."""
    for _ in range(tries):
        client.session.put(key, payload, encoding=encoding)
        try:
            return wait_event(events, match, 1.0)
        except AssertionError:
            continue
    raise AssertionError(f"no matching event after {tries} puts on {key}")


def settle(client: TetherClient, timeout_s: float = 6.0, speed_m_per_s: float = 1e-3) -> RobotState:
    """Wait until the end effector is still; returns the state then."""
    deadline = time.monotonic() + timeout_s
    while True:
        state = client.state()
        if float(np.linalg.norm(state.ee_twist[:3])) < speed_m_per_s:
            return state
        if time.monotonic() > deadline:
            raise AssertionError(
                f"robot still moving at {np.linalg.norm(state.ee_twist[:3]):.4f} m/s"
            )
        time.sleep(0.02)


def servo_to(
    client: TetherClient, goal: NDArray[np.float64], tolerance_m: float, limit_s: float
) -> None:
    """A servo client: stream twists toward ``goal`` [m] (speed 4/s times the error, at most
    5 cm/s) until within ``tolerance_m`` or ``limit_s`` of wall time, then stop streaming."""
    with (
        client.subscribe_state(capacity=16) as states,
        client.twist_streamer(deadline_ms=100) as streamer,
    ):
        deadline = time.monotonic() + limit_s
        while time.monotonic() < deadline:
            error = goal - states.fresh(1.0).position_m
            if np.linalg.norm(error) < tolerance_m:
                break
            velocity = 4.0 * error
            speed = np.linalg.norm(velocity)
            if speed > 0.05:
                velocity *= 0.05 / speed
            streamer.send([*velocity, 0.0, 0.0, 0.0])
            time.sleep(0.005)


def stream_twist(
    client: TetherClient, twist: list[float], seconds: float, rate_hz: float = 200.0
) -> int:
    """Stream a constant twist for ``seconds`` of wall time; returns commands sent."""
    sent = 0
    with client.twist_streamer() as streamer:
        end = time.perf_counter() + seconds
        period = 1.0 / rate_hz
        next_send = time.perf_counter()
        while time.perf_counter() < end:
            streamer.send(twist)
            sent += 1
            next_send += period
            time.sleep(max(0.0, next_send - time.perf_counter()))
    return sent
