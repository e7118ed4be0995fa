"""``tether vision watch [--connect ENDPOINT] [--camera wrist] [--seconds S] [--json]``: the
wrist camera as a vision process sees it.

It subscribes to the daemon's camera topics like any client (``vision.camera_feed``) and
says, one line each, when frames stop coming (``camera silent``) and when they come back,
with the frame rate every ``--every`` seconds. ``--seconds`` ends it with a summary (JSON
with ``--json``). It commands nothing, so watching never moves the arm.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from typing import Any

from controller.client import TetherClient
from tether.commands.connection import add_tls_arguments, client_transport
from tether.commands.vision_collect import add_collect_command
from tether.commands.vision_model import add_model_commands
from tether.commands.vision_servo import add_servo_command
from vision.camera_feed import DEFAULT_SILENCE_S, CameraFeed, CameraSilentError, FrameError


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "vision", help="vision processes (watch the camera, collect, train, evaluate, servo)"
    )
    commands = parser.add_subparsers(
        dest="vision_command", required=True, metavar="{watch,collect,train,eval,servo}"
    )
    watch = commands.add_parser("watch", help="report the camera's frames and silences")
    watch.add_argument("--connect", metavar="ENDPOINT", help="the daemon's zenoh endpoint")
    watch.add_argument("--robot", default="panda")
    watch.add_argument("--camera", default="wrist")
    watch.add_argument(
        "--silence-s",
        type=float,
        default=DEFAULT_SILENCE_S,
        help=f"no frame for this long is silence [s] (default {DEFAULT_SILENCE_S:g})",
    )
    watch.add_argument("--seconds", type=float, help="stop after this long (default: Ctrl-C)")
    watch.add_argument("--every", type=float, default=5.0, help="rate line period [s]")
    watch.add_argument("--json", action="store_true", help="print only the summary, as JSON")
    add_tls_arguments(watch)
    watch.set_defaults(run=run_watch)
    add_collect_command(commands)
    add_model_commands(commands)
    add_servo_command(commands)


@dataclass
class WatchSummary:
    frames: int = 0
    rejected: int = 0
    last_error: str = ""
    silences: list[dict[str, float]] = field(default_factory=list)
    seconds: float = 0.0

    def to_json(self) -> dict[str, Any]:
        rate = self.frames / self.seconds if self.seconds > 0 else 0.0
        return {**self.__dict__, "rate_hz": round(rate, 2), "seconds": round(self.seconds, 2)}


def watch(
    feed: CameraFeed, seconds: float | None, every_s: float, say: Any = print
) -> WatchSummary:
    """Follow ``feed`` for ``seconds`` (None: until interrupted), telling ``say`` of each
    silence as it begins and ends and of the rate every ``every_s``."""
    summary = WatchSummary()
    began = time.monotonic()
    silent_since: float | None = None
    window_frames, window_start = 0, began
    while seconds is None or time.monotonic() - began < seconds:
        try:
            feed.frame(timeout_s=min(0.2, feed.silence_s))
            summary.frames += 1
            window_frames += 1
        except CameraSilentError:
            pass
        except FrameError as exc:
            summary.rejected += 1
            summary.last_error = str(exc)
            say(f"frame rejected: {exc}")
        status = feed.status()
        now = time.monotonic()
        if status.silent and silent_since is None:
            silent_since = now - status.silent_for_s
            say(f"camera silent: no frame for {status.silent_for_s:.1f} s")
        elif not status.silent and silent_since is not None:
            lasted = now - silent_since
            summary.silences.append(
                {"start_s": round(silent_since - began, 2), "duration_s": round(lasted, 2)}
            )
            say(f"camera resumed after {lasted:.1f} s")
            silent_since = None
        if now - window_start >= every_s:
            say(f"{window_frames / (now - window_start):.1f} frames/s")
            window_frames, window_start = 0, now
    if silent_since is not None:
        summary.silences.append(
            {"start_s": round(silent_since - began, 2), "duration_s": -1.0}  # still silent
        )
    summary.seconds = time.monotonic() - began
    return summary


def run_watch(args: argparse.Namespace) -> int:
    with (
        TetherClient(robot=args.robot, transport=client_transport(args)) as client,
        CameraFeed(client.session, client.keys, args.camera, args.silence_s) as feed,
    ):
        say = (lambda line: None) if args.json else (lambda line: print(line, flush=True))
        try:
            summary = watch(feed, args.seconds, args.every, say)
        except KeyboardInterrupt:
            return 130
    if args.json:
        print(json.dumps(summary.to_json()))
    else:
        print(
            f"{summary.frames} frames in {summary.seconds:.1f} s, "
            f"{len(summary.silences)} silences, {summary.rejected} rejected"
        )
    return 0
