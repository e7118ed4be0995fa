"""The recording readers, fuzzed: a small valid demonstration (state, events, camera frames,
metadata) cut at random offsets and with random bytes flipped either reads, or is refused
with a RecordingError (a ValueError) naming the file; never another exception, never a hang
(docs/architecture.md, "Recordings"). ``recover`` on the same damage salvages what it can or
refuses naming the file."""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controller.protocol import Keys
from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import header
from controller.recording import McapRecorder, read_messages, read_metadata
from controller.recovery import recover
from learning.demonstration import color_frames, load_demonstration
from tests.fuzz.strategies import fill

FUZZ = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
#: What one read of a damaged small file may take at most [s] (a hang fails).
READ_LIMIT_S = 10.0
KEYS = Keys("panda")


def _write_demo(path: Path) -> None:
    color = KEYS.camera("wrist", "color")
    channels = {KEYS.state: pb.ArmState, KEYS.events: pb.Event, color: RawImage}
    metadata = {"tether.demo": {"scene": "latch_lock_1", "teacher": "forceful", "seed": "0"}}
    # Two chunks at least: the flush period is 0 s, so every message ends one.
    with McapRecorder(path, channels, metadata, flush_period_s=0.0) as rec:
        for i in range(60):
            state = pb.ArmState(header=header(i + 1, i * 0.01), q=[0.1 * i] * 7, mode="teach")
            state.ee_pose.orientation.w = 1.0
            state.ee_pose.position.x = 0.4 + 1e-3 * i
            state.force_base.z = -1.0
            rec.write(KEYS.state, state, 1_000_000 + i * 10_000_000)
            if i % 20 == 0:
                event = pb.Event(
                    header=header(i + 1, i * 0.01),
                    kind=pb.Event.Kind.INFO,
                    source="teacher",
                    message=f"phase {i // 20}",
                    details_json=json.dumps({"phase": i // 20}),
                )
                rec.write(KEYS.events, event, 1_000_000 + i * 10_000_000 + 1)
            if i % 15 == 0:
                image = RawImage(width=4, height=2, encoding="rgb8", step=12, data=bytes(24))
                rec.write(color, image, 1_000_000 + i * 10_000_000 + 2)
            rec.flush_if_due()


@pytest.fixture(scope="module")
def demo() -> Iterator[bytes]:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "demo.mcap"
        _write_demo(path)
        assert len(load_demonstration(path)) == 60  # the file is whole
        yield path.read_bytes()


@st.composite
def damage(draw: st.DrawFn, size: int) -> tuple[int | None, list[tuple[int, int]]]:
    """Where to cut the file (None: keep its length) and which bytes to XOR with what."""
    cut = draw(st.one_of(st.none(), st.integers(0, size - 1)))
    flips = draw(st.lists(st.tuples(st.integers(0, size - 1), st.integers(1, 255)), max_size=6))
    return cut, flips


def _damaged(data: bytes, how: tuple[int | None, list[tuple[int, int]]]) -> bytes:
    cut, flips = how
    raw = bytearray(data)
    for at, mask in flips:
        raw[at] ^= mask
    return bytes(raw[:cut] if cut is not None else raw)


def _read_all(path: Path) -> None:
    load_demonstration(path)
    read_metadata(path)
    for _ in read_messages(path):
        pass
    for _ in color_frames(path):
        pass


def _refused_or_read(path: Path, read: Callable[[Path], object]) -> None:
    began = time.monotonic()
    try:
        read(path)
    except ValueError as error:  # RecordingError is one; "no state messages" is another
        assert str(path) in str(error), error
    assert time.monotonic() - began < READ_LIMIT_S


@FUZZ
@given(data=st.data())
def test_a_cut_or_flipped_demonstration_reads_or_is_named(
    demo: bytes, data: st.DataObject, tmp_path: Path
) -> None:
    whole = demo
    target = tmp_path / "damaged.mcap"
    target.write_bytes(_damaged(whole, data.draw(damage(len(whole)))))
    _refused_or_read(target, _read_all)


@settings(FUZZ, max_examples=80)
@given(data=st.data())
def test_recover_salvages_a_damaged_recording_or_names_it(
    demo: bytes, data: st.DataObject, tmp_path: Path
) -> None:
    whole = demo
    source = tmp_path / "cut.mcap"
    out = tmp_path / "cut.recovered.mcap"
    out.unlink(missing_ok=True)
    source.write_bytes(_damaged(whole, data.draw(damage(len(whole)))))
    _refused_or_read(source, lambda p: recover(p, out))
    if out.exists():  # what recover writes is a whole file, whatever it salvaged
        _refused_or_read(out, lambda p: [*read_messages(p)])


@settings(FUZZ, max_examples=100)
@given(
    states=st.lists(fill(pb.ArmState), min_size=0, max_size=4),
    events=st.lists(fill(pb.Event), max_size=3),
    images=st.lists(fill(RawImage), max_size=3),
)
def test_a_whole_file_of_odd_messages_reads_or_is_named(
    tmp_path: Path, states: list[pb.ArmState], events: list[pb.Event], images: list[RawImage]
) -> None:
    """A file that is whole MCAP but holds messages with any values (no pose, NaN, an image
    whose size is not its data's, an event whose details are not JSON)."""
    path = tmp_path / "odd.mcap"
    color = KEYS.camera("wrist", "color")
    channels = {KEYS.state: pb.ArmState, KEYS.events: pb.Event, color: RawImage}
    with McapRecorder(path, channels) as rec:
        for i, msg in enumerate([*states, *events, *images]):
            topic = {pb.ArmState: KEYS.state, pb.Event: KEYS.events}.get(type(msg), color)
            rec.write(topic, msg, i)
    _refused_or_read(path, _read_all)


# -- what the fuzzing found, kept as plain cases ------------------------------------------------


def test_a_state_without_a_pose_names_the_file(tmp_path: Path) -> None:
    """A state with no orientation raised a bare "quaternion has zero norm"."""
    path = tmp_path / "no-pose.mcap"
    with McapRecorder(path, {KEYS.state: pb.ArmState}) as rec:
        rec.write(KEYS.state, pb.ArmState(q=[0.0] * 7), 1)
    with pytest.raises(ValueError, match="no usable end-effector pose") as refused:
        load_demonstration(path)
    assert str(path) in str(refused.value)


def test_a_frame_of_the_wrong_size_names_the_file(tmp_path: Path) -> None:
    """numpy's reshape error named neither the file nor the frame."""
    path = tmp_path / "odd-frame.mcap"
    color = KEYS.camera("wrist", "color")
    with McapRecorder(path, {color: RawImage}) as rec:
        rec.write(color, RawImage(width=4, height=2, encoding="rgb8", data=bytes(5)), 1)
    with pytest.raises(ValueError, match="holds 5 bytes, not 4x2 rgb8") as refused:
        list(color_frames(path))
    assert str(path) in str(refused.value)
