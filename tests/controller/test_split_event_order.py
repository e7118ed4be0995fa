"""The I/O process' side of the split: a recording stopped at a device time holds every
event the loop sent before that time, even when the events' pipe lags behind the states'
ring (a loaded host), as in one process."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from multiprocessing.connection import Connection
from typing import Any

import numpy as np
import pytest

from controller.daemon import split
from controller.daemon.devices import DeviceChoice
from controller.daemon.loop_process import LoopSettings
from controller.daemon.publishers import StatePublisher
from controller.daemon.safety import SafetyConfig
from controller.ipc import records
from tests.controller.loop_harness import Collected


class _Events:
    """The daemon's events as a list."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    def publish(self, kind: int, source: str, message: str, details: Any, time_s: float) -> None:
        self.messages.append(message)


@pytest.fixture
def io_side(monkeypatch: pytest.MonkeyPatch) -> Iterator[tuple[split.LoopProcess, Connection]]:
    """A LoopProcess with no loop process behind it: the test is the loop, on the pipe."""
    theirs: list[Connection] = []

    def start(self: split.LoopProcess, settings: LoopSettings) -> None:
        ours, other = socket.socketpair()
        self._event_conn = Connection(ours.detach())
        theirs.append(Connection(other.detach()))
        threading.Thread(target=self._receive_events, daemon=True).start()

    monkeypatch.setattr(split.LoopProcess, "_start", start)
    events = _Events()
    settings = LoopSettings(
        DeviceChoice(), "panda", SafetyConfig(), 0.1, 0.5, 0, 0.005, 50.0, False, ("t", "s")
    )
    io = split.LoopProcess(settings, events)  # type: ignore[arg-type]
    io.state_pub = StatePublisher(Collected())
    yield io, theirs[0]
    theirs[0].close()
    io._release_rings()


def _record(time_s: float, events_sent: int) -> np.void:
    batch = np.zeros(1, records.STATE)
    batch["time_s"], batch["ee_pose"], batch["events"] = time_s, np.eye(4), events_sent
    record: np.void = batch[0]
    return record


def test_a_timed_stop_waits_for_the_events_sent_before_its_record(
    io_side: tuple[split.LoopProcess, Connection],
) -> None:
    io, loop = io_side
    published_at_stop: list[list[str]] = []
    events = io._events
    assert isinstance(events, _Events)
    io.schedule(1.0, lambda: published_at_stop.append(list(events.messages)))
    io._publish_state(_record(0.999, 0), -1, 0)
    assert published_at_stop == []  # not due yet

    def send_late() -> None:  # the event of tick 1, sent before record 2, 50 ms late
        time.sleep(0.05)
        loop.send(("event", (0, "demonstrator", "released the knob", {}, 0.9995, 0, 2)))

    sender = threading.Thread(target=send_late)
    sender.start()
    io._publish_state(_record(1.0, 1), -1, 2)  # the stop's record: one event was sent
    sender.join()
    assert published_at_stop == [["released the knob"]]
