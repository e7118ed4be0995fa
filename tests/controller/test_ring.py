"""The shared-memory record ring: order, loss when lapped, the newest record, refusing a
ring of another layout, and whole records across processes while the writer runs."""

from __future__ import annotations

import multiprocessing as mp
import os
import subprocess
import sys
from collections.abc import Iterator
from multiprocessing.shared_memory import SharedMemory
from pathlib import Path

import numpy as np
import pytest

from controller.ipc import records
from controller.ipc.records import get_text, put_text
from controller.ipc.ring import NAME_PREFIX, SHM_DIR, RecordRing, RingError, remove_orphaned_rings
from controller.ipc.state_record import StateRecord
from drivers.force_torque import WrenchSample
from tether.bench.ipc import run_ipc_bench

RECORD = np.dtype([("n", "<u8"), ("q", "<f8", (7,)), ("check", "<u8")])
#: Records the writer process sends in the cross-process test.
CROSS_PROCESS_RECORDS = 200_000


def _record(n: int) -> np.ndarray:
    rec = np.zeros((), RECORD)
    rec["n"] = n
    rec["q"] = float(n)
    rec["check"] = n ^ 0x5A5A5A5A
    return rec


@pytest.fixture
def ring() -> Iterator[RecordRing]:
    made = RecordRing.create(RECORD, 8)
    yield made
    made.close()
    made.unlink()


def test_a_reader_gets_every_record_in_order_and_counts_what_it_lost(ring: RecordRing) -> None:
    reader = ring.reader()
    out = np.zeros(16, RECORD)
    for n in range(5):
        ring.write(_record(n))
    got = reader.read(out)
    assert (got.count, got.lost, got.first) == (5, 0, 0)
    assert out["n"][:5].tolist() == [0, 1, 2, 3, 4]
    assert reader.read(out).count == 0  # nothing new
    for n in range(5, 25):  # 20 more into a ring of 8: 12 are overwritten unread
        ring.write(_record(n))
    got = reader.read(out)
    assert (got.count, got.lost, got.first) == (8, 12, 17)
    assert out["n"][:8].tolist() == list(range(17, 25))


def test_a_reader_takes_at_most_what_its_buffer_holds_and_the_rest_next_time(
    ring: RecordRing,
) -> None:
    reader = ring.reader()
    for n in range(6):
        ring.write(_record(n))
    out = np.zeros(4, RECORD)
    assert reader.read(out).count == 4
    got = reader.read(out)
    assert (got.count, got.first) == (2, 4)
    assert out["n"][:2].tolist() == [4, 5]


def test_a_record_filled_in_place_is_read_only_once_the_block_ends(ring: RecordRing) -> None:
    reader = ring.reader()
    out = np.zeros(4, RECORD)
    with ring.writing() as slot:
        slot["n"] = 7
        slot["q"] = 7.0
        assert reader.read(out).count == 0  # half written: not handed out
    got = reader.read(out)
    assert got.count == 1 and out["n"][0] == 7 and out["q"][0].tolist() == [7.0] * 7


def test_latest_is_the_newest_whole_record(ring: RecordRing) -> None:
    reader = ring.reader()
    one = np.zeros((), RECORD)
    assert reader.latest(one) is None
    for n in range(11):
        ring.write(_record(n))
    assert reader.latest(one) == 10
    assert int(one["n"]) == 10 and float(one["q"][3]) == 10.0


def test_a_reader_from_start_gets_what_the_ring_still_holds(ring: RecordRing) -> None:
    for n in range(11):
        ring.write(_record(n))
    out = np.zeros(16, RECORD)
    got = ring.reader(from_start=True).read(out)
    assert (got.count, got.lost, got.first) == (8, 0, 3)


def test_attaching_checks_the_layout_and_names_what_is_wrong(ring: RecordRing) -> None:
    other = np.dtype([("n", "<u8"), ("q", "<f4", (7,)), ("check", "<u8")])
    with pytest.raises(RingError, match="another layout"):
        RecordRing.attach(ring.name, other)
    with pytest.raises(RingError, match="no such shared-memory ring"):
        RecordRing.attach("tether-no-such-ring", RECORD)
    block = SharedMemory(create=True, size=4096)
    try:
        assert block.buf is not None
        block.buf[:8] = b"notaring"
        with pytest.raises(RingError, match="not a record ring"):
            RecordRing.attach(block.name, RECORD)
    finally:
        block.close()
        block.unlink()
    attached = RecordRing.attach(ring.name, RECORD)
    ring.write(_record(7))
    assert attached.written == 1 and attached.capacity == 8
    attached.close()


