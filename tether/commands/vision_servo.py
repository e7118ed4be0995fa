"""``tether vision servo --demo grasp.mcap --model model.pt``: the grasp servo
(``vision.servo``) as a process of its own, a client of the daemon like any other.

It servos the hand to the pre-grasp pose of the grasp the detector sees, then (unless
``--no-grasp``) goes straight in and closes the fingers. Without ``--connect`` it starts a
sim daemon of its own for the demonstration's scene at real-time pace (the twists' deadlines
are on the daemon's clock, which a fast-paced sim runs ahead of this process's) and puts
the hand at a free start first (``--start-seed`` draws it; other than the demonstration's,
so the servo starts from where it never was). With ``--connect`` it works on whatever
daemon runs there, from wherever the hand is. It prints what the servo did (statuses per
frame, frame-to-twist latency) and whether the fingers closed on something.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controller.client import TetherClient
from tether.commands.connection import add_tls_arguments, daemon_client
from vision.camera_feed import CameraFeed
from vision.grasp_demo import GraspDemonstration, load_grasp_demonstration

if TYPE_CHECKING:  # torch, for the detector, is the vision extra's: imported when run
    from vision.servo import ModelDetector

#: The servo's own sim daemon: real-time pace, the camera at 15 Hz.
DAEMON_ARGS = ("--camera-hz", "15")


def add_servo_command(commands: argparse._SubParsersAction) -> None:
    servo = commands.add_parser(
        "servo", help="servo the hand to the grasp the detector sees, then grasp"
    )
    servo.add_argument("--demo", type=Path, required=True, help="the grasp demonstration")
    servo.add_argument("--model", type=Path, required=True, help="a trained detector")
    servo.add_argument("--scene", help="the sim scene (default: the demonstration's)")
    servo.add_argument("--seed", type=int, help="the sim's seed (default: the demonstration's)")
    servo.add_argument("--start-seed", type=int, default=1000, help="seed of the free start (1000)")
    servo.add_argument("--timeout-s", type=float, default=30.0, help="the servo's limit (30)")
    servo.add_argument("--no-grasp", action="store_true", help="stop at the pre-grasp pose")
    servo.add_argument("--threads", type=int, default=1, help="torch CPU threads (1)")
    servo.add_argument("--connect", metavar="ENDPOINT", help="the daemon's zenoh endpoint")
    servo.add_argument("--json", action="store_true", help="print one JSON object")
    add_tls_arguments(servo)
    servo.set_defaults(run=run_servo)


def run_servo(args: argparse.Namespace) -> int:
    import torch

    from vision.servo import ModelDetector
    from vision.training import load_model

    if args.threads < 1:
        raise ValueError(f"--threads: {args.threads} is not a positive number")
    if not 0.0 < args.timeout_s <= 600.0:
        raise ValueError(f"--timeout-s: {args.timeout_s} outside (0, 600]")
    torch.set_num_threads(args.threads)
    demo = load_grasp_demonstration(args.demo)
    model, _ = load_model(args.model)
    scene = args.scene or demo.metadata.get("scene")
    if not args.connect and not scene:
        raise ValueError(f"--scene: {args.demo} names no scene; give one")
    seed = str(args.seed) if args.seed is not None else demo.metadata.get("seed", "0")
    own = (*DAEMON_ARGS, "--scene", str(scene), "--seed", seed)
    with daemon_client(args, own) as client:
        result = _servo(client, demo, ModelDetector(model), args, own_daemon=not args.connect)
    print(json.dumps(result) if args.json else _lines(result))
    return 0 if result["servo"]["status"] == "reached" else 1


def _servo(
    client: TetherClient,
    demo: GraspDemonstration,
    detector: ModelDetector,
    args: argparse.Namespace,
    own_daemon: bool,
) -> dict[str, Any]:
    from vision.servo import close_on_grasp, servo_to_pregrasp

    with client.control(), CameraFeed(client.session, client.keys) as feed:
        if own_daemon:
            client.extension("sim").reset(seed=args.start_seed, start="free")
        client.set_mode("hold")
        client.gripper_move(0.08)
        servo = servo_to_pregrasp(client, feed, detector, demo, timeout_s=args.timeout_s)
        result: dict[str, Any] = {"servo": servo.to_json()}
        if servo.status == "reached" and servo.goal is not None and not args.no_grasp:
            result["grasp"] = close_on_grasp(client, np.array(servo.goal), demo).to_json()
    return result


def _lines(result: dict[str, Any]) -> str:
    servo = result["servo"]
    latency = servo["frame_to_twist_ms"]
    lines = [
        f"servo: {servo['status']} after {servo['seconds']} s, {servo['frames']} frames "
        f"{servo['statuses']}; frame to twist p50 {latency['p50']} ms, p99 {latency['p99']} ms"
    ]
    if "grasp" in result:
        grasp = result["grasp"]
        state = "closed on the knob" if grasp["closed"] else f"not closed ({grasp['reason']})"
        lines.append(f"grasp: {state}, width {grasp['width_m'] * 1000:.1f} mm")
    return "\n".join(lines)
