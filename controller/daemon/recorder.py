"""Recording to MCAP from a thread, through a bounded queue: what ``tether record`` does on
the client side, fed by zenoh subscribers (the daemon writes its recordings in a process of
their own, ``controller.daemon.recorder_process``).

Each serialized message is handed to ``QueuedRecorder.offer`` (a check and a locked append);
the recorder's thread writes the queue to its file with ``McapRecorder.write_serialized``.
The queue is bounded in messages and in bytes: when the writer falls behind (a slow disk,
camera frames), new messages are dropped and counted, never buffered without bound.

The writer thread also ends the file's chunk and flushes it every
``controller.recording.FLUSH_PERIOD_S``, messages or not, so a recorder killed mid-recording
leaves a file that ``tether record recover`` makes whole, short of its last half second.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from google.protobuf.message import Message

from controller.recording import McapRecorder

#: Queue bounds per recording: ~10 s of 1 kHz state and wrench, or 64 MiB.
MAX_QUEUED_MESSAGES = 20_000
MAX_QUEUED_BYTES = 64 << 20
#: Recordings one daemon runs at once: each costs a thread, a queue and an open file.
MAX_RECORDINGS = 4
#: How often the writer thread drains its queue [s]: short batches keep its turns at the
#: interpreter lock short.
DRAIN_PERIOD_S = 0.004


@dataclass(frozen=True)
class RecordingSummary:
    path: str
    counts: dict[str, int]
    dropped: int
    duration_s: float

    def as_dict(self) -> dict[str, object]:
        return {
            "path": self.path,
            "counts": self.counts,
            "messages": sum(self.counts.values()),
            "dropped": self.dropped,
            "duration_s": round(self.duration_s, 3),
        }


class QueuedRecorder:
    """One MCAP file, written by its own thread.

    Args:
        path: File to create.
        channels: Full key -> message class; only these keys are recorded.
        metadata: MCAP metadata records (name -> {key: value}).
        max_messages, max_bytes: Queue bounds; past them new messages are dropped.
    """

    def __init__(
        self,
        path: str | Path,
        channels: Mapping[str, type[Message]],
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        max_messages: int = MAX_QUEUED_MESSAGES,
        max_bytes: int = MAX_QUEUED_BYTES,
    ) -> None:
        self._recorder = McapRecorder(path, channels, metadata)
        self._closing_metadata: dict[str, Mapping[str, str]] = {}
        self.path = self._recorder.path
        self._keys = frozenset(channels)
        self._queue: deque[tuple[str, bytes, int]] = deque()
        self._queued_bytes = 0
        self._lock = threading.Lock()
        self._max_messages = max_messages
        self._max_bytes = max_bytes
        self.dropped = 0
        self._started = time.perf_counter()
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._run, name=f"recorder-{self.path.name}", daemon=True
        )
        self._thread.start()

    @property
    def keys(self) -> frozenset[str]:
        return self._keys

    def offer(self, key: str, data: bytes, log_time_ns: int) -> bool:
        """Queue one message (any thread). False if the key is not recorded or it was dropped."""
        if key not in self._keys:
            return False
        with self._lock:
            if (
                len(self._queue) >= self._max_messages
                or self._queued_bytes + len(data) > self._max_bytes
                or self._stop.is_set()
            ):
                self.dropped += 1
                return False
            self._queue.append((key, data, log_time_ns))
            self._queued_bytes += len(data)
        return True

    def _take(self) -> deque[tuple[str, bytes, int]]:
        with self._lock:
            batch, self._queue = self._queue, deque()
            self._queued_bytes = 0
        return batch

    def _run(self) -> None:
        try:
            while not self._stop.wait(DRAIN_PERIOD_S):
                self._write(self._take())
                self._recorder.flush_if_due()
            self._write(self._take())
            for name, record in self._closing_metadata.items():
                self._recorder.add_metadata(name, record)
        except BaseException as exc:  # a full disk must not kill the daemon; report it on close
            self._error = exc
        finally:
            try:
                self._recorder.close()
            except Exception as exc:
                self._error = self._error or exc

    def _write(self, batch: deque[tuple[str, bytes, int]]) -> None:
        write = self._recorder.write_serialized
        for key, data, log_time_ns in batch:
            write(key, data, log_time_ns)

    def close(
        self, timeout_s: float = 30.0, metadata: Mapping[str, Mapping[str, str]] | None = None
    ) -> RecordingSummary:
        """Write what is queued, add ``metadata`` (what is only known at the end), finish
        the file and stop the thread. Raises OSError if writing failed."""
        self._closing_metadata = dict(metadata or {})
        self._stop.set()
        self._thread.join(timeout_s)
        if self._error is not None:
            raise OSError(f"recording {self.path} failed: {self._error}")
        return RecordingSummary(
            str(self.path),
            dict(self._recorder.counts),
            self.dropped,
            time.perf_counter() - self._started,
        )

    def status(self) -> dict[str, object]:
        return {
            "path": str(self.path),
            "queued": len(self._queue),
            "dropped": self.dropped,
            "counts": dict(self._recorder.counts),
            "running_s": round(time.perf_counter() - self._started, 3),
        }
