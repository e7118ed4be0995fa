"""A ring of fixed-size records in shared memory: how the daemon's processes pass state and
commands at loop rate without a lock, a pickle or an allocation per record
(docs/architecture.md, "Processes").

One process writes; any number of processes read, each at its own pace. The records are a
numpy structured dtype, so a record is a fixed number of bytes at a fixed place, and a
reader copies it out with one assignment. Each slot carries a sequence word, a seqlock:
the writer makes it odd, writes the record, then makes it even (2·n + 2 for the n-th
record), so a reader that sees the same even word before and after its copy holds a whole
record, and one that sees any other word knows the record was being written or was
overwritten. A reader that falls a whole ring behind is told how many records it lost.

Hand-written, not a library: ``multiprocessing.Queue`` pickles every record and takes a
lock, zenoh's shared memory still goes through a session and a callback thread per sample,
and no maintained package offers a seqlock ring of numpy records. The ordering argument
relies on stores becoming visible in program order (x86-64's total store order, the robot
PC's); the sequence words make a torn record detectable, never silently used.
"""

from __future__ import annotations

import os
import secrets
import sys
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from multiprocessing import resource_tracker
from multiprocessing.shared_memory import SharedMemory
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

#: The header's "magic" word: b"TETHRING" read little-endian.
MAGIC = int.from_bytes(b"TETHRING", "little")
HEADER = np.dtype(
    [
        ("magic", "<u8"),
        ("layout", "<u8"),
        ("capacity", "<u8"),
        ("written", "<u8"),
        ("acknowledged", "<u8"),  # records the main reader is done with (``acknowledge``)
    ]
)
#: A reader retries a record this many times while the writer is in the middle of it.
TORN_RETRIES = 64
#: A ring's name: ``tether-ring-<pid namespace>-<creator's pid>-<random>``, so that a later
#: process can tell the rings of a creator that died without removing them
#: (``remove_orphaned_rings``).
NAME_PREFIX = "tether-ring-"
#: Where Linux keeps POSIX shared memory.
SHM_DIR = Path("/dev/shm")


class RingError(ValueError):
    """A ring could not be attached or used; the message names what does not match."""


def layout_id(dtype: np.dtype) -> int:
    """A 64-bit id of a record layout (field names, types, offsets), so that a process
    built with another layout is refused instead of misreading the bytes."""
    text = repr((dtype.descr, dtype.itemsize)).encode()
    return zlib.crc32(text) | (zlib.adler32(text) << 32)


def _pid_namespace() -> str:
    """This process' pid namespace (its inode), or "" where there is no /proc."""
    try:
        return str(os.stat("/proc/self/ns/pid").st_ino)
    except OSError:
        return ""


def _new_name() -> str:
    return f"{NAME_PREFIX}{_pid_namespace()}-{os.getpid()}-{secrets.token_hex(4)}"


def remove_orphaned_rings(directory: Path = SHM_DIR) -> list[str]:
    """Remove the rings whose creator is gone; return their names.

    A ring's creator removes it when it ends, and Python's resource tracker after a creator
    that was killed. A kill that takes the tracker along (a killed process group, a cgroup's
    OOM kill) leaves the ring in shared memory for good, 1.7 MB a daemon
    (docs/architecture.md, "The loop in a process of its own"). The daemon calls this as it
    starts. Only rings made in this pid namespace are judged: a pid from another one means
    nothing here. A process that still maps a removed ring keeps its memory; only the name
    goes."""
    namespace = _pid_namespace()
    removed = []
    for path in directory.glob(f"{NAME_PREFIX}*"):
        ring_namespace, _, rest = path.name.removeprefix(NAME_PREFIX).partition("-")
        pid = rest.partition("-")[0]
        if ring_namespace != namespace or not pid.isdigit() or _alive(int(pid)):
            continue
        try:
            path.unlink()
        except OSError:  # its last user was quicker, or it is another user's (/dev/shm is sticky)
            continue
        removed.append(path.name)
    return removed


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's
        return True
    return True


@dataclass(frozen=True)
class ReadResult:
    """What ``RingReader.read`` copied: ``count`` consecutive records into ``out[:count]``
    (``out[k]`` is record ``first + k``; records are numbered from 0), and ``lost``, the
    records overwritten before this reader got to them."""

    count: int
    lost: int
    first: int


def _slot_dtype(dtype: np.dtype) -> np.dtype:
    """A slot: the sequence word, then the record."""
    return np.dtype([("seq", "<u8"), ("record", np.dtype(dtype))], align=True)


def _rows_of(records: object, dtype: np.dtype) -> NDArray[np.uint8] | None:
    """Records of ``dtype`` (a C-contiguous array, or one ``np.void``) as a view of their
    bytes, a row (``dtype.itemsize``) each; None for anything else (another layout, a
    strided array). Copied as bytes, a state record takes about 1 µs; numpy's assignment
    of a structured record goes field by field and takes 20-30 µs, on the loop's tick and
    again in the reader."""
    if getattr(records, "dtype", None) != dtype:
        return None
    try:
        rows: NDArray[np.uint8] = np.frombuffer(records, np.uint8)  # type: ignore[call-overload]
    except (ValueError, BufferError):
        return None
    return rows.reshape(-1, dtype.itemsize)


