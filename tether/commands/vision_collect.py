"""``tether vision collect --demo demo.mcap --images 2500 --out DIR``: visual augmentation
(``vision.collect``) through the daemon, into a dataset folder (``vision.dataset``), with its
figures: a grid of labelled images and the cone of camera poses.

Without ``--connect`` it starts a sim daemon of its own for the demonstration's scene (fast
pace) and puts the hand at a free start first (``srv/sim/reset``, start ``free``). With
``--connect`` it works on whatever daemon runs there, a real robot's too: the hand must be
open and clear of the mechanism (the command opens it and backs off along the grasp's
approach first). ``--randomize`` (sim only) asks the daemon's sim services for a new look of
the scene every ``--appearance-every`` images: textures, colours, lighting, distractors and
camera noise. ``--from-demo`` instead labels the demonstration's own approach images: the
training set of the paper's "w/o augmentation" baseline.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from controller.client import TetherClient
from tether.commands.connection import add_tls_arguments, daemon_client
from vision.camera_feed import CameraFeed
from vision.collect import IMAGES_PER_LOOK, collect, grasp_label, move_spec
from vision.cone import ConeSpec
from vision.dataset import DatasetWriter, read_dataset
from vision.figures import augmented_grid_figure, cone_figure
from vision.grasp_demo import GraspDemonstration, load_grasp_demonstration

#: The collector's own sim daemon: fast pace, the camera at 15 Hz of device time, states at
#: 100 Hz (the collector needs no more).
DAEMON_ARGS = ("--pace", "fast", "--camera-hz", "15", "--state-decimation", "10")
#: Backing off from the mechanism before the first view, on a daemon already running [m].
BACK_OFF_M = 0.15


def add_collect_command(commands: argparse._SubParsersAction) -> None:
    collect_cmd = commands.add_parser(
        "collect", help="visual augmentation: labelled wrist images in a cone about the grasp"
    )
    collect_cmd.add_argument("--demo", type=Path, required=True, help="a grasp demonstration")
    collect_cmd.add_argument("--out", type=Path, required=True, help="the dataset folder")
    collect_cmd.add_argument("--images", type=int, default=2500)
    collect_cmd.add_argument("--seed", type=int, default=0)
    collect_cmd.add_argument(
        "--scene", help="the sim scene (default: the demonstration's), without --connect"
    )
    collect_cmd.add_argument(
        "--randomize", action="store_true", help="domain randomization through the sim"
    )
    collect_cmd.add_argument("--distractors", type=int, default=3, help="with --randomize")
    collect_cmd.add_argument(
        "--parts",
        nargs="+",
        default=[],
        metavar="PART",
        help="with --randomize, only these (table, mechanism, background, lighting, camera, "
        "knob, handle; default all but knob and handle): leave mechanism out to keep its own "
        "look; handle draws the grasped part's colour, for instances that differ in it; knob "
        "draws a latch lock's lever and thickness, the lock moved so the demonstrated grasp "
        "holds",
    )
    collect_cmd.add_argument(
        "--appearance-every",
        type=int,
        default=IMAGES_PER_LOOK,
        help=f"images per sweep, and per look (default {IMAGES_PER_LOOK})",
    )
    collect_cmd.add_argument(
        "--from-demo", action="store_true", help="label the demonstration's own images instead"
    )
    cone = ConeSpec()
    collect_cmd.add_argument(
        "--roll-deg",
        type=float,
        default=cone.roll_deg,
        help=f"± roll of the views about the optical axis from the demonstrated view's, so "
        f"the yaw varies (default {cone.roll_deg:g}: every yaw, the gripper's being "
        "π-periodic); less for a mechanism that is never turned, whose far rolls the wrist "
        "may not reach",
    )
    collect_cmd.add_argument(
        "--half-angle-deg",
        type=float,
        default=cone.half_angle_deg,
        help=f"the cone's half angle about the grasp's approach (default {cone.half_angle_deg:g})",
    )
    collect_cmd.add_argument("--overwrite", action="store_true")
    collect_cmd.add_argument("--connect", metavar="ENDPOINT", help="the daemon's zenoh endpoint")
    collect_cmd.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_tls_arguments(collect_cmd)
    collect_cmd.set_defaults(run=run_collect)


def run_collect(args: argparse.Namespace) -> int:
    if not 1 <= args.images <= 100_000:
        raise ValueError(f"--images: {args.images} outside [1, 100000]")
    if not 1 <= args.appearance_every <= 10_000:
        raise ValueError(f"--appearance-every: {args.appearance_every} outside [1, 10000]")
    demo = load_grasp_demonstration(args.demo)
    if args.from_demo:
        summary: dict[str, Any] = label_demo_images(demo, args.out, args.overwrite)
    else:
        scene = args.scene or demo.metadata.get("scene")
        if not args.connect and not scene:
            raise ValueError(f"--scene: {args.demo} names no scene; give one")
        # The scene as it was demonstrated in: the same seed (augmentation follows the
        # demonstration, the mechanism where it was); --seed draws the views and looks.
        world_seed = demo.metadata.get("seed", str(args.seed))
        own = (*DAEMON_ARGS, "--scene", str(scene), "--seed", world_seed)
        with daemon_client(args, own) as client:
            summary = _collect(client, demo, args, own_daemon=not args.connect)
    dataset = read_dataset(args.out)
    summary["grid_png"] = str(augmented_grid_figure(dataset, args.out / "grid.png"))
    cameras = np.array([s.base_T_camera for s in dataset.samples])
    summary["cone_png"] = str(
        cone_figure(cameras, demo.base_T_tcp_grasp[:3, 3], args.out / "cone.png")
    )
    print(json.dumps(summary) if args.json else _lines(summary))
    return 0


def _collect(
    client: TetherClient, demo: GraspDemonstration, args: argparse.Namespace, own_daemon: bool
) -> dict[str, Any]:
    sim = client.extension("sim") if own_daemon or args.randomize else None
    if sim is not None and not sim.available():
        if args.randomize:
            raise ValueError("--randomize: the daemon has no sim services (a real robot)")
        sim = None
    change = None
    if args.randomize and sim is not None:

        def change(seed: int) -> dict[str, Any]:
            reply = sim.appearance(seed=seed, distractors=args.distractors, parts=args.parts)
            return dict(reply.applied)

    with client.control(), CameraFeed(client.session, client.keys) as feed:
        client.set_mode("hold")
        if sim is not None and own_daemon:
            sim.reset(start="free")  # with the daemon's seed: the demonstration's
            client.set_mode("hold")
        else:
            _clear_the_mechanism(client, demo)
        bar = tqdm(total=args.images, unit="image", file=sys.stderr, disable=args.json)

        def tick(done: int, total: int) -> None:
            bar.update(done - bar.n)

        try:
            summary = collect(
                client,
                feed,
                demo,
                args.out,
                args.images,
                demo_cone(demo, args.roll_deg, args.half_angle_deg),
                args.seed,
                change,
                args.appearance_every,
                args.overwrite,
                tick,
                # parts [] is the sim's default: every part but the knob and the handle
                {"parts": list(args.parts), "distractors": args.distractors}
                if change is not None
                else None,
            )
        finally:
            bar.close()
    return summary.to_json() | {"out": str(args.out)}


def demo_cone(demo: GraspDemonstration, roll_deg: float, half_angle_deg: float) -> ConeSpec:
    """The cone, its zero roll the demonstrated view's: the image's up as the wrist camera
    had it at the demonstrated grasp. A person does not hold the wrist upright (a drawer's
    upright handle is grasped with the closing axis nearly vertical, the image then turned
    a quarter turn from upright), and a roll range narrower than ±90° must be about the
    view the robot will see."""
    camera = demo.base_T_tcp_grasp @ demo.tcp_T_camera
    up = -camera[:3, 1]  # the optical frame's y points down the image
    return ConeSpec(
        roll_deg=roll_deg,
        half_angle_deg=half_angle_deg,
        up_base=(float(up[0]), float(up[1]), float(up[2])),
    )


def _clear_the_mechanism(client: TetherClient, demo: GraspDemonstration) -> None:
    """Open the hand and back off along the grasp's approach, on a daemon already running."""
    client.gripper_move(0.08)
    start = client.state(timeout_s=5.0).ee_pose
    back = start.copy()
    back[:3, 3] -= BACK_OFF_M * demo.base_T_tcp_grasp[:3, 2]
    client.run_skill(move_spec(back))


def label_demo_images(demo: GraspDemonstration, out: Path, overwrite: bool) -> dict[str, Any]:
    """The demonstration's approach frames, labelled the same way (the paper's "w/o
    augmentation" training set)."""
    manifest = {
        "mechanism": demo.metadata.get("mechanism", demo.metadata.get("scene", "")),
        "demo": str(demo.path),
        "camera": {"image_size_wh": list(demo.image_size_wh)},
        "cone": {},
        "randomization": {},
        "notes": "the demonstration's own approach images (no augmentation)",
    }
    labelled = 0
    with DatasetWriter(out, manifest, overwrite=overwrite) as writer:
        for frame in demo.frames:
            box, yaw = grasp_label(
                demo, frame.base_T_camera, demo.camera_matrix, demo.image_size_wh
            )
            labelled += box is not None
            writer.add(
                frame.color,
                frame.depth_m,
                demo.camera_matrix,
                frame.base_T_camera,
                box,
                yaw,
                frame.log_time_ns,
                0,
            )
    return {"images": len(demo.frames), "labelled": labelled, "out": str(out)}


def _lines(summary: dict[str, Any]) -> str:
    return "\n".join(f"{key:>20}: {value}" for key, value in summary.items())
