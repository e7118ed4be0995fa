"""Recording to MCAP off the loop thread, through a bounded queue.

Publishers hand each serialized message to ``Recordings.offer`` (a check and, while a recording
runs, a locked append); a thread per recording writes the queue to its file with
``McapRecorder.write_serialized``. The queue is bounded in messages and in bytes: when the
writer falls behind (a slow disk, camera frames), new messages are dropped and counted, never
buffered without bound, and the loop never waits for the disk.

The writer thread also ends the file's chunk and flushes it every
``controller.recording.FLUSH_PERIOD_S``, messages or not, so a daemon killed mid-recording
leaves a file that ``tether record recover`` makes whole, short of its last half second. The
compression and the write happen on that thread, never on the loop's.

``tether record`` uses the same class on the client side, fed by zenoh subscribers.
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
            if self._stop.is_set():  # came after the stop: not this recording's, not lost
                return False
            if (
                len(self._queue) >= self._max_messages
                or self._queued_bytes + len(data) > self._max_bytes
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


class Recordings:
    """The daemon's active recordings. ``offer`` costs one attribute read while none runs."""

    def __init__(self) -> None:
        self._active: tuple[QueuedRecorder, ...] = ()
        self._by_path: dict[str, QueuedRecorder] = {}
        self._lock = threading.Lock()

    def offer(self, key: str, data: bytes, log_time_ns: int) -> None:
        for recorder in self._active:
            recorder.offer(key, data, log_time_ns)

    @property
    def active(self) -> bool:
        return bool(self._active)

    def start(
        self,
        path: Path,
        channels: Mapping[str, type[Message]],
        metadata: Mapping[str, Mapping[str, str]] | None = None,
    ) -> QueuedRecorder:
        with self._lock:
            key = str(path)
            if key in self._by_path:
                raise ValueError(f"path: already recording to {path}")
            if len(self._by_path) >= MAX_RECORDINGS:
                raise ValueError(
                    f"path: {MAX_RECORDINGS} recordings are running, the most at once; "
                    "stop one first"
                )
            recorder = QueuedRecorder(path, channels, metadata)
            self._by_path[key] = recorder
            self._active = tuple(self._by_path.values())
            return recorder

    def detach(self, path: str | None = None) -> QueuedRecorder:
        """Take the recording at ``path`` (or the only one running) off the topics, at once;
        the caller finishes it with ``close``."""
        with self._lock:
            recorder = self._by_path.pop(self._running(path))
            self._active = tuple(self._by_path.values())
        return recorder

    def check_running(self, path: str | None = None) -> None:
        """Raise the ValueError ``detach`` would, without taking anything off: a stop that
        waits for its time learns at once that there is nothing to stop."""
        with self._lock:
            self._running(path)

    def _running(self, path: str | None) -> str:
        """The path of the recording at ``path`` (or of the only one running); ValueError
        if there is none. Under the lock."""
        if path is None:
            if len(self._by_path) != 1:
                raise ValueError(
                    f"path: {len(self._by_path)} recordings running; name the one to stop"
                )
            return next(iter(self._by_path))
        if path not in self._by_path:
            running = ", ".join(self._by_path) or "none"
            raise ValueError(f"path: not recording to {path} (running: {running})")
        return path

    def stop(
        self, path: str | None = None, metadata: Mapping[str, Mapping[str, str]] | None = None
    ) -> RecordingSummary:
        """Stop the recording at ``path`` (or the only one running), adding ``metadata``."""
        return self.detach(path).close(metadata=metadata)

    def is_recording(self, path: str) -> bool:
        return path in self._by_path

    def status(self) -> list[dict[str, object]]:
        return [r.status() for r in self._active]

    def close_all(self) -> list[RecordingSummary]:
        summaries = []
        for path in list(self._by_path):
            try:
                summaries.append(self.stop(path))
            except (OSError, ValueError):
                continue
        return summaries
