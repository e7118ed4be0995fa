"""The frame ring to the recorder process, and the recorder process itself: frames come out
whole and in order across the ring's end, a full ring refuses rather than waits, and a
recording taken off the topics gets nothing offered after that moment."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Iterator
from pathlib import Path

import pytest

from controller.daemon import recorder_process
from controller.daemon.recorder_process import RecorderProcess, RecorderProcessError
from controller.ipc.frames import FrameRing, FrameRingError
from controller.protocol import tether_pb2 as pb
from controller.recording import read_messages

#: Frames the writer process sends in the cross-process test.
CROSS_PROCESS_FRAMES = 50_000


@pytest.fixture
def ring() -> Iterator[FrameRing]:
    made = FrameRing.create(4096)
    yield made
    made.close()
    made.unlink()


def test_frames_come_out_whole_and_in_order_across_the_ring_s_end(ring: FrameRing) -> None:
    sent = []
    for n in range(200):  # 200 frames of 3..60 bytes through 4 KiB: it wraps many times
        payload = bytes([n % 256]) * (3 + n % 58)
        assert ring.put(n, -n, payload)
        sent.append((n, -n, payload))
        if n % 7 == 6:
            assert ring.take() == sent
            sent = []
    assert ring.take() == sent
    assert ring.pending_frames() == 0 and ring.pending_bytes() == 0


def test_a_full_ring_refuses_a_frame_and_takes_it_once_there_is_room(ring: FrameRing) -> None:
    big = b"x" * (ring.max_payload)
    assert not ring.put(1, 0, big + b"x")  # larger than a frame may be
    accepted = 0
    while ring.put(2, 0, big):
        accepted += 1
    assert accepted == 4 and ring.pending_frames() == 4  # a quarter each, headers included
    assert len(ring.take(max_frames=1)) == 1
    assert ring.put(2, 0, big)


def test_attaching_names_what_is_not_a_frame_ring() -> None:
    with pytest.raises(FrameRingError, match="no such frame ring"):
        FrameRing.attach("tether-no-such-frames")
    with pytest.raises(FrameRingError, match="capacity"):
        FrameRing.create(1000)


def _put_frames(name: str, count: int) -> None:
    ring = FrameRing.attach(name)
    n = 0
    while n < count:
        if ring.put(n, n, n.to_bytes(8, "little") * (1 + n % 5)):
            n += 1
    ring.close()


def test_across_processes_every_frame_arrives_once_in_order() -> None:
    ring = FrameRing.create(8192)
    try:
        writer = mp.get_context("spawn").Process(
            target=_put_frames, args=(ring.name, CROSS_PROCESS_FRAMES)
        )
        writer.start()
        expected = 0
        while expected < CROSS_PROCESS_FRAMES:
            for tag, log_time_ns, payload in ring.take():
                assert tag == log_time_ns == expected
                assert payload == expected.to_bytes(8, "little") * (1 + expected % 5)
                expected += 1
            assert writer.is_alive() or ring.pending_frames() or expected == CROSS_PROCESS_FRAMES
        writer.join(30)
        assert writer.exitcode == 0
    finally:
        ring.close()
        ring.unlink()


def _state(seq: int) -> bytes:
    return pb.ArmState(header=pb.Header(seq=seq)).SerializeToString()


def test_a_detached_recording_gets_nothing_offered_after_it(tmp_path: Path) -> None:
    process = RecorderProcess(ring_bytes=1 << 20)
    try:
        channels = {"state": pb.ArmState}
        first = process.start(tmp_path / "first.mcap", channels)
        second = process.start(tmp_path / "second.mcap", channels)
        for seq in range(10):
            process.offer("state", _state(seq), seq)
        process.detach(first)
        for seq in range(10, 20):
            process.offer("state", _state(seq), seq)
        summary = first.close()
        assert summary.counts == {"state": 10}
        assert second.close().counts == {"state": 20}
        seqs = [m.message.header.seq for m in read_messages(tmp_path / "first.mcap")]
        assert seqs == list(range(10))
        assert first.counts["state"] == 10 and second.counts["state"] == 20
    finally:
        process.close()


def test_a_recording_the_writer_cannot_open_fails_by_name_and_the_rest_go_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    process = RecorderProcess(ring_bytes=1 << 20)
    try:
        with pytest.raises(OSError):  # what the daemon can check itself fails at once
            process.start(tmp_path, {"state": pb.ArmState})
        monkeypatch.setattr(
            recorder_process, "_importable", lambda cls: ("tether_no_such_module", "ArmState")
        )
        failing = process.start(tmp_path / "r.mcap", {"state": pb.ArmState})
        monkeypatch.undo()
        ok = process.start(tmp_path / "ok.mcap", {"state": pb.ArmState})
        process.offer("state", _state(1), 1)
        with pytest.raises(RecorderProcessError, match=r"r\.mcap failed.*tether_no_such_module"):
            failing.close()
        assert ok.close().counts == {"state": 1}
    finally:
        process.close()
