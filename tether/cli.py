"""``tether <command>``: one thin entry point; each command lives in tether/commands/."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from tether import __version__
from tether.commands import COMMANDS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tether",
        description="One-shot learning from demonstration on environmental constraints.",
    )
    parser.add_argument("--version", action="version", version=f"tether {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering on the CPU
    args = build_parser().parse_args(argv)
    _init_zenoh_log()
    try:
        return int(args.run(args) or 0)
    except KeyboardInterrupt:
        return 130
    except (ValueError, OSError) as exc:
        print(f"tether {args.command}: error: {exc}", file=sys.stderr)
        return 2


def _init_zenoh_log() -> None:
    """zenoh's own log, from ``RUST_LOG`` (default: errors only)."""
    try:
        import zenoh
    except ImportError:  # a command that never needs it may run without
        return
    zenoh.init_log_from_env_or("error")


if __name__ == "__main__":
    sys.exit(main())