class RecordRing:
    """A ring of ``capacity`` records of ``dtype`` in a named shared-memory block.

    ``create`` makes one (the writer's side; its creator unlinks it with ``unlink``),
    ``attach`` opens one by name in another process, checking that the layout matches.
    """

    def __init__(self, shm: SharedMemory, dtype: np.dtype) -> None:
        self._shm = shm
        self.dtype = np.dtype(dtype)
        self._header = np.ndarray((1,), HEADER, buffer=shm.buf)
        capacity = int(self._header["capacity"][0])
        slots = _slot_dtype(self.dtype)
        self._slots = np.ndarray((capacity,), slots, buffer=shm.buf, offset=HEADER.itemsize)
        self._seq = self._slots["seq"]
        self._records = self._slots["record"]
        # The same records as rows of bytes, which copy whole (``_rows_of``).
        assert slots.fields is not None
        start = slots.fields["record"][1]
        rows = np.ndarray(
            (capacity, slots.itemsize), np.uint8, buffer=shm.buf, offset=HEADER.itemsize
        )
        self._record_bytes = rows[:, start : start + self.dtype.itemsize]
        self._written = self._header["written"]
        self._acknowledged = self._header["acknowledged"]
        self.capacity = capacity
        self._next = int(self._written[0])

    @staticmethod
    def size_bytes(dtype: np.dtype, capacity: int) -> int:
        return HEADER.itemsize + capacity * _slot_dtype(dtype).itemsize

    @classmethod
    def create(cls, dtype: np.dtype, capacity: int, name: str | None = None) -> RecordRing:
        """A new, empty ring. Raises RingError for a capacity below 2 or a dtype with
        object fields (a pointer means nothing in another process)."""
        dtype = np.dtype(dtype)
        if capacity < 2:
            raise RingError(f"capacity: {capacity}; a ring holds at least 2 records")
        if dtype.hasobject:
            raise RingError(f"dtype: {dtype} has object fields, which cannot be shared")
        size = cls.size_bytes(dtype, capacity)
        shm = SharedMemory(name=name or _new_name(), create=True, size=size)
        header = np.ndarray((1,), HEADER, buffer=shm.buf)
        header[0] = (MAGIC, layout_id(dtype), capacity, 0, 0)
        del header  # a view left alive would keep the block from closing
        ring = cls(shm, dtype)
        ring._seq[:] = 0
        return ring

    @classmethod
    def attach(cls, name: str, dtype: np.dtype) -> RecordRing:
        """The ring called ``name``, made by another process with the same ``dtype``.
        Raises RingError if there is none, or if it is not a ring of this layout."""
        dtype = np.dtype(dtype)
        try:
            shm = SharedMemory(name=name)
        except FileNotFoundError:
            raise RingError(f"{name}: no such shared-memory ring") from None
        # Before 3.13 attaching registers the block with this process' resource tracker,
        # which would remove it when this process ends, under its creator's feet.
        if sys.version_info < (3, 13):
            resource_tracker.unregister(shm._name, "shared_memory")  # type: ignore[attr-defined]
        try:
            if shm.size < HEADER.itemsize:
                raise RingError(f"{name}: {shm.size} bytes, too small for a ring's header")
            header = np.ndarray((1,), HEADER, buffer=shm.buf)[0]
            magic, layout, capacity = (int(header[k]) for k in ("magic", "layout", "capacity"))
            del header
            if magic != MAGIC:
                raise RingError(f"{name}: not a record ring (magic {magic:#x})")
            if layout != layout_id(dtype):
                raise RingError(
                    f"{name}: its records have another layout than {dtype} (a process of "
                    "another version?)"
                )
            if shm.size < cls.size_bytes(dtype, capacity):
                raise RingError(f"{name}: {shm.size} bytes, too small for {capacity} records")
        except RingError:
            shm.close()
            raise
        return cls(shm, dtype)

    @staticmethod
    def remove(name: str) -> None:
        """Remove the ring called ``name``, whoever made it (its creator is gone): the block
        lives on until the last process that maps it closes it. Raises FileNotFoundError if
        there is none."""
        shm = SharedMemory(name=name)  # registered with the tracker, and unregistered by
        shm.close()  # unlink: the two balance
        shm.unlink()

    @property
    def name(self) -> str:
        return self._shm.name

    @property
    def written(self) -> int:
        """How many records have been written so far."""
        return int(self._written[0])

    @property
    def unacknowledged(self) -> int:
        """Records written that the main reader has not acknowledged yet: a writer that must
        lose none waits while they fill the ring (``RingReader.acknowledge``)."""
        return int(self._written[0]) - int(self._acknowledged[0])

    def write(self, record: np.void | NDArray[np.void]) -> int:
        """Append ``record`` (one record of ``dtype``, or a one-element array of it); returns
        its sequence number. Only one process may write to a ring."""
        n = self._next
        i = n % self.capacity
        self._seq[i] = 2 * n + 1  # odd: being written
        rows = _rows_of(record, self.dtype)
        if rows is None or len(rows) != 1:
            self._records[i] = record
        else:
            self._record_bytes[i] = rows[0]
        self._seq[i] = 2 * n + 2
        self._written[0] = n + 1
        self._next = n + 1
        return n

    def write_row(self, row: NDArray[np.uint8]) -> int:
        """``write`` for a record given as its bytes (``dtype.itemsize`` of them, a view the
        caller keeps): the loop's per-tick path, without ``write``'s look at what it was
        given (some 1.5 µs)."""
        if row.shape != self._record_bytes.shape[1:]:  # a shorter row would broadcast
            raise RingError(f"row: {row.shape} bytes, not one record's {self.dtype.itemsize}")
        n = self._next
        i = n % self.capacity
        self._seq[i] = 2 * n + 1  # odd: being written
        self._record_bytes[i] = row
        self._seq[i] = 2 * n + 2
        self._written[0] = n + 1
        self._next = n + 1
        return n

    @contextmanager
    def writing(self) -> Iterator[np.void]:
        """The next record's slot, to fill field by field in place (for big records: one
        copy fewer than ``write``); it counts as written when the block ends."""
        n = self._next
        i = n % self.capacity
        self._seq[i] = 2 * n + 1  # odd: being written
        yield self._records[i]
        self._seq[i] = 2 * n + 2
        self._written[0] = n + 1
        self._next = n + 1

    def reader(self, from_start: bool = False) -> RingReader:
        """A reader that gets the records written from now on (``from_start``: from the
        oldest the ring still holds)."""
        written = self.written
        start = max(0, written - self.capacity) if from_start else written
        return RingReader(self, start)

    def close(self) -> None:
        """Let go of the block in this process (views of it must be gone)."""
        self._seq = self._records = self._written = self._acknowledged = None  # type: ignore[assignment]
        self._record_bytes = None  # type: ignore[assignment]
        self._header = self._slots = None  # type: ignore[assignment]
        self._shm.close()

    def unlink(self) -> None:
        """Remove the block (its creator, once every process is done with it)."""
        self._shm.unlink()


