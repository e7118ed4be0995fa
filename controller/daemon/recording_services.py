"""The ``srv/record/*`` services: recordings the daemon writes into its recordings folder.

A request names a file in the folder, never a path (``recording_files``). ``record/stop`` may
stop on the device clock (``at_time_s``), so that a seeded recording holds the same samples
every time; the stop must name a time at most ``MAX_STOP_AHEAD_S`` ahead and waits for it at
most ``RECORD_STOP_TIMEOUT_S``, then is withdrawn and the recording goes on. Backend plug-ins
start recordings through ``prepare`` and ``start`` (a demonstration, say).
"""

from __future__ import annotations

from collections.abc import Mapping
from concurrent.futures import Future
from pathlib import Path
from typing import TYPE_CHECKING

from google.protobuf.message import Message

from controller.daemon.dispatch import Handler
from controller.daemon.events import Kind
from controller.daemon.loop import ControlLoop
from controller.daemon.publishers import device_ns
from controller.daemon.recorder import QueuedRecorder, RecordingSummary
from controller.daemon.recording_files import MAX_PIECE_BYTES
from controller.daemon.requests import RequestError, given, integer, text
from controller.daemon.split import LoopProcess
from controller.protocol import tether_pb2 as pb
from controller.protocol.topics import TOPIC_TYPES, resolve_topics

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon

#: How long a service waits for the loop to take its request [s].
LOOP_TIMEOUT_S = 5.0
#: How far ahead of the device clock a recording may be stopped [s], and how long (wall
#: clock) a stop waits for that time before it gives up and leaves the recording running [s].
MAX_STOP_AHEAD_S = 30.0
RECORD_STOP_TIMEOUT_S = 45.0
#: How long a stop waits for the publisher to catch up with the loop [s] (the state ring
#: holds 1 s; a publisher further behind has lost states already).
STOP_CATCH_UP_S = 2.0

Channels = dict[str, type[Message]]
Records = dict[str, dict[str, str]]


def metadata_records(metadata: Mapping[str, pb.MetadataRecord]) -> Records:
    """A request's metadata as MCAP metadata records (name -> strings)."""
    records: Records = {}
    for name, record in metadata.items():
        text(name, "metadata", 200)
        records[name] = dict(record.entries)
    return records


def summary_reply(summary: RecordingSummary) -> pb.RecordingSummary:
    return pb.RecordingSummary(
        path=summary.path,
        counts=summary.counts,
        messages=sum(summary.counts.values()),
        dropped=summary.dropped,
        duration_s=round(summary.duration_s, 3),
    )


def status_reply(status: Mapping[str, object]) -> pb.RecordingStatus:
    return pb.RecordingStatus(**status)  # type: ignore[arg-type]


