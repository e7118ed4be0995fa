"""``tether teach --out demo.mcap``: record a kinesthetic demonstration through the daemon.

On a robot a person teaches (``tether.demos.teach`` walks them through it, step by step). In
sim ``--teacher expert|forceful`` lets the simulated person do the pushing instead
(``tether.demos.record``; ``tether demo record`` is the same). Either way the demonstration is
what ``tether learn`` and ``tether augment`` start from, and ``--out`` is written on this
host, whether the daemon runs here or on the robot PC.
"""

from __future__ import annotations

import argparse
import select
import sys
from pathlib import Path

from tether.commands.connection import add_tls_arguments

HELP = """\
On a real Panda: start the daemon on the robot PC (docs/real_robot.md), with the user stop
at hand, then run `tether teach --connect tcp/ROBOT-PC:7447 --out demo.mcap` and follow the
steps it prints. In sim: `tether teach --teacher expert --scene latch_lock_1 --out demo.mcap`.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "teach",
        help="record a kinesthetic demonstration (a person, or the sim's teacher)",
        description=(__doc__ or "").split("\n\n")[1],
        epilog=HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, required=True, help="MCAP file to write here")
    parser.add_argument("--connect", metavar="ENDPOINT", help="the daemon's zenoh endpoint")
    add_tls_arguments(parser)
    parser.add_argument(
        "--max-duration", type=float, default=120.0, help="stop recording after this long [s]"
    )
    parser.add_argument(
        "--mechanism", default="", help="what is being opened (recorded in the metadata)"
    )
    parser.add_argument("--no-grasp", action="store_true", help="the hand already holds the handle")
    sim = parser.add_argument_group("sim: the simulated person teaches")
    sim.add_argument("--teacher", choices=["expert", "forceful"], help="the teacher's style")
    sim.add_argument("--scene", help="scene name or mechanism spec file (with --teacher)")
    sim.add_argument("--seed", type=int, help="reproduce exactly (default: a fresh one)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.set_defaults(run=run)


def ask(prompt: str, timeout_s: float | None) -> str | None:
    """A line from the terminal, or None after ``timeout_s``."""
    print(prompt, end="", flush=True)
    ready, _, _ = select.select([sys.stdin], [], [], timeout_s)
    if not ready:
        print()
        return None
    line = sys.stdin.readline()
    if not line:  # end of input: nobody will answer
        raise ValueError("stdin closed: tether teach needs a person at the terminal")
    return line.rstrip("\n")


def run(args: argparse.Namespace) -> int:
    import json

    if not 0 < args.max_duration <= 600:
        raise ValueError(f"--max-duration: {args.max_duration} outside (0, 600] s")
    if args.out.suffix != ".mcap":
        raise ValueError(f"--out: {args.out} must end in .mcap")
    if args.teacher is not None:
        return _simulated(args)
    if args.scene is not None or args.seed is not None:
        raise ValueError("--scene and --seed go with --teacher (the sim's simulated person)")
    from controller.client import TetherClient
    from tether.commands.connection import client_transport
    from tether.demos.teach import teach

    transport = client_transport(args)
    with TetherClient(transport=transport, name="tether-teach") as client:
        summary = teach(
            client,
            args.out.resolve(),
            ask,
            print,
            args.max_duration,
            args.mechanism,
            grasp=not args.no_grasp,
        )
    result = {
        "out": str(summary.path),
        "opened": summary.opened,
        "duration_s": round(summary.duration_s, 3),
        "messages": summary.messages,
        "dropped": summary.dropped,
    }
    print(json.dumps(result) if args.json else f"wrote {summary.path} ({summary.messages} msgs)")
    if not summary.opened:
        print("the mechanism did not open: teach again before learning from it", file=sys.stderr)
    return 0 if summary.opened else 1


def _simulated(args: argparse.Namespace) -> int:
    from tether.commands.demo_record import run_record

    if args.scene is None:
        raise ValueError("--scene: required with --teacher")
    if args.connect is not None:
        raise ValueError("--connect: the simulated teacher runs in a sim daemon of its own")
    return run_record(argparse.Namespace(**vars(args), grasp=False))  # teaching is the opening
