"""The I/O process' side of the split: a recording started at a new world holds that world's
events and none of the old one's, and one stopped at a device time holds every event the
loop sent before that time, even when the events' pipe lags behind the states' ring (a
loaded host), as in one process."""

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
from controller.daemon.loop_process import EventRecord, LoopSettings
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


def _record(time_s: float, events_sent: int, world: int = 0) -> np.void:
    batch = np.zeros(1, records.STATE)
    batch["time_s"], batch["ee_pose"], batch["events"] = time_s, np.eye(4), events_sent
    batch["world"] = world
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

    # The event of tick 1, sent before record 2.
    sender = _send_late(loop, EventRecord(0, "demonstrator", "released the knob", {}, 0.9995, 0, 2))
    io._publish_state(_record(1.0, 1), -1, 2)  # the stop's record: one event was sent
    sender.join()
    assert published_at_stop == [["released the knob"]]


def _send_late(loop: Connection, *events: EventRecord) -> threading.Thread:
    """Send ``events`` on the pipe 50 ms from now."""

    def send() -> None:
        time.sleep(0.05)
        for event in events:
            loop.send(("event", event))

    sender = threading.Thread(target=send)
    sender.start()
    return sender


def test_a_new_worlds_action_comes_after_the_old_worlds_events_and_before_its_own(
    io_side: tuple[split.LoopProcess, Connection],
) -> None:
    """The resync's hold is the old world's last word, the switch to teach mode the new
    one's first: a recording started at the new world holds the second and not the first,
    even when both come over the pipe after the new world's first record."""
    io, loop = io_side
    events = io._events
    assert isinstance(events, _Events)
    io._publish_state(_record(2.4, 0, world=1), -1, 0)
    published_at_start: list[list[str]] = []
    io.before_next_world(lambda: published_at_start.append(list(events.messages)))
    sender = _send_late(
        loop,
        EventRecord(0, "mode", "hold -> hold (reset)", {}, 0.0, 1, 2),
        EventRecord(0, "mode", "hold -> teach (requested)", {}, 0.0, 2, 2),
    )
    io._publish_state(_record(0.001, 2, world=2), -1, 1)  # the new world's first record
    sender.join()
    assert published_at_start == [["hold -> hold (reset)"]]
    io._publish_due_events(2)
    assert events.messages == ["hold -> hold (reset)", "hold -> teach (requested)"]
