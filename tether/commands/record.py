"""``tether record``: write daemon topics to an MCAP file, with their schemas.

By default this process subscribes and writes the file itself (so it works from any host
that reaches the daemon); samples whose encoding is not their topic's type are left out.
``--on-daemon`` asks the daemon to record instead (``srv/record/start``, a file named after
``--out`` in its recordings folder), which is exact even when the network drops messages, and
fetches the finished file to ``--out``.

``tether record recover FILE [--out FIXED.mcap]`` rebuilds a readable, indexed MCAP from a
recording whose recorder was killed (``controller.recovery``) and says what it recovered and
where the file was cut.
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from datetime import UTC, datetime
from pathlib import Path
from types import FrameType

import zenoh

from controller.daemon.recorder import QueuedRecorder
from tether.commands.controller import add_transport_arguments


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("record", help="record daemon topics to MCAP (or recover a file)")
    parser.add_argument("--out", type=Path, help="MCAP file to write (required)")
    parser.add_argument(
        "--topics",
        nargs="+",
        metavar="TOPIC",
        help="topics relative to tether/<robot>/ (default: all but camera images)",
    )
    parser.add_argument("--seconds", type=float, help="stop after this long (default: Ctrl-C)")
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--on-daemon", action="store_true", help="let the daemon write the file")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing file")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_transport_arguments(parser)
    parser.set_defaults(run=run)
    subcommands = parser.add_subparsers(dest="record_command", metavar="{recover}")
    recover = subcommands.add_parser(
        "recover", help="rebuild a readable MCAP from a recording whose recorder was killed"
    )
    recover.add_argument("file", type=Path, help="the cut-off MCAP file (only read)")
    recover.add_argument(
        "--out", type=Path, help="MCAP file to write (default: FILE.recovered.mcap beside it)"
    )
    recover.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    recover.add_argument("--json", action="store_true", help="print the report as JSON")
    recover.set_defaults(run=run_recover)


def _wait(seconds: float | None) -> None:
    """Until ``seconds`` pass or SIGINT/SIGTERM arrives."""
    stop = threading.Event()

    def handler(signum: int, frame: FrameType | None) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        stop.wait(seconds)
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _offer_to(
    recorder: QueuedRecorder, key: str, encoding: zenoh.Encoding
) -> Callable[[zenoh.Sample], None]:
    """A zenoh callback that queues each sample of ``key`` with ``encoding`` for the file."""

    def offer(sample: zenoh.Sample) -> None:
        if sample.encoding == encoding:
            recorder.offer(key, sample.payload.to_bytes(), time.time_ns())

    return offer


def run(args: argparse.Namespace) -> int:
    from controller.client import TetherClient
    from controller.protocol.codec import message_dict
    from controller.protocol.topics import resolve_topics
    from controller.protocol.wire import encoding_of
    from controller.transport import TransportConfig
    from tether.commands.connection import tls_settings

    if args.out is None:
        raise ValueError("--out: required (the MCAP file to write)")
    if args.seconds is not None and not 0 < args.seconds <= 7 * 24 * 3600:
        raise ValueError(f"--seconds: {args.seconds} outside (0, 604800]")
    out = args.out.resolve()
    if out.suffix != ".mcap":
        raise ValueError(f"--out: {out} must end in .mcap")
    if out.exists() and not args.overwrite:
        raise ValueError(f"--out: {out} exists; pass --overwrite to replace it")
    transport = replace(
        TransportConfig.from_args(
            args.zenoh_config, args.listen, args.connect, args.multicast_scouting
        ),
        tls=tls_settings(args),
    )
    with TetherClient(args.robot, transport, name=None) as client:
        channels = resolve_topics(client.keys, args.topics)
        if args.on_daemon:
            name = client.start_recording(
                out.name,
                [k.removeprefix(client.keys.prefix + "/") for k in channels],
                None,
                args.overwrite,
            )
            print(f"recording on the daemon to {name}", flush=True)
            _wait(args.seconds)
            summary = message_dict(client.stop_recording(name))
            client.fetch_recording(name, out)
            summary["path"] = str(out)
        else:
            metadata = {"tether.recording": {"robot": args.robot, "recorder": "tether record"}}
            recorder = QueuedRecorder(out, channels, metadata)
            subscribers = [
                client.session.declare_subscriber(key, _offer_to(recorder, key, encoding_of(cls)))
                for key, cls in channels.items()
            ]
            print(f"recording {len(channels)} topics to {out}", flush=True)
            try:
                _wait(args.seconds)
            finally:
                for subscriber in subscribers:
                    subscriber.undeclare()
                summary = recorder.close().as_dict()
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"wrote {summary['path']}: {summary['messages']} messages, {summary['dropped']} dropped"
        )
        for topic, count in sorted(summary["counts"].items()):
            print(f"  {topic}: {count}")
    return 0


def _log_time(ns: int) -> str:
    """A log time: as a UTC date if it looks like wall time (the daemon logs wall time)."""
    if ns > 10**18:  # after 2001
        return datetime.fromtimestamp(ns / 1e9, UTC).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"
    return f"log time {ns} ns"


def run_recover(args: argparse.Namespace) -> int:
    from controller.recovery import recover

    source: Path = args.file
    if not source.is_file():
        raise ValueError(f"{source} does not exist")
    out: Path = args.out or source.with_name(f"{source.stem}.recovered.mcap")
    if out.suffix != ".mcap":
        raise ValueError(f"--out: {out} must end in .mcap")
    if out.exists() and not args.overwrite:
        raise ValueError(f"--out: {out} exists; pass --overwrite to replace it")
    report = recover(source, out)
    if args.json:
        print(json.dumps(report.as_dict()))
        return 0 if report.messages else 1
    if report.cut:
        print(f"{source}: cut off: {report.cut}")
    else:
        print(f"{source}: its data section is whole (nothing of it was cut); rewritten")
    salvaged = f" ({report.salvaged} from the cut chunk)" if report.salvaged else ""
    records = len(report.metadata)
    names = f" ({', '.join(report.metadata)})" if report.metadata else ""
    print(
        f"recovered {report.messages} messages{salvaged} and {records} metadata "
        f"record{'' if records == 1 else 's'}{names} -> {out}"
    )
    for topic, count in sorted(report.counts.items()):
        print(f"  {topic}: {count}")
    if report.first_log_ns is not None and report.last_log_ns is not None:
        span_s = (report.last_log_ns - report.first_log_ns) / 1e9
        print(f"messages span {span_s:.3f} s; the last at {_log_time(report.last_log_ns)}")
    if report.unknown_channel:
        print(f"dropped {report.unknown_channel} messages whose channel record was lost")
    return 0 if report.messages else 1