def test_a_ring_refuses_what_cannot_be_shared() -> None:
    with pytest.raises(RingError, match="capacity"):
        RecordRing.create(RECORD, 1)
    with pytest.raises(RingError, match="object fields"):
        RecordRing.create(np.dtype([("x", object)]), 8)


def _write_records(name: str, count: int) -> None:
    ring = RecordRing.attach(name, RECORD)
    for n in range(count):
        ring.write(_record(n))
    ring.close()


def test_across_processes_every_record_read_is_whole_and_in_order() -> None:
    """A writer in another process fills a small ring as fast as it can while this one
    reads: the reader is lapped again and again, yet never holds a torn record, and what
    it read plus what it lost is everything that was written."""
    ring = RecordRing.create(RECORD, 64)
    try:
        reader = ring.reader(from_start=True)
        writer = mp.get_context("spawn").Process(
            target=_write_records, args=(ring.name, CROSS_PROCESS_RECORDS)
        )
        writer.start()
        out = np.zeros(16, RECORD)
        read = lost = 0
        last = -1
        while writer.is_alive() or reader.cursor < ring.written:
            got = reader.read(out)
            lost += got.lost
            records = out[: got.count]
            assert (records["check"] == records["n"] ^ 0x5A5A5A5A).all()
            assert (records["q"] == records["n"][:, None].astype(np.float64)).all()
            if got.count:  # out[k] is record first + k
                assert (records["n"] == got.first + np.arange(got.count)).all()
                assert got.first > last
                last = int(records["n"][-1])
            read += got.count
        writer.join(30)
        assert writer.exitcode == 0
        assert read + lost == CROSS_PROCESS_RECORDS
        assert read > 0 and last == CROSS_PROCESS_RECORDS - 1
        del records, out
    finally:
        ring.close()
        ring.unlink()


def test_the_ipc_bench_passes_every_record_through_both_channels() -> None:
    result = run_ipc_bench(0.3)
    ring, pipe = result["ring"], result["pickle_pipe"]
    assert isinstance(ring, dict) and isinstance(pipe, dict)
    assert ring["received"] + ring["lost"] == 300 and ring["missing"] == ring["lost"]
    assert pipe["received"] == 300
    assert ring["latency_us"]["p50"] > 0 and pipe["write_us"]["p50"] > 0


@pytest.fixture
def state_ring() -> Iterator[RecordRing]:
    """A ring of four ``STATE`` records, removed afterwards."""
    made = RecordRing.create(records.STATE, 4)
    try:
        yield made
    finally:
        made.close()
        made.unlink()


def test_a_state_record_copies_whole_in_every_form_a_caller_hands_over(
    state_ring: RecordRing,
) -> None:
    # A contiguous record goes as bytes; a numpy scalar or a strided buffer field by field.
    rec = np.zeros((), records.STATE)
    rec["time_s"], rec["q"], rec["ee_pose"] = 1.5, np.arange(7.0), np.eye(4)
    rec["active_skill"] = put_text("öffnen", 64)
    rec["errors"] = put_text("joint 3 near its limit\nF/T sensor silent", 512)
    rec["ft_sequence"] = -3
    reader = state_ring.reader()
    state_ring.write(rec)
    state_ring.write(rec[()])
    strided = np.zeros(4, records.STATE)[::2]
    assert reader.read(strided).count == 2
    contiguous = np.zeros(2, records.STATE)
    assert state_ring.reader(from_start=True).read(contiguous).count == 2
    for got in (*strided, *contiguous):
        v = records.StateValues._make(got.item())
        assert v.time_s == 1.5 and v.q.tolist() == list(range(7)) and v.ft_sequence == -3
        assert (v.ee_pose == np.eye(4)).all()
        assert get_text(v.active_skill) == "öffnen"
        assert get_text(v.errors).split("\n")[1] == "F/T sensor silent"


