"""``tether demo record`` and ``tether demo show``: record a simulated kinesthetic
demonstration into MCAP, and plot one."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_subcommands(demo: argparse.ArgumentParser) -> argparse._SubParsersAction:
    """Give ``tether demo`` its ``record`` and ``show`` subcommands (without one, ``tether
    demo`` still runs the main job)."""
    sub = demo.add_subparsers(dest="demo_command", metavar="{record,show,ral,rig}")
    record = sub.add_parser("record", help="record a demonstration by the scripted teacher")
    record.add_argument("--scene", required=True, help="scene name or mechanism spec file")
    record.add_argument("--teacher", choices=["expert", "forceful"], default="expert")
    record.add_argument(
        "--grasp",
        action="store_true",
        help="demonstrate the approach and the grasp from a free start, not the opening",
    )
    record.add_argument("--out", type=Path, required=True, help="MCAP file to write")
    record.add_argument("--seed", type=int, help="reproduce exactly (default: a fresh one)")
    record.add_argument(
        "--max-duration", type=float, default=90.0, help="give up after this much sim time [s]"
    )
    record.add_argument("--json", action="store_true", help="print the summary as JSON")
    record.set_defaults(run=run_record)
    show = sub.add_parser("show", help="plot a demonstration's position and force to a PNG")
    show.add_argument("demo", type=Path, help="a demonstration MCAP")
    show.add_argument("--out", type=Path, help="PNG to write (default: beside the MCAP)")
    show.set_defaults(run=run_show)
    return sub


def run_record(args: argparse.Namespace) -> int:
    from tether.demos.record import record_demo

    if not 0 < args.max_duration <= 600:
        raise ValueError(f"--max-duration: {args.max_duration} outside (0, 600] s")

    def report(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    task = "grasp" if args.grasp else "open"
    summary = record_demo(
        args.scene, args.teacher, args.out, args.seed, args.max_duration, progress=report, task=task
    )
    result = {
        "out": str(summary.path),
        "scene": summary.scene,
        "teacher": summary.teacher,
        "task": task,
        "seed": summary.seed,
        "grasped" if args.grasp else "opened": summary.opened,
        "duration_s": round(summary.duration_s, 3),
        "messages": summary.counts,
        "wall_s": round(summary.wall_s, 2),
    }
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>12}: {value}")
    return 0 if summary.opened else 1


def run_show(args: argparse.Namespace) -> int:
    from tether.demos.plot import plot_demonstration

    out = args.out or args.demo.with_suffix(".png")
    print(f"wrote {plot_demonstration(args.demo, out)}")
    return 0
