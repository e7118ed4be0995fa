"""``tether demo``: the main job, the augmentation paper's pipeline in sim
(``tether.demos.augmentation_pipeline``); ``tether demo ral``: the RA-L paper's; and
``tether demo rig``: a tour of the rig through the daemon.

``tether demo ral``: the controller daemon records a forceful kinesthetic demonstration on
latch_lock_1 (the simulated person guiding the arm in teach mode), the RA-L pipeline learns
a hybrid automaton of ECEs from it, and the policy runs through the daemon on latch locks
1–5 (randomised placement and friction, a few trials each). It prints the table beside the
paper's. With ``--teacher expert`` the demonstration has little force across the motion (an
ordinary one), and the augmentation paper's method finds the force directions by testing
hypotheses on the robot before the trials.

``tether demo rig`` starts ``tether controller`` (sim rig, empty scene) in a subprocess and,
as a client over zenoh: tares the wrist F/T sensor, drives a 10 cm square with four
``move_to_pose`` skills while it opens and closes the hand, grabs wrist-camera frames, and
prints a summary (tracking error, corner errors, gripper widths, F/T reading in free space,
camera frames, state latency). Then it stops the daemon with SIGINT, which holds the robot
and shuts down cleanly.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from tether.commands import demo_record

#: Corner offsets (x, y) [m] of the square, from the start, in order.
SQUARE_SIDE_M = 0.10
CORNERS = ((SQUARE_SIDE_M, 0.0), (SQUARE_SIDE_M, -SQUARE_SIDE_M), (0.0, -SQUARE_SIDE_M), (0.0, 0.0))


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser(
        "demo",
        help="the main job: demonstrate a grasp and an opening, augment both, then grasp and "
        "open latch locks 1-3",
    )
    parser.add_argument("--images", type=int, default=1000, help="augmented images (2500)")
    parser.add_argument("--epochs", type=int, default=10, help="detector training epochs")
    parser.add_argument("--trials", type=int, default=2, help="full-task trials per lock (10)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the demonstrations and trials")
    parser.add_argument("--out-dir", type=Path, default=Path("out/demo"), help="everything made")
    parser.set_defaults(run=run_augmentation_demo)
    subcommands = demo_record.add_subcommands(parser)  # tether demo record | show
    ral = subcommands.add_parser(
        "ral", help="the RA-L pipeline: record a demo, learn from it, open locks 1-5 with it"
    )
    ral.add_argument("--trials", type=int, default=2, help="trials per lock")
    ral.add_argument("--jobs", type=int, default=2, help="worker processes for the trials")
    ral.add_argument("--seed", type=int, default=0, help="seeds the demonstration and trials")
    ral.add_argument("--out-dir", type=Path, default=Path("out/demo-ral"), help="demo, policy")
    ral.add_argument(
        "--teacher",
        choices=["forceful", "expert"],
        default="forceful",
        help="forceful: the RA-L pipeline alone; expert (little force across the motion): "
        "the demonstration is augmented on the robot first",
    )
    ral.add_argument("--json", action="store_true", help="print the table as JSON")
    ral.set_defaults(run=run_learning_demo)
    rig = subcommands.add_parser("rig", help="a tour of the sim rig through the daemon")
    rig.add_argument("--pace", choices=["realtime", "fast"], default="realtime")
    rig.add_argument("--seed", type=int, default=0)
    rig.add_argument("--json", action="store_true", help="print the summary as JSON")
    rig.set_defaults(run=run)


def run_augmentation_demo(args: argparse.Namespace) -> int:
    """The augmentation paper's pipeline (``tether.demos.augmentation_pipeline``)."""
    from tether.cli import main
    from tether.demos.augmentation_pipeline import PipelineConfig, run_pipeline

    for name, value, most in (("images", args.images, 100_000), ("epochs", args.epochs, 100)):
        if not 2 <= value <= most:
            raise ValueError(f"--{name}: {value} outside [2, {most}]")
    if not 1 <= args.trials <= 100:
        raise ValueError(f"--trials: {args.trials} outside [1, 100]")
    config = PipelineConfig(args.out_dir, args.seed, args.images, args.epochs, args.trials)
    return run_pipeline(config, main, lambda line: print(line, flush=True))


