"""``tether augment --demo demo.mcap --out policy.json``: contact augmentation on the robot.

Segments the demonstration at change points, hypothesises force directions for each segment
and tests them on the robot through the daemon (``learning.augmentation``), then writes the
hybrid automaton as a policy file (what ``tether learn`` writes; ``tether run`` runs it) and
the augmentation report beside it (``policy.report.json``). Without ``--connect`` a sim
daemon is started for the demonstration's scene; with it, the daemon there is used, and it
must run the scene the demonstration was recorded on.

Everything the command does that depends on the backend is in ``sim_world``: asking the
daemon's scene, and asking for a reset when augmentation needs one (``srv/world/reset``: the
sim resets its scene; on a real robot the daemon asks its operator).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from controller.client import TetherClient
    from learning.augmentation import Augmentation

from tether.commands.connection import add_tls_arguments


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "augment", help="learn a policy by testing force hypotheses on the robot"
    )
    parser.add_argument("--demo", type=Path, required=True, help="demonstration MCAP")
    parser.add_argument("--out", type=Path, required=True, help="policy JSON to write")
    parser.add_argument(
        "--connect", metavar="ENDPOINT", help="use the daemon at this zenoh endpoint"
    )
    add_tls_arguments(parser)
    parser.add_argument("--plot", type=Path, metavar="PNG", help="draw the paper's Fig. 5")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--seed", type=int, default=0, help="PFO seed of the tests")
    parser.add_argument(
        "--pace", choices=["realtime", "fast"], default="fast", help="pace of a started daemon"
    )
    parser.set_defaults(run=run)


#: A started daemon: no camera (augmentation does not look), state at 100 Hz (enough to
#: watch a test, and light on a small machine).
DAEMON_ARGS = ("--no-camera", "--state-decimation", "10")


def sim_world(client: TetherClient) -> tuple[str | None, Callable[[str], None]]:
    """Every call of the command that depends on the backend, in one place: the daemon's
    sim scene (None if it runs no simulator), and how a reset is asked for: the daemon's
    ``srv/world/reset``, which the sim answers by resetting its scene and a real rig by
    asking its operator (``tether operator done``)."""
    from sim.plugin.client import SimClient

    sim = SimClient(client)
    scene = sim.scene() if sim.available() else None

    def reset(reason: str) -> None:
        client.reset_world(reason)

    return scene, reset


def _same_scene(recorded: str, running: str) -> bool:
    return recorded == running or Path(recorded).stem == Path(running).stem


class _Bar:
    """Progress per hypothesis on stderr (tqdm)."""

    def __init__(self, total: int) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, unit="hyp", file=sys.stderr, dynamic_ncols=True)

    def __call__(self, progress: Any) -> None:
        h = progress.hypothesis
        where = f"S{progress.segment}/{progress.segments} {h.label}"
        if progress.phase == "done":
            self.bar.set_postfix_str(f"{where}: {h.outcome}", refresh=False)
            self.bar.update(1)
        else:
            doing = {"test": "testing", "return": "returning", "advance": "following the demo"}
            self.bar.set_description_str(f"{where} {doing.get(progress.phase, progress.phase)}")

    def close(self) -> None:
        self.bar.close()


def _load(args: argparse.Namespace) -> tuple[Any, Any]:
    """The demonstration and its augmentation plan, checked before any daemon is touched: a
    missing or cut-off file, and a demonstration without motion, are refused here."""
    from learning.augmentation import plan_augmentation
    from learning.demonstration import load_demonstration

    if not args.demo.is_file():
        raise ValueError(f"--demo: {args.demo} does not exist")
    demo = load_demonstration(args.demo)
    warning = demo.not_opened_warning(args.demo)
    if warning is not None:
        print(f"tether augment: {warning}", file=sys.stderr)
    return demo, plan_augmentation(demo)


def _augment_with(
    client: TetherClient, args: argparse.Namespace, demo: Any, plan: Any
) -> Augmentation:
    """Check the daemon's scene, then augment on it."""
    from learning.augmentation import AugmentationConfig, AugmentationError, augment

    recorded = demo.metadata.get("scene", "")
    running, reset = sim_world(client)
    if running is not None and recorded and not _same_scene(recorded, running):
        raise ValueError(
            f"{args.demo} was recorded on {recorded}, the daemon runs {running}: "
            f"load {recorded} there (or record the demonstration on {running})"
        )
    bar = _Bar(sum(len(s.hypotheses) for s in plan.segments))
    try:
        config = AugmentationConfig(seed=args.seed)
        return augment(client, demo, reset, config, bar, plan)
    except AugmentationError as exc:
        raise ValueError(str(exc)) from None
    finally:
        bar.close()


def run(args: argparse.Namespace) -> int:
    from learning.augmentation.plot import plot_augmentation
    from tether.commands.connection import daemon_client

    began = time.perf_counter()
    demo, plan = _load(args)
    scene = demo.metadata.get("scene", "")
    if args.connect is None and not scene:
        raise ValueError(f"{args.demo} names no sim scene: give --connect ENDPOINT")
    seed = demo.metadata.get("seed", "0")
    own = [*("--scene", scene, "--pace", args.pace, "--seed", seed), *DAEMON_ARGS]
    with daemon_client(args, own) as client:
        result = _augment_with(client, args, demo, plan)
    report = result.report
    args.out.parent.mkdir(parents=True, exist_ok=True)
    result.policy.save(args.out)
    report_path = args.out.with_suffix(".report.json")
    doc = {**report.to_json(), "command_wall_time_s": round(time.perf_counter() - began, 2)}
    report_path.write_text(json.dumps(doc, indent=2) + "\n")
    if args.plot is not None:
        plot_augmentation(result.plan, report, args.plot, f"{args.demo} augmented")
    if args.json:
        print(json.dumps(doc))
        return 0
    for line in report.lines():
        print(line)
    started = ", starting the daemon included" if args.connect is None else ""
    print(f"wall time {doc['command_wall_time_s']:.1f} s in all{started}")
    print(f"wrote {args.out} and {report_path}")
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0