class RecordingServices:
    """Args: daemon: the running daemon (loop, recordings, folder, events)."""

    def __init__(self, daemon: Daemon) -> None:
        self.daemon = daemon
        self.loop: ControlLoop | LoopProcess = daemon.loop

    def handlers(self) -> dict[str, tuple[Handler, str]]:
        """Service name -> (handler, lane)."""
        return {
            "record/start": (self.record_start, "quick"),
            "record/stop": (self.record_stop, "slow"),
            "record/status": (self.record_status, "quick"),
            "record/fetch": (self.record_fetch, "quick"),
        }

    # -- for plug-ins too -----------------------------------------------------------------------
    def prepare(
        self,
        client: str,
        name: str,
        topics: list[str],
        metadata: Mapping[str, pb.MetadataRecord],
        overwrite: bool,
    ) -> tuple[Path, Channels, Records]:
        """Path, channels and metadata of a recording request, checked (nothing started)."""
        path = self.daemon.recording_folder.path(name)
        try:
            channels = resolve_topics(self.daemon.config.keys, topics or None)
        except ValueError as exc:
            raise RequestError("topics", str(exc).removeprefix("topics: ")) from None
        if path.exists() and not overwrite:
            raise RequestError("name", f"{path.name} exists; pass overwrite to replace it")
        records = {"tether.recording": self.daemon.recording_metadata(client)}
        records.update(metadata_records(metadata))
        return path, channels, records

    def start(self, path: Path, channels: Channels, records: Records) -> pb.RecordStartReply:
        try:
            recorder: QueuedRecorder = self.daemon.recordings.start(path, channels, records)
        except OSError as exc:
            raise RequestError("name", f"cannot write {path}: {exc.strerror or exc}") from None
        except ValueError as exc:
            raise RequestError("name", str(exc).removeprefix("path: ")) from None
        # The robot's description is static: each recording starts with it, whenever its
        # next periodic publication would come.
        description = f"{self.daemon.config.keys.prefix}/robot_description"
        recorder.offer(
            description,
            self.daemon.frames.description_bytes,
            device_ns(self.daemon.device_now_s()),
        )
        self.daemon.events.publish(
            Kind.INFO, "recorder", f"recording to {path}", {"path": str(path)}
        )
        return pb.RecordStartReply(
            name=path.name, path=str(recorder.path), topics=sorted(recorder.keys)
        )

    # -- services -------------------------------------------------------------------------------
    def record_start(self, request: pb.RecordStartRequest) -> pb.RecordStartReply:
        prepared = self.prepare(
            request.client,
            request.name,
            list(request.topics),
            request.metadata,
            request.overwrite,
        )
        return self.start(*prepared)

    def record_stop(self, request: pb.RecordStopRequest) -> pb.RecordingSummary:
        name = given(request, "name", None)
        records = metadata_records(request.metadata)
        path = None if name is None else str(self.daemon.recording_folder.path(name))
        at_time = given(request, "at_time_s", None)
        if at_time is not None and not at_time <= self.loop.now_s + MAX_STOP_AHEAD_S:
            raise RequestError(
                "at_time_s",
                f"{at_time:g} s is more than {MAX_STOP_AHEAD_S:g} s past the device clock "
                f"({self.loop.now_s:.3f} s)",
            )
        try:
            if at_time is None:
                self.loop.catch_up(STOP_CATCH_UP_S)  # what the loop did up to now is in it
                summary = self.daemon.recordings.stop(path, records)
            else:  # stop on the device clock: what is recorded does not hang on this request
                self.daemon.recordings.check_running(path)  # nothing to wait for: say so now
                summary = self._detach_at(path, float(at_time)).close(metadata=records)
        except ValueError as exc:
            raise RequestError("name", str(exc).removeprefix("path: ")) from None
        reply = summary_reply(summary)
        self.daemon.events.publish(
            Kind.INFO, "recorder", f"recorded {summary.path}", summary.as_dict()
        )
        return reply

    def _detach_at(self, path: str | None, time_s: float) -> QueuedRecorder:
        """The recording at ``path``, taken off the topics on the first tick at or after
        device time ``time_s``. If that tick does not come within RECORD_STOP_TIMEOUT_S (the
        arm on its brakes, say), the stop is withdrawn and the recording goes on."""
        taken: Future[QueuedRecorder] = Future()

        def detach() -> None:
            if not taken.set_running_or_notify_cancel():
                return  # withdrawn: the request timed out
            try:
                taken.set_result(self.daemon.recordings.detach(path))
            except ValueError as exc:
                taken.set_exception(exc)

        self.loop.schedule(time_s, detach)
        try:
            return taken.result(RECORD_STOP_TIMEOUT_S)
        except TimeoutError:
            if not taken.cancel():  # it was taken off just now
                return taken.result()
            raise RequestError(
                "at_time_s",
                f"device time {time_s:g} s not reached within {RECORD_STOP_TIMEOUT_S:g} s "
                f"(now {self.loop.now_s:.3f} s); the recording goes on",
            ) from None

    def record_status(self, request: pb.RecordStatusRequest) -> pb.RecordStatusReply:
        folder = self.daemon.recording_folder
        return pb.RecordStatusReply(
            recordings=[status_reply(s) for s in self.daemon.recordings.status()],
            folder=str(folder.root),
            files=[pb.RecordingFile(name=n, bytes=b) for n, b in folder.listing()],
            topics=list(TOPIC_TYPES),
        )

    def record_fetch(self, request: pb.RecordFetchRequest) -> pb.RecordFetchReply:
        """A piece of a finished recording."""
        folder = self.daemon.recording_folder
        path = folder.path(request.name)
        if self.daemon.recordings.is_recording(str(path)):
            raise RequestError("name", f"{request.name} is still being recorded; stop it first")
        offset = integer(request.offset, "offset", 0, 1 << 50)
        length = integer(given(request, "length", MAX_PIECE_BYTES), "length", 1, MAX_PIECE_BYTES)
        data, size = folder.piece(request.name, offset, length)
        return pb.RecordFetchReply(name=request.name, offset=offset, size=size, data=data)
