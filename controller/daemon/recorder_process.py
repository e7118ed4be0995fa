"""The daemon's recordings, written by a process of its own.

Compressing and writing MCAP in a thread of the daemon took the interpreter lock from the
1 kHz loop: with a recording on, `tether bench loop` counted many times more late ticks
than without (docs/architecture.md, "Recordings"). So the daemon's threads only copy each
serialized message into a shared-memory frame ring (``controller.ipc.frames``), and a
writer process, started with the first recording, compresses and writes the files.

Each frame carries its key's tag and a bit per recording it belongs to, set from the
recordings running when it was offered: a recording taken off the topics (``detach``)
gets nothing offered after that moment, though its file is finished later. Starting and
finishing a recording are frames of the same ring, so they fall exactly between the
messages around them. The writer ends its chunks and flushes every
``controller.recording.FLUSH_PERIOD_S``, as before; if the daemon is killed, it writes what
the ring holds, flushes, and exits, leaving files that ``tether record recover`` makes
whole.
"""

from __future__ import annotations

import importlib
import multiprocessing as mp
import os
import pickle
import sys
import threading
import time
from collections import Counter
from collections.abc import Mapping
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from google.protobuf.message import Message

from controller.daemon.recorder import MAX_RECORDINGS, RecordingSummary
from controller.ipc.frames import FrameRing
from controller.recording import McapRecorder

#: The ring between the daemon and the writer [bytes]: ~8 s of 1 kHz state, wrench and tf,
#: ~2 s with the camera's frames. Small enough for a container's default 64 MiB /dev/shm.
RING_BYTES = 16 << 20
#: Recordings at once (a bit each in a frame's tag).
MAX_SLOTS = 4
#: A frame's tag: its key's tag in the low 16 bits, the recordings' bits above them.
KEY_BITS = 16
CONTROL_KEY = 0xFFFF
#: How often the writer looks at the ring when it was empty, and for its parent [s].
DRAIN_PERIOD_S = 0.004
PARENT_CHECK_S = 0.1
#: How long a start or stop frame may wait for room in a full ring, and a stop for the
#: writer's answer [s].
CONTROL_TIMEOUT_S = 5.0
STOP_TIMEOUT_S = 30.0


class RecorderProcessError(OSError):
    """The writer process failed a recording, or is gone; the message says which."""


class ProcessRecording:
    """One recording as the daemon sees it: what was offered to it, and how to finish it.

    Made by ``RecorderProcess.start``; ``RecorderProcess.offer`` counts into it."""

    def __init__(self, process: RecorderProcess, slot: int, path: Path, keys: frozenset[str]):
        self._process = process
        self.slot = slot
        self.path = path
        self.keys = keys
        self.counts: Counter[str] = Counter()
        self.dropped = 0
        self._started = time.perf_counter()

    def close(
        self,
        timeout_s: float = STOP_TIMEOUT_S,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
    ) -> RecordingSummary:
        """Finish the file (after every message offered to it), adding ``metadata``. Raises
        RecorderProcessError if the writer failed it or did not answer."""
        counts = self._process.finish(self, dict(metadata or {}), timeout_s)
        return RecordingSummary(
            str(self.path), counts, self.dropped, time.perf_counter() - self._started
        )

    def offer(self, key: str, data: bytes, log_time_ns: int) -> None:
        """Offer one message to this recording alone (the robot description it starts with)."""
        self._process.offer(key, data, log_time_ns, only=self)

    def status(self) -> dict[str, object]:
        return {
            "path": str(self.path),
            "queued": self._process.queued(),
            "dropped": self.dropped,
            "counts": dict(self.counts),
            "running_s": round(time.perf_counter() - self._started, 3),
        }