def run_learning_demo(args: argparse.Namespace) -> int:
    """Record, learn, run on locks 1–5, print the table."""
    from experiments import paper
    from experiments.ral import LOCKS, Cell, ExperimentConfig, run_cells
    from learning.demonstration import load_demonstration
    from learning.plots import plot_learned_demo
    from learning.ral import learn_policy
    from tether.demos.record import record_demo

    if not 1 <= args.trials <= 100 or not 1 <= args.jobs <= 16:
        raise ValueError("--trials must be in [1, 100] and --jobs in [1, 16]")
    began = time.perf_counter()
    out: Path = args.out_dir
    demo_path = out / f"demo-latch_lock_1-{args.teacher}.mcap"
    article = "an" if args.teacher == "expert" else "a"
    print(f"1. the daemon records {article} {args.teacher} demonstration on latch_lock_1")
    summary = record_demo("latch_lock_1", args.teacher, demo_path, seed=args.seed)
    print(
        f"   {summary.duration_s:.1f} s of demonstration, opened: {summary.opened} -> {demo_path}"
    )
    demo = load_demonstration(demo_path)
    augmented: dict[str, str] = {}
    if args.teacher == "expert":
        # An expert's force is almost all along the motion: the force directions are found
        # by testing hypotheses on the robot (learning/augmentation, docs/architecture.md).
        from experiments.aug import ExpertDemo, augmented_policy
        from learning.policy import load_policy

        for stale in out.glob(f"{demo_path.stem}.augmented*.json"):
            stale.unlink()  # made from the demonstration this run recorded anew
        policy_path, _ = augmented_policy(
            ExpertDemo(demo_path, args.seed, {}), out, args.seed, "demo"
        )
        policy = load_policy(policy_path)
        augmented["default"] = str(policy_path)
        print(f"2. augmented on the robot into {len(policy.eces)} ECEs -> {policy_path}")
    else:
        source = {"demo": str(demo_path)}
        policy = learn_policy(demo.times_s, demo.positions, demo.forces_base, source)
        policy_path = out / "policy.json"
        policy.save(policy_path)
        print(f"2. learned {len(policy.eces)} ECEs -> {policy_path}")
    for i, ece in enumerate(policy.eces, 1):
        m = ", ".join(f"{v:+.2f}" for v in ece.motion)
        f = ", ".join(f"{v:+.2f}" for v in ece.force)
        ends = (
            f"ends after {ece.travel_m * 1e3:.0f} mm"
            if ece.end == "travel"
            else f"ends by {ece.end} contact"
        )
        print(f"   ECE {i}: m = [{m}]  f = [{f}]  {ends}")
    figure = plot_learned_demo(demo, policy.eces, out / "segmented-demo.png", str(demo_path))
    print(f"   segments with their m and f arrows (RA-L Fig. 3) -> {figure}")
    print(f"3. the daemon runs it on latch locks 1-5, {args.trials} trials each")
    config = ExperimentConfig(args.trials, args.jobs, args.seed, out)
    method: dict[str, object] = {"method": "augmented"} if augmented else {}
    cells: list[Cell] = [("ours", lock, "demo lock 1", method) for lock in LOCKS]
    result = run_cells(
        "demo",
        config,
        {"default": str(demo_path)},
        cells,
        lambda m, i, c: paper.RAL_TRANSFER.get((m, i, c), (None, None)),
        augmented=augmented or None,
    )
    result.wall_s = time.perf_counter() - began
    result.save(out)
    if args.json:
        print(json.dumps(result.to_json()))
    else:
        print(result.table())
    return 0


