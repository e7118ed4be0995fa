"""The recorder's queue is bounded: it drops and counts, never grows; its files are whole,
and a recorder killed mid-file leaves all but its last flush period on disk."""

from __future__ import annotations

import io
import struct
import threading
import time
from pathlib import Path
from typing import Any

import pytest
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message, Metadata
from mcap.stream_reader import StreamReader

from controller.daemon import recorder as recorder_module
from controller.daemon.recorder import QueuedRecorder, Recordings
from controller.protocol import tether_pb2 as pb
from controller.recording import McapRecorder, read_messages

CHANNELS = {"t/state": pb.ArmState, "t/events": pb.Event}


def test_messages_reach_the_file_in_order(tmp_path: Path) -> None:
    rec = QueuedRecorder(tmp_path / "a.mcap", CHANNELS)
    for i in range(100):
        assert rec.offer("t/state", pb.ArmState(q=[float(i)] * 7).SerializeToString(), 1000 + i)
    assert not rec.offer("t/other", b"", 0)  # not a recorded key
    summary = rec.close()
    assert summary.counts == {"t/state": 100, "t/events": 0} and summary.dropped == 0
    values = [m.message.q[0] for m in read_messages(tmp_path / "a.mcap", ["t/state"])]
    assert values == [float(i) for i in range(100)]
    with (tmp_path / "a.mcap").open("rb") as stream:
        summary_record = make_reader(stream).get_summary()
    assert summary_record is not None
    assert {c.topic for c in summary_record.channels.values()} == set(CHANNELS)


def test_a_full_queue_drops_and_counts_instead_of_growing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    gate = threading.Event()
    original = QueuedRecorder._write

    def slow_write(self: QueuedRecorder, batch: object) -> None:
        gate.wait()  # the disk is stuck
        original(self, batch)  # type: ignore[arg-type]

    monkeypatch.setattr(QueuedRecorder, "_write", slow_write)
    monkeypatch.setattr(recorder_module, "DRAIN_PERIOD_S", 0.0001)
    rec = QueuedRecorder(tmp_path / "b.mcap", CHANNELS, max_messages=50, max_bytes=10_000)
    data = pb.Event(message="x" * 50).SerializeToString()
    accepted = sum(rec.offer("t/events", data, i) for i in range(1000))
    assert accepted <= 2 * 50 + 1  # at most a queue in the writer's hands and a full queue
    assert rec.dropped == 1000 - accepted
    gate.set()
    summary = rec.close()
    assert summary.counts["t/events"] == accepted
    assert summary.dropped == 1000 - accepted


def test_the_byte_bound_applies_too(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(recorder_module, "DRAIN_PERIOD_S", 10.0)
    rec = QueuedRecorder(tmp_path / "c.mcap", CHANNELS, max_messages=10_000, max_bytes=1000)
    big = pb.Event(message="y" * 400).SerializeToString()
    results = [rec.offer("t/events", big, i) for i in range(5)]
    assert results == [True, True, False, False, False]
    rec.close()


def test_recordings_are_offered_every_message_and_stop_by_path(tmp_path: Path) -> None:
    recordings = Recordings()
    assert not recordings.active
    recordings.offer("t/state", b"", 0)  # nothing runs: nothing happens
    recordings.start(tmp_path / "d.mcap", CHANNELS)
    with pytest.raises(ValueError, match="already"):
        recordings.start(tmp_path / "d.mcap", CHANNELS)
    recordings.offer("t/events", pb.Event().SerializeToString(), 5)
    with pytest.raises(ValueError, match="not recording"):
        recordings.stop(str(tmp_path / "other.mcap"))
    summary = recordings.stop()
    assert summary.counts["t/events"] == 1
    assert not recordings.active


def surviving(path: Path) -> list[Any]:
    """The records a recorder killed now would leave: the file's bytes as they are, read by
    the mcap library's stream reader up to where they stop making sense."""
    records = []
    try:
        for record in StreamReader(io.BytesIO(path.read_bytes())).records:
            records.append(record)
    except (McapError, zstandard.ZstdError, struct.error, ValueError):
        pass  # the cut
    return records


def test_the_start_metadata_is_on_disk_before_any_message(tmp_path: Path) -> None:
    rec = QueuedRecorder(tmp_path / "m.mcap", CHANNELS, {"tether.demo": {"scene": "empty"}})
    try:
        found = [r for r in surviving(tmp_path / "m.mcap") if isinstance(r, Metadata)]
        assert [(r.name, r.metadata) for r in found] == [("tether.demo", {"scene": "empty"})]
    finally:
        rec.close()


def test_a_killed_recorder_leaves_everything_but_its_last_second(tmp_path: Path) -> None:
    path = tmp_path / "k.mcap"
    rec = QueuedRecorder(path, CHANNELS)
    offered_s: list[float] = []
    try:
        began = time.monotonic()
        while time.monotonic() - began < 1.6:
            data = pb.ArmState(q=[float(len(offered_s))] * 7).SerializeToString()
            assert rec.offer("t/state", data, len(offered_s))
            offered_s.append(time.monotonic())
            time.sleep(0.002)
        killed_s = time.monotonic()
        messages = [r for r in surviving(path) if isinstance(r, Message)]
    finally:
        rec.close()
    # In order, none missing, and everything offered up to a second ago on disk.
    assert [m.log_time for m in messages] == list(range(len(messages)))
    assert len(messages) >= sum(t < killed_s - 1.0 for t in offered_s) > 0


def test_a_quiet_recording_is_flushed_too(tmp_path: Path) -> None:
    rec = QueuedRecorder(tmp_path / "q.mcap", CHANNELS)
    try:
        for i in range(3):
            assert rec.offer("t/events", pb.Event(message=str(i)).SerializeToString(), i)
        deadline = time.monotonic() + 1.0
        while len([r for r in surviving(tmp_path / "q.mcap") if isinstance(r, Message)]) < 3:
            assert time.monotonic() < deadline, "3 messages, then silence: not on disk in 1 s"
            time.sleep(0.02)
    finally:
        rec.close()


def test_flush_writes_every_message_so_far(tmp_path: Path) -> None:
    """McapRecorder.flush is the mcap Writer's public ``flush``: it ends the chunk and flushes
    the stream (pinned here: the recorder relies on it)."""
    rec = McapRecorder(tmp_path / "f.mcap", CHANNELS, flush_period_s=3600.0)
    for i in range(3):
        rec.write("t/state", pb.ArmState(q=[float(i)] * 7), i)
    assert not [r for r in surviving(tmp_path / "f.mcap") if isinstance(r, Message)]
    rec.flush()
    flushed = [r.log_time for r in surviving(tmp_path / "f.mcap") if isinstance(r, Message)]
    assert flushed == [0, 1, 2]
    rec.close()
    assert [m.log_time_ns for m in read_messages(tmp_path / "f.mcap")] == [0, 1, 2]
