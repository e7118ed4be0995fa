"""A ring of variable-length frames in shared memory: serialized messages from the daemon's
threads to a process that writes them to disk (docs/architecture.md, "Processes").

Any thread of the producing process may ``put`` (they take a lock among themselves); one
consumer process ``take``s. The producer advances ``head`` after a frame is written, the
consumer advances ``tail`` after it has copied frames out, and neither waits for the other:
a frame that does not fit in the free space is refused (the caller counts it as dropped),
so a slow disk never stalls the loop. Frames are 8-byte aligned; one that would run past
the end is written at the start instead, behind a padding frame. Ordering as in
``controller.ipc.ring``: stores become visible in program order (x86-64).

Hand-written for the same reason as the record ring: ``multiprocessing.Queue`` pickles and
locks per item, and its feeder thread takes the interpreter lock for every message.
"""

from __future__ import annotations

import struct
import threading
from multiprocessing.shared_memory import SharedMemory

#: Header: magic, capacity [bytes], head, tail (bytes ever written and ever consumed), and
#: the frames ever written and ever consumed.
_HEADER = struct.Struct("<QQQQQQ")
_HEAD_AT, _TAIL_AT, _PUT_AT, _TAKEN_AT = 16, 24, 32, 40
_U64 = struct.Struct("<Q")
#: A frame: payload length [bytes], tag, log time [ns]; then the payload, padded to 8.
_FRAME = struct.Struct("<IIq")
MAGIC = int.from_bytes(b"TETHFRMS", "little")
#: The tag of a padding frame, which fills the ring's end when a frame starts over at 0.
PAD_TAG = 0xFFFFFFFF


class FrameRingError(ValueError):
    """A frame ring could not be made or attached; the message names what is wrong."""


def _aligned(n: int) -> int:
    return (n + 7) & ~7


def _buffer(shm: SharedMemory) -> memoryview:
    buf = shm.buf
    if buf is None:
        raise FrameRingError(f"{shm.name}: the block is closed")
    return buf


class FrameRing:
    """``capacity`` bytes of frames in a named shared-memory block. ``create`` makes one
    (the producer's side, which unlinks it), ``attach`` opens it in the consumer."""

    def __init__(self, shm: SharedMemory, owner: bool) -> None:
        self._shm = shm
        self._buf: memoryview | None = _buffer(shm)
        self.owner = owner
        capacity = _HEADER.unpack_from(self._buf, 0)[1]
        self.capacity = int(capacity)
        self._base = _HEADER.size
        self._lock = threading.Lock()

    @classmethod
    def create(cls, capacity: int) -> FrameRing:
        if capacity < 4096 or capacity % 8:
            raise FrameRingError(f"capacity: {capacity}; at least 4096 bytes, a multiple of 8")
        shm = SharedMemory(create=True, size=_HEADER.size + capacity)
        _HEADER.pack_into(_buffer(shm), 0, MAGIC, capacity, 0, 0, 0, 0)
        return cls(shm, owner=True)

    @classmethod
    def attach(cls, name: str) -> FrameRing:
        try:
            shm = SharedMemory(name=name)
        except FileNotFoundError:
            raise FrameRingError(f"{name}: no such frame ring") from None
        magic, capacity = _HEADER.unpack_from(_buffer(shm), 0)[:2]
        if magic != MAGIC or shm.size < _HEADER.size + capacity:
            shm.close()
            raise FrameRingError(f"{name}: not a frame ring")
        return cls(shm, owner=False)

    @property
    def name(self) -> str:
        return self._shm.name

    @property
    def max_payload(self) -> int:
        """The largest payload a frame may carry [bytes]: a quarter of the ring."""
        return self.capacity // 4 - _FRAME.size

    def pending_bytes(self) -> int:
        """Bytes written and not yet consumed."""
        return self._u64(_HEAD_AT) - self._u64(_TAIL_AT)

    def pending_frames(self) -> int:
        """Frames written and not yet consumed."""
        return self._u64(_PUT_AT) - self._u64(_TAKEN_AT)

    def _live(self) -> memoryview:
        if self._buf is None:
            raise FrameRingError(f"{self._shm.name}: closed")
        return self._buf

    def _u64(self, at: int) -> int:
        return int(_U64.unpack_from(self._live(), at)[0])

    def put(self, tag: int, log_time_ns: int, payload: bytes | memoryview) -> bool:
        """Append one frame; False (nothing written) if the free space cannot hold it or it
        is larger than ``max_payload``. Any thread of the producing process."""
        size = len(payload)
        if size > self.max_payload:
            return False
        need = _aligned(_FRAME.size + size)
        with self._lock:
            head = self._u64(_HEAD_AT)
            at = head % self.capacity
            to_end = self.capacity - at
            skip = to_end if to_end < need else 0
            if head + skip + need - self._u64(_TAIL_AT) > self.capacity:
                return False
            buf, base = self._live(), self._base
            if skip:
                if skip >= _FRAME.size:
                    _FRAME.pack_into(buf, base + at, skip - _FRAME.size, PAD_TAG, 0)
                at = 0
            _FRAME.pack_into(buf, base + at, size, tag, log_time_ns)
            start = base + at + _FRAME.size
            buf[start : start + size] = payload
            _U64.pack_into(buf, _PUT_AT, self._u64(_PUT_AT) + 1)
            _U64.pack_into(buf, _HEAD_AT, head + skip + need)  # last: the frame is whole
        return True

    def take(self, max_frames: int = 4096) -> list[tuple[int, int, bytes]]:
        """Copy out up to ``max_frames`` frames (tag, log time [ns], payload), oldest first,
        and free their space. The consumer only."""
        tail, head = self._u64(_TAIL_AT), self._u64(_HEAD_AT)
        frames: list[tuple[int, int, bytes]] = []
        buf, base = self._live(), self._base
        while tail < head and len(frames) < max_frames:
            at = tail % self.capacity
            to_end = self.capacity - at
            if to_end < _FRAME.size:  # too short for a frame header: the writer skipped it
                tail += to_end
                continue
            size, tag, log_time_ns = _FRAME.unpack_from(buf, base + at)
            if tag == PAD_TAG:
                tail += to_end
                continue
            start = base + at + _FRAME.size
            frames.append((int(tag), int(log_time_ns), bytes(buf[start : start + size])))
            tail += _aligned(_FRAME.size + size)
        _U64.pack_into(buf, _TAKEN_AT, self._u64(_TAKEN_AT) + len(frames))
        _U64.pack_into(buf, _TAIL_AT, tail)
        return frames

    def close(self) -> None:
        self._buf = None
        self._shm.close()

    def unlink(self) -> None:
        self._shm.unlink()