def _gripper_cycle(client: Any, out: dict[str, Any]) -> None:
    """Open, then close the hand (runs beside the square; each call blocks until done)."""
    out["open_ok"] = client.gripper_move(0.08, 0.1)
    out["open_mm"] = round(client.state().gripper_width_m * 1e3, 1)
    out["close_ok"] = client.gripper_move(0.02, 0.1)
    out["closed_mm"] = round(client.state().gripper_width_m * 1e3, 1)


def _camera_streams(client: Any) -> tuple[Any, Any]:
    """Raw colour and depth frame streams (close them when done)."""
    from controller.streams import Stream

    keys = client.keys
    color = Stream(client.session, keys.camera("wrist", "color"), lambda b, n: b, 2)
    depth = Stream(client.session, keys.camera("wrist", "depth"), lambda b, n: b, 2)
    return color, depth


def run(args: argparse.Namespace) -> int:
    from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

    from controller.client import TetherClient
    from tether.daemon_process import DaemonProcess

    began = time.perf_counter()
    daemon = DaemonProcess(
        ["--backend", "sim", "--scene", "empty", "--pace", args.pace, "--seed", str(args.seed)]
    ).start()
    try:
        with TetherClient(transport=daemon.transport, name="demo") as client:
            states = client.subscribe_state(capacity=20_000)
            color, depth = _camera_streams(client)
            client.state(timeout_s=5.0)
            client.bias_ft(50)
            start = client.state().position_m.copy()
            gripper: dict[str, Any] = {}
            hand = threading.Thread(target=_gripper_cycle, args=(client, gripper), name="hand")
            hand.start()
            states.drain()
            results = []
            for dx, dy in CORNERS:
                target = start + np.array([dx, dy, 0.0])
                results.append(
                    client.run_skill(
                        {
                            "type": "move_to_pose",
                            "params": {"position_m": target.tolist(), "max_speed_m_per_s": 0.1},
                        },
                        timeout_s=30.0,
                    )
                )
            hand.join()
            motion = states.drain()
            still = [client.state() for _ in range(20)]
            color_frames = color.received
            last_depth = RawImage.FromString(depth.latest(timeout_s=10.0))
            last_color = RawImage.FromString(color.latest(timeout_s=10.0))
            color.close()
            depth.close()
            states.close()
    finally:
        exit_code = daemon.stop()
    tracking_sq = sum(
        r.result["tracking_error_m"]["rms"] ** 2 * r.result["elapsed_s"] for r in results
    )
    duration = sum(r.result["elapsed_s"] for r in results)
    depth_m = np.frombuffer(last_depth.data, dtype=np.uint16).astype(float) * 1e-3
    latency_us = np.array([(s.received_ns - s.stamp_ns) * 1e-3 for s in motion])
    summary = {
        "scene": "empty",
        "pace": args.pace,
        "motion": "10 cm square: four move_to_pose skills, through the daemon",
        "states_received": len(motion),
        "tracking_error_mm": {
            "rms": round(float(np.sqrt(tracking_sq / duration)) * 1e3, 2),
            "max": round(max(r.result["tracking_error_m"]["max"] for r in results) * 1e3, 2),
        },
        "corner_error_mm": [round(r.result["final_position_error_m"] * 1e3, 2) for r in results],
        "gripper": gripper,
        "force_torque_free_space_n": [
            round(float(v), 3) for v in np.mean([s.force_base for s in still], axis=0)
        ],
        "camera": {
            "frames": color_frames,
            "size": [last_color.width, last_color.height],
            "median_depth_m": round(float(np.median(depth_m[depth_m > 0])), 3),
        },
        "state_latency_us": {
            "p50": round(float(np.percentile(latency_us, 50)), 1),
            "p99": round(float(np.percentile(latency_us, 99)), 1),
        },
        "daemon": {"start_s": round(daemon.start_s, 2), "exit_code": exit_code},
        "wall_s": round(time.perf_counter() - began, 2),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        for key, value in summary.items():
            print(f"{key:>26}: {value}")
    return 0
