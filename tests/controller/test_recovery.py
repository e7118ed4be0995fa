"""Cut-off recordings: the loaders say so and name the file, and ``tether record recover``
rebuilds an indexed file from whatever prefix of a recording survived."""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from controller.protocol import tether_pb2 as pb
from controller.recording import (
    McapRecorder,
    RecordingError,
    TruncatedRecordingError,
    read_messages,
    read_metadata,
)
from controller.recovery import recover
from learning.demonstration import load_demonstration
from tether.cli import main

STATE, EVENTS = "tether/panda/state", "tether/panda/events"
CHANNELS = {STATE: pb.ArmState, EVENTS: pb.Event}


def write_recording(path: Path, chunks: int = 6, per_chunk: int = 50) -> bytes:
    """A finished recording of ``chunks`` chunks (states whose q[0] counts up, an event per
    chunk), with start metadata; its bytes."""
    with McapRecorder(path, CHANNELS, {"start": {"scene": "empty"}}, 3600.0) as rec:
        for i in range(chunks * per_chunk):
            rec.write(STATE, pb.ArmState(q=[float(i)] * 7), 1_000 + i)
            if i % per_chunk == per_chunk - 1:
                rec.write(EVENTS, pb.Event(message=f"chunk {i // per_chunk}"), 1_000 + i)
                rec.flush()
    return path.read_bytes()


def read_back(path: Path) -> tuple[list[float], int]:
    """States' q[0] and the message count, through the default reader and its summary."""
    with path.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        count = sum(1 for _ in reader.iter_messages())
        assert count == summary.statistics.message_count
    return [m.message.q[0] for m in read_messages(path, [STATE])], count


def test_recover_rebuilds_an_indexed_file_from_any_cut(tmp_path: Path) -> None:
    full = write_recording(tmp_path / "full.mcap")
    cut_file, out = tmp_path / "cut.mcap", tmp_path / "out.mcap"
    previous = 0
    for cut in [*range(8, len(full), max(1, len(full) // 40)), len(full) - 1, len(full)]:
        cut_file.write_bytes(full[:cut])
        report = recover(cut_file, out)
        states, count = read_back(out)
        assert states == [float(i) for i in range(len(states))], cut  # a prefix, in order
        assert count == report.messages >= previous, cut  # more file, never fewer messages
        previous = count
        if count:
            assert report.metadata == ["start"] and read_metadata(out)["start"]["scene"] == "empty"
        assert bool(report.cut) != report.complete, cut
    assert report.complete and report.counts == {STATE: 300, EVENTS: 6}


def test_recover_keeps_the_whole_messages_of_a_cut_chunk(tmp_path: Path) -> None:
    """A chunk compresses in 128 KiB blocks: the blocks before the cut still decode."""
    path = tmp_path / "big.mcap"
    with McapRecorder(path, {EVENTS: pb.Event}, flush_period_s=3600.0) as rec:
        for i in range(900):  # one chunk of ~900 kB, incompressible
            rec.write(EVENTS, pb.Event(message=os.urandom(500).hex()), i)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    report = recover(cut, tmp_path / "out.mcap")
    assert "a Chunk record at byte" in report.cut
    assert 300 < report.salvaged == report.messages < 900
    assert [m.log_time_ns for m in read_messages(tmp_path / "out.mcap")] == list(
        range(report.messages)
    )


@pytest.mark.parametrize("compression", [CompressionType.LZ4, CompressionType.NONE])
def test_recover_reads_the_other_chunk_compressions(
    tmp_path: Path, compression: CompressionType
) -> None:
    """Other writers (not tether's recorder) may use lz4 or no compression."""
    path = tmp_path / "other.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=4096, compression=compression)
        writer.start()
        schema = writer.register_schema("raw", "", b"")
        channel = writer.register_channel("raw", "", schema)
        for i in range(400):
            writer.add_message(channel, i, os.urandom(100), i)
        writer.finish()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 3 // 4])
    report = recover(cut, tmp_path / "out.mcap")
    with (tmp_path / "out.mcap").open("rb") as stream:
        times = [m.log_time for _s, _c, m in make_reader(stream).iter_messages()]
    assert times == list(range(report.messages)) and 250 < report.messages < 400


def test_the_loaders_say_a_file_is_cut_off_and_how_to_recover_it(tmp_path: Path) -> None:
    full = write_recording(tmp_path / "full.mcap")
    demo = tmp_path / "demo.mcap"
    demo.write_bytes(full[: len(full) // 2])
    expected = rf"{demo} is cut off: .* run `tether record recover {demo}`"
    with pytest.raises(TruncatedRecordingError, match=expected):
        list(read_messages(demo))
    with pytest.raises(TruncatedRecordingError, match=expected):
        read_metadata(demo)
    with pytest.raises(TruncatedRecordingError, match=expected):
        load_demonstration(demo)


def test_the_loaders_name_a_file_that_is_not_mcap(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("not a recording\n" * 10)
    with pytest.raises(RecordingError, match=f"{text} is not an MCAP file"):
        load_demonstration(text)
    with pytest.raises(RecordingError, match=f"{text} is not an MCAP file"):
        recover(text, tmp_path / "out.mcap")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(RecordingError, match=f"{empty} is empty"):
        read_metadata(empty)


def test_tether_record_recover_reports_what_it_recovered_and_where_the_cut_was(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    full = write_recording(tmp_path / "full.mcap")
    cut = tmp_path / "demo.mcap"
    # Cut half way through the data section (the footer says where the summary starts).
    (summary_start,) = struct.unpack_from("<Q", full, len(full) - 8 - 20)
    cut.write_bytes(full[: summary_start // 2])
    assert main(["record", "recover", str(cut)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{cut}: cut off: a ")
    fixed = tmp_path / "demo.recovered.mcap"
    assert out[1].endswith(f"1 metadata record (start) -> {fixed}")
    states, _ = read_back(fixed)
    assert f"  {STATE}: {len(states)}" in out
    assert main(["record", "recover", str(cut)]) == 2  # it will not overwrite
    assert "exists; pass --overwrite" in capsys.readouterr().err