def test_a_filled_state_record_reads_back_field_for_field_through_the_ring(
    state_ring: RecordRing,
) -> None:
    # StateRecord writes STATE's numbers through raw views in one compiled call: each must
    # land in its own field, and the row must travel whole.
    rec = StateRecord()
    values = {name: np.arange(7.0) + 10 * k for k, name in enumerate(("q", "dq", "tau_j"))}
    pose = np.arange(16.0).reshape(4, 4)
    rec.fill(
        2.5,
        values["q"],
        values["dq"],
        values["tau_j"],
        -np.arange(7.0),
        pose,
        np.full(6, 0.5),
        np.full(6, -0.25),
        0.04,
        WrenchSample(2.499, 77, np.array([1.0, 2.0, 3.0]), np.array([-1.0, -2.0, -3.0])),
        12,
    )
    rec.record["mode"], rec.record["world"] = 3, 2
    rec.record["active_skill"] = put_text("latch", 64)
    state_ring.write_row(rec.row)
    got = np.zeros(1, records.STATE)
    assert state_ring.reader(from_start=True).read(got).count == 1
    v = records.StateValues._make(got[0].item())
    assert v.time_s == 2.5 and v.gripper_width_m == 0.04
    for name, expected in values.items():
        assert getattr(v, name).tolist() == expected.tolist()
    assert v.tau_ext.tolist() == (-np.arange(7.0)).tolist()
    assert (v.ee_pose == pose).all()
    assert v.ee_twist.tolist() == [0.5] * 6 and v.wrench_base.tolist() == [-0.25] * 6
    assert v.ft_time_s == 2.499 and v.ft_sequence == 77 and v.events == 12
    assert v.ft_force_n.tolist() == [1, 2, 3] and v.ft_torque_nm.tolist() == [-1, -2, -3]
    assert (v.mode, v.world, get_text(v.active_skill)) == (3, 2, "latch")
    q, dq, tau_j = values.values()
    rec.fill(2.6, q, dq, tau_j, -np.arange(7.0), pose, np.zeros(6), np.zeros(6), 0.0, None, 12)
    assert np.isnan(rec.record["ft_time_s"][0]) and rec.record["ft_sequence"][0] == 0


def test_a_row_of_the_wrong_size_is_refused_and_nothing_is_written(
    state_ring: RecordRing,
) -> None:
    with pytest.raises(RingError, match="not one record"):
        state_ring.write_row(np.zeros(1, np.uint8))  # would broadcast into the whole slot
    assert state_ring.written == 0


#: A process that makes a ring and dies without removing it, its resource tracker told to
#: forget it: as one killed together with its tracker leaves it.
ORPHAN_MAKER = """
import os
from multiprocessing import resource_tracker
import numpy as np
from controller.ipc.ring import RecordRing
ring = RecordRing.create(np.dtype([("x", "<f8")]), 4)
resource_tracker.unregister(ring._shm._name, "shared_memory")
print(ring.name, flush=True)
os._exit(0)
"""


def test_a_ring_whose_maker_died_without_removing_it_is_removed_and_a_live_ones_kept() -> None:
    made = subprocess.run(
        [sys.executable, "-c", ORPHAN_MAKER], capture_output=True, text=True, check=True
    )
    orphan = made.stdout.strip()
    assert orphan.startswith(NAME_PREFIX) and (SHM_DIR / orphan).exists()
    live = RecordRing.create(RECORD, 8)
    try:
        assert orphan in remove_orphaned_rings()
        assert not (SHM_DIR / orphan).exists()
        assert (SHM_DIR / live.name).exists()  # its maker, this process, is alive
    finally:
        live.close()
        live.unlink()


def test_only_rings_of_this_pid_namespace_with_a_dead_maker_are_judged(tmp_path: Path) -> None:
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    dead_pid, namespace = int(gone.stdout), str(os.stat("/proc/self/ns/pid").st_ino)
    names = {
        "dead": f"{NAME_PREFIX}{namespace}-{dead_pid}-00ff00ff",
        "alive": f"{NAME_PREFIX}{namespace}-{os.getpid()}-00ff00ff",
        "elsewhere": f"{NAME_PREFIX}1-{dead_pid}-00ff00ff",  # another namespace's pid
        "garbled": f"{NAME_PREFIX}{namespace}-notapid-00ff00ff",
        "not ours": "psm_00ff00ff",
    }
    for name in names.values():
        (tmp_path / name).write_bytes(b"")
    assert remove_orphaned_rings(tmp_path) == [names["dead"]]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        name for key, name in names.items() if key != "dead"
    )


def test_a_ring_that_cannot_be_removed_is_passed_over(tmp_path: Path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    namespace = str(os.stat("/proc/self/ns/pid").st_ino)
    (tmp_path / f"{NAME_PREFIX}{namespace}-{int(gone.stdout)}-00ff00ff").write_bytes(b"")

    def refuse(self: Path, missing_ok: bool = False) -> None:
        raise PermissionError(13, "another user's, in a sticky /dev/shm", str(self))

    monkeypatch.setattr(Path, "unlink", refuse)
    assert remove_orphaned_rings(tmp_path) == []  # a daemon starting is not held up by it
