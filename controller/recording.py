"""MCAP recordings of wire messages, with their protobuf schemas, readable by the mcap
library and by Foxglove.

Every channel is declared when the recording opens, so a channel and its schema are in the
file even if no message ever arrives on it. The recorder is not thread-safe: one thread
writes (the daemon gives it its own).

A recorder killed mid-recording (SIGKILL, a crash) cannot write the summary and footer that
the mcap library's default reader starts from. So the recorder writes the metadata known at
the start before any message, and ends a chunk and flushes the file every
``FLUSH_PERIOD_S``: what was recorded up to then is on disk, and ``tether record recover``
(``controller.recovery``) rebuilds an indexed file from it. The readers here refuse a cut-off
file with an error that says so.
"""

from __future__ import annotations

import io
import struct
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from google.protobuf.message import Message
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.decoder import DecoderFactory
from mcap_protobuf.schema import register_schema

PROFILE = "tether"
#: How often the recorder ends its chunk and flushes the file [s]: a recorder killed at any
#: moment leaves at most this much (plus one writer-thread batch) unwritten. Each flush
#: compresses a smaller chunk, which costs a little compression ratio, not time.
FLUSH_PERIOD_S = 0.5
#: The MCAP magic, at both ends of a complete file.
MAGIC = b"\x89MCAP0\r\n"
#: A Footer record: opcode, length, summary start, summary offset start, summary CRC.
FOOTER_BYTES = 1 + 8 + 8 + 8 + 4


class RecordingError(ValueError):
    """A file that cannot be read as a recording; the message names it and says why."""


class TruncatedRecordingError(RecordingError):
    """A recording that ends before its footer: its recorder was killed mid-file."""

    def __init__(self, path: Path, detail: str) -> None:
        super().__init__(
            f"{path} {detail} (the recorder was killed?): run `tether record recover {path}`"
        )
        self.path = path