class RecorderProcess:
    """The writer process and the ring to it; started on the first ``start``."""

    def __init__(self, ring_bytes: int = RING_BYTES) -> None:
        self._ring_bytes = ring_bytes
        self._ring: FrameRing | None = None
        self._process: Any = None
        self._conn: Connection | None = None
        self._lock = threading.Lock()  # the ring's producer side and the running set
        self._control = threading.Lock()  # one finish at a time on the answer pipe
        self._running: tuple[ProcessRecording, ...] = ()
        self._reserved: set[int] = set()
        self._tags: dict[str, int] = {}
        self._answers: dict[int, tuple[str, Any]] = {}

    # -- the hot path (any thread) ------------------------------------------------------------
    @property
    def active(self) -> bool:
        return bool(self._running)

    def offer(
        self, key: str, data: bytes, log_time_ns: int, only: ProcessRecording | None = None
    ) -> None:
        """Copy one message into the ring for every running recording of ``key`` (or for
        ``only``)."""
        with self._lock:
            mine = [r for r in self._running if key in r.keys and only in (None, r)]
            if not mine:
                return
            bits = 0
            for r in mine:
                bits |= 1 << r.slot
            assert self._ring is not None
            written = self._ring.put(self._tags[key] | bits << KEY_BITS, log_time_ns, data)
        for r in mine:
            if written:
                r.counts[key] += 1
            else:
                r.dropped += 1

    # -- recordings ---------------------------------------------------------------------------
    def start(
        self,
        path: Path,
        channels: Mapping[str, type[Message]],
        metadata: Mapping[str, Mapping[str, str]] | None = None,
    ) -> ProcessRecording:
        """Begin a recording. Raises OSError if ``path`` cannot be written, ValueError if
        ``MAX_SLOTS`` run already."""
        path.parent.mkdir(parents=True, exist_ok=True)
        path.open("wb").close()  # a path that cannot be written fails here, at once
        self._ensure_started()
        with self._lock:
            used = {r.slot for r in self._running} | self._reserved
            free = [s for s in range(MAX_SLOTS) if s not in used]
            if not free:
                raise ValueError(f"path: {MAX_SLOTS} recordings are running; stop one first")
            for key in channels:
                self._tags.setdefault(key, len(self._tags))
            recording = ProcessRecording(self, free[0], path, frozenset(channels))
            classes = {k: _importable(c) for k, c in channels.items()}
            tags = {self._tags[k]: k for k in channels}
            self._reserved.add(recording.slot)  # _control_frame may let go of the lock
            try:
                self._control_frame(("start", recording.slot, str(path), classes, tags, metadata))
            finally:
                self._reserved.discard(recording.slot)
            self._running = (*self._running, recording)
        return recording

    def detach(self, recording: ProcessRecording) -> None:
        """Offer ``recording`` nothing from now on."""
        with self._lock:
            self._running = tuple(r for r in self._running if r is not recording)

    def finish(
        self, recording: ProcessRecording, metadata: dict[str, Mapping[str, str]], timeout_s: float
    ) -> dict[str, int]:
        """Detach ``recording`` and have the writer finish its file; the file's counts."""
        self.detach(recording)
        with self._lock:
            self._control_frame(("stop", recording.slot, metadata))
        with self._control:
            kind, value = self._answer(recording.slot, timeout_s)
        if kind == "error":
            raise RecorderProcessError(f"recording {recording.path} failed: {value}")
        return dict(value)

    def queued(self) -> int:
        """Messages in the ring that the writer has not taken yet (every recording's)."""
        return 0 if self._ring is None else self._ring.pending_frames()

    def close(self) -> None:
        """End the writer (after every recording was finished) and remove the ring."""
        if self._process is None:
            return
        with self._lock:
            try:
                self._control_frame(("exit",))
            except RecorderProcessError:
                pass
        self._process.join(STOP_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
        assert self._ring is not None and self._conn is not None
        self._conn.close()
        self._ring.close()
        self._ring.unlink()
        self._process = self._ring = self._conn = None

    # -- inside ------------------------------------------------------------------------------
    def _ensure_started(self) -> None:
        with self._lock:
            if self._process is not None:
                return
            self._ring = FrameRing.create(self._ring_bytes)
            ctx = mp.get_context("spawn")
            self._conn, theirs = ctx.Pipe(duplex=False)
            self._process = ctx.Process(
                target=_writer_main,
                args=(self._ring.name, theirs, os.getpid()),
                name="tether-recorder",
                daemon=True,
            )
            self._process.start()
            theirs.close()

    def _control_frame(self, op: tuple[Any, ...]) -> None:
        """Put a control frame (under ``_lock``), waiting for room while the ring is full."""
        assert self._ring is not None
        payload = pickle.dumps(op)
        deadline = time.monotonic() + CONTROL_TIMEOUT_S
        while not self._ring.put(CONTROL_KEY, 0, payload):
            if time.monotonic() > deadline or not self._process.is_alive():
                raise RecorderProcessError(
                    f"the recorder process took nothing for {CONTROL_TIMEOUT_S:g} s"
                )
            self._lock.release()  # let the writer's frees and other offers through
            try:
                time.sleep(0.001)
            finally:
                self._lock.acquire()

    def _answer(self, slot: int, timeout_s: float) -> tuple[str, Any]:
        """The writer's answer about ``slot`` (under ``_control``)."""
        assert self._conn is not None
        deadline = time.monotonic() + timeout_s
        while slot not in self._answers:
            left = deadline - time.monotonic()
            if left <= 0 or not self._conn.poll(left):
                alive = self._process is not None and self._process.is_alive()
                raise RecorderProcessError(
                    "the recorder process did not answer" if alive else "the recorder process died"
                )
            try:
                kind, answered, value = self._conn.recv()
            except EOFError:
                raise RecorderProcessError("the recorder process died") from None
            self._answers[answered] = (kind, value)
        return self._answers.pop(slot)


def _importable(cls: type[Message]) -> tuple[str, str]:
    """(module, name) under which the writer process imports ``cls``: protoc's modules name
    themselves by file (``tether_pb2``), not by the package they are imported from."""
    for name, module in list(sys.modules.items()):
        if getattr(module, cls.__name__, None) is cls:
            return name, cls.__name__
    raise ValueError(f"channels: {cls.__name__} is not importable from any loaded module")


class _Writer:
    """The writer process's side: the recordings open in it, by slot."""

    def __init__(self, ring: FrameRing, answers: Connection) -> None:
        self.ring = ring
        self.answers = answers
        self.keys: dict[int, str] = {}
        self.open: dict[int, McapRecorder] = {}
        self.errors: dict[int, str] = {}

    def drain(self) -> tuple[int, bool]:
        """Write what the ring holds; (frames taken, whether an ``exit`` came)."""
        frames = self.ring.take()
        for tag, log_time_ns, payload in frames:
            key_tag, bits = tag & CONTROL_KEY, tag >> KEY_BITS
            if key_tag == CONTROL_KEY:
                if self.control(pickle.loads(payload)):
                    return len(frames), True
                continue
            key = self.keys.get(key_tag)
            for slot, recorder in self.open.items():
                if bits >> slot & 1 and key is not None and slot not in self.errors:
                    self._guarded(slot, recorder.write_serialized, key, payload, log_time_ns)
        return len(frames), False

    def flush_due(self) -> None:
        for slot, recorder in self.open.items():
            if slot not in self.errors:
                self._guarded(slot, recorder.flush_if_due)

    def _guarded(self, slot: int, fn: Any, *args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # a full disk fails that recording, not the others
            self.errors[slot] = repr(exc)

    def control(self, op: tuple[Any, ...]) -> bool:
        """Carry out one control frame; True for ``exit``."""
        if op[0] == "start":
            _, slot, path, classes, tags, metadata = op
            self.keys.update(tags)
            self.errors.pop(slot, None)
            try:
                channels = {
                    k: getattr(importlib.import_module(module), name)
                    for k, (module, name) in classes.items()
                }
                self.open[slot] = McapRecorder(path, channels, metadata)
            except Exception as exc:
                self.errors[slot] = repr(exc)
            return False
        if op[0] == "stop":
            _, slot, metadata = op
            recorder = self.open.pop(slot, None)
            if recorder is not None:
                for name, record in metadata.items():
                    self._guarded(slot, recorder.add_metadata, name, record)
                self._guarded(slot, recorder.close)
            error = self.errors.pop(slot, None)
            if error is not None or recorder is None:
                self.answers.send(("error", slot, error or "it never started"))
            else:
                self.answers.send(("stopped", slot, dict(recorder.counts)))
            return False
        for slot, recorder in self.open.items():  # exit: finish whatever is still open
            self._guarded(slot, recorder.close)
        return True

    def keep_what_arrived(self) -> None:
        """The daemon is gone: write what the ring holds and flush, without finishing the
        files (what a killed recorder always left, for ``tether record recover``)."""
        self.drain()
        for slot, recorder in self.open.items():
            self._guarded(slot, recorder.flush)


def _writer_main(ring_name: str, answers: Connection, parent_pid: int) -> None:
    """The writer process: take frames, write each to its recordings, flush on time."""
    writer = _Writer(FrameRing.attach(ring_name), answers)
    next_check = time.monotonic() + PARENT_CHECK_S
    while True:
        taken, exit_ = writer.drain()
        if exit_:
            writer.ring.close()
            return
        writer.flush_due()
        now = time.monotonic()
        if now >= next_check:
            next_check = now + PARENT_CHECK_S
            if os.getppid() != parent_pid:
                writer.keep_what_arrived()
                os._exit(0)
        if not taken:
            time.sleep(DRAIN_PERIOD_S)


class Recordings:
    """The daemon's active recordings, written by a process of their own
    (``controller.daemon.recorder_process``). ``offer`` costs one attribute read while
    none runs."""

    def __init__(self) -> None:
        self._process = RecorderProcess()
        self._by_path: dict[str, ProcessRecording] = {}
        self._lock = threading.Lock()

    def offer(self, key: str, data: bytes, log_time_ns: int) -> None:
        self._process.offer(key, data, log_time_ns)

    @property
    def active(self) -> bool:
        return self._process.active

    def start(
        self,
        path: Path,
        channels: Mapping[str, type[Message]],
        metadata: Mapping[str, Mapping[str, str]] | None = None,
    ) -> ProcessRecording:
        with self._lock:
            key = str(path)
            if key in self._by_path:
                raise ValueError(f"path: already recording to {path}")
            if len(self._by_path) >= MAX_RECORDINGS:
                raise ValueError(
                    f"path: {MAX_RECORDINGS} recordings are running, the most at once; "
                    "stop one first"
                )
            recording = self._process.start(path, channels, metadata)
            self._by_path[key] = recording
            return recording

    def detach(self, path: str | None = None) -> ProcessRecording:
        """Take the recording at ``path`` (or the only one running) off the topics, at once;
        the caller finishes it with ``close``."""
        with self._lock:
            recording = self._by_path.pop(self._running(path))
            self._process.detach(recording)
        return recording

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
        with self._lock:
            running = list(self._by_path.values())
        return [r.status() for r in running]

    def close_all(self) -> list[RecordingSummary]:
        summaries = []
        for path in list(self._by_path):
            try:
                summaries.append(self.stop(path))
            except (OSError, ValueError):
                continue
        self._process.close()
        return summaries