class RingReader:
    """One reader's cursor into a ring: ``read`` takes every record since the last call,
    ``latest`` only the newest."""

    def __init__(self, ring: RecordRing, start: int) -> None:
        self._ring = ring
        self.cursor = start

    def acknowledge(self) -> None:
        """Tell the writer this reader is done with every record before its cursor (one
        reader of a ring, its main one, acknowledges)."""
        self._ring._acknowledged[0] = self.cursor

    def _copy(self, n: int, out: NDArray[np.void] | NDArray[np.uint8]) -> bool | None:
        """Copy record ``n`` into ``out`` (0-d or one element, or a row of its bytes): True
        when whole, False when overwritten by a later record, None when it is not (yet)
        written."""
        ring = self._ring
        i = n % ring.capacity
        done = 2 * n + 2
        for _ in range(TORN_RETRIES):
            before = int(ring._seq[i])
            if before == done - 1:
                continue  # the writer is in the middle of it
            if before < done:
                return None  # the slot still holds an older record
            if before > done:
                return False  # a later lap overwrote it
            out[...] = ring._record_bytes[i] if out.dtype == np.uint8 else ring._records[i]
            return int(ring._seq[i]) == done  # unchanged: the copy is whole
        return None

    def read(self, out: NDArray[np.void]) -> ReadResult:
        """Copy the records written since the last read into ``out`` (an array of the
        ring's dtype), at most ``len(out)`` of them, oldest first."""
        ring = self._ring
        written = ring.written
        if self.cursor >= written:  # nothing new: the common case of a polled ring
            return ReadResult(0, 0, self.cursor)
        lost = 0
        oldest = written - ring.capacity
        if self.cursor < oldest:
            lost = oldest - self.cursor
            self.cursor = oldest
        first = self.cursor
        count = 0
        rows = _rows_of(out, ring.dtype)
        while count < len(out) and self.cursor < written:
            whole = self._copy(self.cursor, out[count : count + 1] if rows is None else rows[count])
            if whole is None:
                break
            if whole is False:  # lapped while reading
                if count:
                    break  # hand back the unbroken run; the next read counts the loss
                skipped = max(ring.written - ring.capacity, self.cursor + 1) - self.cursor
                lost += skipped
                self.cursor += skipped
                first = self.cursor
                continue
            count += 1
            self.cursor += 1
        return ReadResult(count, lost, first)

    def latest(self, out: NDArray[np.void]) -> int | None:
        """Copy the newest whole record into ``out`` (one record); returns its sequence
        number, or None if nothing has been written. Moves the cursor past it."""
        ring = self._ring
        rows = _rows_of(out, ring.dtype)
        for _ in range(TORN_RETRIES):
            written = ring.written
            if written == 0:
                return None
            n = written - 1
            if self._copy(n, out if rows is None else rows[0]) is True:
                self.cursor = max(self.cursor, n + 1)
                return n
        return None
