"""Rebuild a readable, indexed MCAP from a recording whose recorder was killed.

A killed recorder leaves the data section up to its last flush (``controller.recording``
flushes every ``FLUSH_PERIOD_S``), perhaps a record cut in the middle, and no summary or
footer, which the mcap library's default reader starts from. ``recover`` walks the records
from the start, keeps every one that is whole (header, schemas, channels, messages,
metadata, attachments), takes the complete messages out of a chunk that was cut (zstd
and lz4 decompress a prefix block by block), and writes them to a new file through the mcap
Writer, which adds the indexes and the summary. The source is only read.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import lz4.frame
import zstandard
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from controller.recording import MAGIC, PROFILE, RecordingError

#: Opcode (1 byte) and length (8 bytes) in front of every record.
RECORD_HEAD = struct.Struct("<BQ")
#: A Chunk record's fixed fields before its compression name: start and end time [ns],
#: uncompressed size and CRC.
CHUNK_HEAD = struct.Struct("<QQQI")
#: A Message record's fields before its data: channel id, sequence, log and publish time
#: [ns]. Messages are most of a file, so they are unpacked here rather than by the mcap
#: library's reader, which costs several times as much per record.
MESSAGE_HEAD = struct.Struct("<HIQQ")
#: Records worth keeping. The rest (indexes, statistics, summary offsets) the Writer rebuilds.
KEPT = frozenset(
    (
        Opcode.HEADER,
        Opcode.SCHEMA,
        Opcode.CHANNEL,
        Opcode.MESSAGE,
        Opcode.METADATA,
        Opcode.ATTACHMENT,
    )
)
#: What a damaged record raises while it is parsed (CRC and text errors are ValueErrors,
#: lz4's are RuntimeErrors).
DAMAGE = (McapError, zstandard.ZstdError, struct.error, ValueError, RuntimeError)


@dataclass
class Recovery:
    """What ``recover`` found. ``cut`` says where the source ended early ("" if it did
    not); byte offsets are from the start of the source."""

    source: Path
    out: Path
    size_bytes: int
    whole_bytes: int = 0  # the source's prefix made of whole records
    cut: str = ""
    complete: bool = False  # the data section ended properly (the file was not cut)
    counts: dict[str, int] = field(default_factory=dict)
    salvaged: int = 0  # complete messages taken out of a cut chunk
    metadata: list[str] = field(default_factory=list)
    attachments: int = 0
    unknown_channel: int = 0  # messages whose channel record did not survive
    first_log_ns: int | None = None
    last_log_ns: int | None = None

    @property
    def messages(self) -> int:
        return sum(self.counts.values())

    def as_dict(self) -> dict[str, object]:
        return {
            "source": str(self.source),
            "out": str(self.out),
            "messages": self.messages,
            "counts": dict(self.counts),
            "salvaged_from_cut_chunk": self.salvaged,
            "metadata": list(self.metadata),
            "attachments": self.attachments,
            "complete": self.complete,
            "cut": self.cut,
            "size_bytes": self.size_bytes,
            "whole_bytes": self.whole_bytes,
            "first_log_ns": self.first_log_ns,
            "last_log_ns": self.last_log_ns,
        }


def recover(source: str | Path, out: str | Path) -> Recovery:
    """Read what survived of ``source`` and write it to ``out`` as a complete MCAP. Raises
    RecordingError if ``source`` is not an MCAP file at all or nothing of it survived."""
    source, out = Path(source), Path(out)
    if source.resolve() == out.resolve():
        raise RecordingError(f"{out}: would overwrite the file being recovered")
    partial = out.with_name(out.name + ".partial")
    out.parent.mkdir(parents=True, exist_ok=True)
    with source.open("rb") as stream:
        size = stream.seek(0, io.SEEK_END)
        stream.seek(0)
        head = stream.read(len(MAGIC))
        if head != MAGIC[: len(head)]:
            raise RecordingError(
                f"{source} is not an MCAP file (it does not start with the MCAP magic bytes)"
            )
        if len(head) < len(MAGIC):
            raise RecordingError(f"{source} has {size} bytes: nothing of it survived")
        report = Recovery(source, out, size)
        try:
            with partial.open("wb") as sink:
                _Rebuilder(sink, report).run(stream)
            partial.replace(out)
        finally:
            partial.unlink(missing_ok=True)
    return report


class _Rebuilder:
    """Streams the kept records of a source into a Writer, mapping schema and channel ids
    (the Writer numbers them itself) and counting what it keeps."""

    def __init__(self, sink: IO[bytes], report: Recovery) -> None:
        self._sink = sink
        self._report = report
        self._writer: Writer | None = None
        self._schemas: dict[int, int] = {0: 0}  # source id -> written id (0: no schema)
        self._channels: dict[int, tuple[int, str]] = {}  # source id -> (written id, topic)

    def run(self, stream: IO[bytes]) -> None:
        report = self._report
        offset = len(MAGIC)
        for opcode, body, problem in _records(stream, offset, report.size_bytes):
            if problem:
                report.cut = problem
                if opcode == Opcode.CHUNK and body:
                    self._salvage_chunk(body)
                break
            if opcode == Opcode.DATA_END:
                report.complete = True
                offset += RECORD_HEAD.size + len(body)
                break
            try:
                self._take(opcode, body)
            except DAMAGE as exc:
                report.cut = f"a damaged {_name(opcode)} record at byte {offset} ({exc})"
                break
            offset += RECORD_HEAD.size + len(body)
        report.whole_bytes = offset
        self._writer_or_start().finish()

    def _writer_or_start(self, header: Header | None = None) -> Writer:
        if self._writer is None:
            self._writer = Writer(self._sink, compression=CompressionType.ZSTD)
            if header is None:
                self._writer.start(profile=PROFILE, library="tether record recover")
            else:
                library = f"{header.library}, recovered by tether record recover"
                self._writer.start(profile=header.profile, library=library)
        return self._writer

    def _take(self, opcode: int, body: bytes) -> None:
        if opcode == Opcode.CHUNK:
            for inner_opcode, inner in _chunk_records(body, whole=True):
                self._keep(_parse(inner_opcode, inner))
        elif opcode in KEPT:
            self._keep(_parse(opcode, body))

    def _salvage_chunk(self, body: bytes) -> None:
        """The complete records at the start of a cut chunk."""
        before = self._report.messages
        try:
            for inner_opcode, inner in _chunk_records(body, whole=False):
                self._keep(_parse(inner_opcode, inner))
        except DAMAGE:
            pass  # what came before the damage is kept
        self._report.salvaged = self._report.messages - before

    def _keep(self, record: McapRecord | None) -> None:
        report = self._report
        if isinstance(record, Header):
            self._writer_or_start(record)
            return
        writer = self._writer_or_start()
        if isinstance(record, Schema):
            self._schemas[record.id] = writer.register_schema(
                record.name, record.encoding, record.data
            )
        elif isinstance(record, Channel):
            if record.schema_id not in self._schemas:
                return  # its schema did not survive: its messages cannot be decoded
            written = writer.register_channel(
                record.topic,
                record.message_encoding,
                self._schemas[record.schema_id],
                dict(record.metadata),
            )
            self._channels[record.id] = (written, record.topic)
            report.counts.setdefault(record.topic, 0)
        elif isinstance(record, Message):
            if record.channel_id not in self._channels:
                report.unknown_channel += 1
                return
            channel, topic = self._channels[record.channel_id]
            writer.add_message(
                channel, record.log_time, record.data, record.publish_time, record.sequence
            )
            report.counts[topic] += 1
            if report.first_log_ns is None or record.log_time < report.first_log_ns:
                report.first_log_ns = record.log_time
            if report.last_log_ns is None or record.log_time > report.last_log_ns:
                report.last_log_ns = record.log_time
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))
            report.metadata.append(record.name)
        elif isinstance(record, Attachment):
            writer.add_attachment(
                record.create_time, record.log_time, record.name, record.media_type, record.data
            )
            report.attachments += 1


def _records(stream: IO[bytes], offset: int, size: int) -> Iterator[tuple[int, bytes, str]]:
    """(opcode, body, problem) of each record from ``offset``; a non-empty ``problem`` says
    the record is cut (``body`` is then what of it was written) and ends the walk."""
    stream.seek(offset)
    while offset < size:
        head = stream.read(RECORD_HEAD.size)
        if len(head) < RECORD_HEAD.size:
            yield 0, b"", f"inside a record's head at byte {offset} of {size}"
            return
        opcode, length = RECORD_HEAD.unpack(head)
        available = size - offset - RECORD_HEAD.size
        if length > available:
            name = _name(opcode)
            problem = f"a {name} record at byte {offset} of {size}, {available} of its {length}"
            yield opcode, stream.read(available), f"{problem} bytes written"
            return
        yield opcode, stream.read(length), ""
        offset += RECORD_HEAD.size + length
    yield 0, b"", f"between records at byte {size}, before the data section's end"


def _chunk_records(body: bytes, whole: bool) -> Iterator[tuple[int, bytes]]:
    """(opcode, body) of the records in a Chunk record's ``body``. A whole chunk is checked
    against its CRC; of a cut one (``whole=False``), the records its prefix holds entire."""
    _start, _end, uncompressed_size, crc = CHUNK_HEAD.unpack_from(body)
    at = CHUNK_HEAD.size
    (name_length,) = struct.unpack_from("<I", body, at)
    at += 4
    compression = body[at : at + name_length].decode()
    at += name_length
    (data_length,) = struct.unpack_from("<Q", body, at)
    at += 8
    data = body[at : at + data_length]
    if compression == "zstd":
        decompressor = zstandard.ZstdDecompressor()
        if whole:
            data = decompressor.decompress(data, max_output_size=uncompressed_size)
        else:  # a frame's prefix: whatever blocks it holds whole
            data = decompressor.decompressobj().decompress(data)
    elif compression == "lz4":  # tether writes zstd; other writers may not
        if whole:
            data = lz4.frame.decompress(data)
        else:
            data = lz4.frame.LZ4FrameDecompressor().decompress(data)
    elif compression:
        raise RecordingError(f"unsupported chunk compression {compression!r}")
    if whole and crc != 0 and zlib.crc32(data) != crc:
        raise RecordingError("chunk CRC mismatch")
    inner = io.BytesIO(data)
    while True:
        head = inner.read(RECORD_HEAD.size)
        if len(head) < RECORD_HEAD.size:
            return
        opcode, length = RECORD_HEAD.unpack(head)
        record = inner.read(length)
        if len(record) < length:
            return  # cut inside this record
        yield opcode, record


def _parse(opcode: int, body: bytes) -> McapRecord | None:
    """One record from its opcode and body: a message unpacked here (``MESSAGE_HEAD``), the
    others by the mcap library's own record readers."""
    if opcode not in KEPT:
        return None
    if opcode == Opcode.MESSAGE:
        channel_id, sequence, log_time, publish_time = MESSAGE_HEAD.unpack_from(body)
        return Message(
            channel_id=channel_id,
            log_time=log_time,
            data=body[MESSAGE_HEAD.size :],
            publish_time=publish_time,
            sequence=sequence,
        )
    raw = io.BytesIO(RECORD_HEAD.pack(opcode, len(body)) + body)
    return next(iter(StreamReader(raw, skip_magic=True).records))


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.title().replace("_", "")
    except ValueError:
        return f"unknown (opcode {opcode:#x})"