class McapRecorder:
    """Args:
    path: File to create (parents are created).
    channels: topic -> protobuf message class, declared up front.
    metadata: name -> {key: value} records written at the start (e.g. "tether.demo"),
        before any message, and flushed to the file at once.
    flush_period_s: End the chunk and flush the file at least this often while messages
        arrive [s]; a caller whose messages may pause calls ``flush_if_due`` meanwhile.
    """

    def __init__(
        self,
        path: str | Path,
        channels: Mapping[str, type[Message]],
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        flush_period_s: float = FLUSH_PERIOD_S,
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="tether")
        self._channels: dict[str, int] = {}
        self._classes: dict[str, type[Message]] = {}
        self._sequence: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        schemas: dict[str, int] = {}
        for topic, cls in channels.items():
            name = cls.DESCRIPTOR.full_name
            if name not in schemas:
                schemas[name] = register_schema(self._writer, cls)
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="protobuf", schema_id=schemas[name]
            )
            self._classes[topic] = cls
            self._sequence[topic] = 0
            self.counts[topic] = 0
        for name, record in (metadata or {}).items():
            self.add_metadata(name, record)
        self._flush_period_s = flush_period_s
        self._flush_due_s = 0.0
        self._closed = False
        # Header and metadata reach the file now. The schemas and channels wait in the open
        # chunk (the mcap Writer puts them there) and are written with the first message.
        self.flush()

    @property
    def topics(self) -> list[str]:
        return list(self._channels)

    def add_metadata(self, name: str, record: Mapping[str, str]) -> None:
        self._writer.add_metadata(name, {str(k): str(v) for k, v in record.items()})

    def write(self, topic: str, message: Message, log_time_ns: int) -> None:
        """Write one message on a declared topic; raises KeyError for an undeclared one."""
        if not isinstance(message, self._classes[topic]):
            raise TypeError(
                f"{topic}: expected {self._classes[topic].__name__}, got {type(message).__name__}"
            )
        self.write_serialized(topic, message.SerializeToString(), log_time_ns)

    def write_serialized(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Write an already-serialized message (a zenoh payload) on a declared topic."""
        channel = self._channels[topic]
        self._sequence[topic] += 1
        self._writer.add_message(
            channel_id=channel,
            log_time=log_time_ns,
            publish_time=log_time_ns if publish_time_ns is None else publish_time_ns,
            data=data,
            sequence=self._sequence[topic],
        )
        self.counts[topic] += 1
        if time.monotonic() >= self._flush_due_s:
            self.flush()

    def flush(self) -> None:
        """End the chunk in progress and hand everything written so far to the OS: it
        survives this process being killed (not a power cut: there is no fsync)."""
        # The mcap Writer's public flush (mcap >= 1.6, as pinned); test_recorder.py pins it.
        self._writer.flush()
        self._flush_due_s = time.monotonic() + self._flush_period_s

    def flush_if_due(self) -> None:
        """Flush if ``flush_period_s`` has passed since the last flush (cheap otherwise)."""
        if not self._closed and time.monotonic() >= self._flush_due_s:
            self.flush()

    def close(self) -> None:
        """Finish the file (summary, indexes). Idempotent."""
        if not self._closed:
            self._closed = True
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class RecordedMessage:
    topic: str
    log_time_ns: int
    message: Any


def check_complete(path: str | Path) -> None:
    """Raise RecordingError unless ``path`` starts as an MCAP file and ends with its footer;
    TruncatedRecordingError if it is cut off. Reads a few bytes at each end."""
    path = Path(path)
    with path.open("rb") as stream:
        head = stream.read(len(MAGIC))
        size = stream.seek(0, io.SEEK_END)
        if size == 0:
            raise RecordingError(f"{path} is empty (was its recorder killed before it wrote?)")
        if head != MAGIC[: len(head)]:
            raise RecordingError(
                f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)"
            )
        tail = b""
        if size >= 2 * len(MAGIC) + FOOTER_BYTES:
            stream.seek(-(FOOTER_BYTES + len(MAGIC)), io.SEEK_END)
            tail = stream.read()
    footer_head = struct.pack("<BQ", Opcode.FOOTER, FOOTER_BYTES - 9)
    if not (tail.endswith(MAGIC) and tail.startswith(footer_head)):
        raise TruncatedRecordingError(path, "is cut off: it ends before the MCAP footer")


def read_messages(path: str | Path, topics: list[str] | None = None) -> Iterator[RecordedMessage]:
    """Decoded messages of a recording in log-time order, optionally only ``topics``.
    Raises RecordingError for a file that is not a complete MCAP."""
    check_complete(path)
    with Path(path).open("rb") as stream:
        try:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=topics, log_time_order=True
            ):
                yield RecordedMessage(channel.topic, message.log_time, decoded)
        except Exception as exc:  # whatever the reader raises: see ``damaged``
            raise damaged(path, exc) from exc


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """All metadata records of a recording: name -> {key: value}. Raises RecordingError for
    a file that is not a complete MCAP."""
    check_complete(path)
    with Path(path).open("rb") as stream:
        try:
            reader = make_reader(stream)
            return {record.name: dict(record.metadata) for record in reader.iter_metadata()}
        except Exception as exc:  # whatever the reader raises: see ``damaged``
            raise damaged(path, exc) from exc


def damaged(path: str | Path, exc: BaseException) -> RecordingError:
    """The RecordingError for a file whose insides the reader could not make sense of.

    Besides the mcap library's McapError, reading a damaged file raises (found by fuzzing,
    tests/fuzz/test_recordings.py) zstd's and lz4's errors for a corrupt chunk, protobuf's
    DecodeError or a TypeError for a corrupt schema, struct.error, OverflowError, MemoryError
    or OSError for a length field past the file (or past memory), KeyError for an index that
    names no record, UnicodeDecodeError for a name that is not UTF-8: each means "damaged"."""
    detail = str(exc) if isinstance(exc, McapError) else f"{type(exc).__name__}: {exc}"
    return RecordingError(f"{path}: damaged MCAP file ({detail})")
