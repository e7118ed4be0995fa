"""The main job, ``tether demo``: the augmentation paper's pipeline end to end in sim, as the
commands a user types, each printed before it runs.

1. ``tether demo record --grasp``: the expert teacher demonstrates the approach and the
   grasp on latch lock 1 from a free start (the next seed if a demonstration fails);
2. ``tether vision collect`` twice: visual augmentation, half the images in randomised
   looks, half with the lock's lever and knob drawn too (the README's recipe, smaller);
3. ``tether vision train``: the detector, a short training;
4. ``tether experiment aug-full``: the expert's opening demonstration, its contact
   augmentation on the robot, then full-task trials (servo, physical grasp, opening) on
   latch locks 1-3, moved during the approach, among distractors; the table beside the
   paper's Table III.

The defaults (1000 images, 10 epochs, 2 trials per lock) keep it near 10 minutes on a
2-core machine; the paper's sizes are ``--images 2500 --trials 10``. With 400 images and 8
epochs (4.3 min) the detector missed the knob in 5 of 6 trials.
"""

from __future__ import annotations

import shlex
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

#: How many grasp demonstration seeds are tried, from the run's seed on.
GRASP_TRIES = 5


@dataclass(frozen=True)
class PipelineConfig:
    out_dir: Path
    seed: int = 0
    images: int = 1000
    epochs: int = 10
    trials: int = 2
    scene: str = "latch_lock_1"


#: Runs one ``tether`` command line (its arguments) and returns its exit status.
Command = Callable[[Sequence[str]], int]


def run_pipeline(config: PipelineConfig, tether: Command, say: Callable[[str], None]) -> int:
    """Run the steps (see the module) through ``tether``; the last step's exit status, or the
    first failing one's."""
    out = config.out_dir
    out.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()

    def step(title: str, *argv: str) -> int:
        say(f"\n{title}\n$ tether {shlex.join(argv)}")
        return tether(list(argv))

    grasp = out / "grasp.mcap"
    status = 1
    for seed in range(config.seed, config.seed + GRASP_TRIES):
        status = step(
            "1. the expert demonstrates the grasp (free start, ~50 wrist images)",
            *("demo", "record", "--grasp", "--scene", config.scene),
            *("--seed", str(seed), "--out", str(grasp)),
        )
        if status == 0:
            break
        say(f"   no grasp with seed {seed}: the teacher demonstrates again")
    if status != 0:
        return status
    half = max(1, config.images // 2)
    looks = ("table", "mechanism", "background", "lighting", "camera")
    for title, name, parts in (
        ("2. visual augmentation: randomised looks", "plain", looks),
        ("   ... and the lock's lever and knob drawn too", "knobs", (*looks, "knob")),
    ):
        status = step(
            title,
            *("vision", "collect", "--demo", str(grasp), "--images", str(half), "--randomize"),
            *("--seed", str(config.seed + (name == "knobs")), "--parts", *parts),
            *("--out", str(out / name), "--overwrite"),
        )
        if status != 0:
            return status
    model = out / "model.pt"
    status = step(
        "3. the detector (Faster R-CNN with a yaw head) learns from them",
        *("vision", "train", "--data", str(out / "plain"), "--data", str(out / "knobs")),
        *("--out", str(model), "--epochs", str(config.epochs)),
    )
    if status != 0:
        return status
    status = step(
        "4. the opening is demonstrated and augmented on the robot; then the full task:"
        " see the knob, reach it while the lock is moved, grasp it, open",
        *("experiment", "aug-full", "--model", str(model), "--grasp-demo", str(grasp)),
        *("--trials", str(config.trials), "--seed", str(config.seed), "--out-dir", str(out)),
        *("--save-frames", str(out / "frames")),
    )
    say(f"\nthe whole pipeline took {(time.perf_counter() - began) / 60:.1f} min")
    return status
