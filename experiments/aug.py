"""The augmentation paper's opening experiments in sim (Sec. V-A 2, V-B, V-C; Table II and
the drawer and chain-lock results of its text).

Each takes one demonstration by the scripted *expert* (it follows the constraints with
little force across the motion, the paper's premise), on the mechanism the paper
demonstrated on, then:

1. augments it once, as the robot does after the demonstration: a worker daemon on the
   demonstrated scene at its nominal placement, ``learning.augmentation`` testing the force
   hypotheses through it (the same daemon arguments as the trials, the 60 N limit included);
2. runs the augmented policy (``ours``) and the RA-L extraction from the same demonstration
   (``ral``: the paper's "w/o augmentation" baseline [2]) in randomised trials on every
   instance, in parallel worker processes, as the RA-L experiments do.

What augmentation cost (robot seconds, hypotheses tried, resets asked for) is kept per
demonstrated mechanism in the result's ``augmentation``.
"""

from __future__ import annotations

import functools
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller.client import TetherClient
from experiments import paper
from experiments.ral import Cell, ExperimentConfig, run_cells
from experiments.ral_worker import daemon_args
from experiments.results import ExperimentResult
from learning.augmentation import AugmentationConfig, Progress, augment
from learning.demonstration import load_demonstration
from tether.daemon_process import DaemonProcess
from tether.demos.record import record_demo

#: Demonstration seeds tried, from the experiment's seed on, until the expert opens it.
DEMO_TRIES = 5


@dataclass(frozen=True)
class AugExperiment:
    """One of the paper's opening experiments: the demonstrated scene, the instances the
    policy is tried on, and the paper's cells ((method, instance) -> (successes, trials))."""

    name: str
    scene: str
    instances: tuple[str, ...]
    condition: str
    paper: dict[tuple[str, str], tuple[int | None, int | None]]


AUG_EXPERIMENTS = (
    AugExperiment(
        "aug-open",
        "latch_lock_1",
        tuple(f"latch_lock_{i}" for i in range(1, 4)),
        "demo lock 1",
        paper.AUG_OPEN,
    ),
    AugExperiment(
        "aug-drawer",
        "drawer_handle_1",
        ("drawer_handle_1", "drawer_handle_2"),
        "demo drawer 1",
        paper.AUG_DRAWER,
    ),
    AugExperiment(
        "aug-chain",
        "chain_lock_1",
        tuple(f"chain_lock_{i}" for i in range(1, 4)),
        "demo chain 1",
        paper.AUG_CHAIN,
    ),
)


@dataclass(frozen=True)
class ExpertDemo:
    path: Path
    seed: int
    skipped: dict[int, str]  # seeds tried before it, and why each was not taken


def expert_demo(out_dir: Path, scene: str, seed: int, tries: int = DEMO_TRIES) -> ExpertDemo:
    """The first expert demonstration of ``scene`` from seed ``seed`` on whose recording says
    the mechanism opened (recorded into ``out_dir``, or taken from there). Raises
    RuntimeError if none of ``tries`` seeds did."""
    skipped: dict[int, str] = {}
    for candidate in range(seed, seed + tries):
        path = out_dir / f"demo-{scene}-expert-{candidate}.mcap"
        if not path.exists():
            record_demo(scene, "expert", path, seed=candidate)
        opened = load_demonstration(path).metadata.get("opened")
        if opened == "true":
            return ExpertDemo(path, candidate, skipped)
        skipped[candidate] = f"opened={opened}"
    raise RuntimeError(
        f"the expert did not open {scene} with seeds {seed} to {seed + tries - 1}; no demonstration"
    )


def _progress(label: str) -> Callable[[Progress], None]:
    def tell(progress: Progress) -> None:
        if progress.phase == "done":
            h = progress.hypothesis
            sys.stderr.write(
                f"[{label}] augmenting S{progress.segment}/{progress.segments} {h.label}: "
                f"{h.outcome}\n"
            )
            sys.stderr.flush()

    return tell


def augmented_policy(
    demo: ExpertDemo, out_dir: Path, seed: int, label: str
) -> tuple[Path, dict[str, Any]]:
    """Augment ``demo`` once on a daemon of its own scene at the nominal placement (or take
    the policy made before from ``out_dir``): the policy file and the report's JSON."""
    stem = demo.path.stem
    policy_path = out_dir / f"{stem}.augmented.json"
    report_path = out_dir / f"{stem}.augmented.report.json"
    if policy_path.exists() and report_path.exists():
        report = json.loads(report_path.read_text())
        return policy_path, {**report, "reused": True}
    recorded = load_demonstration(demo.path)
    scene = recorded.metadata["scene"]
    began = time.perf_counter()
    daemon = DaemonProcess(daemon_args(scene, demo.seed)).start()
    try:
        with TetherClient(transport=daemon.transport, name=f"{label}-augment") as client:

            def reset(reason: str) -> None:
                client.reset_world(reason)  # the sim resets its scene

            config = AugmentationConfig(seed=seed)
            result = augment(client, recorded, reset, config, _progress(label))
    finally:
        daemon.stop()
    result.policy.save(policy_path)
    report = {
        **result.report.to_json(),
        "command_wall_time_s": round(time.perf_counter() - began, 2),
    }
    report_path.write_text(json.dumps(report, indent=2) + "\n")
    return policy_path, report


def cost(report: dict[str, Any], demo: ExpertDemo) -> dict[str, Any]:
    """What augmentation cost on the robot, from its report."""
    return {
        "demo": str(demo.path),
        "demo_seed": demo.seed,
        "segments": len(report["segments"]),
        "chosen": report["chosen"],
        "hypotheses_tried": report["tests"],
        "resets": report["resets"],
        "reset_reasons": report["reset_reasons"],
        "robot_time_s": report["robot_time_s"],
        "wall_time_s": report.get("command_wall_time_s", report["wall_time_s"]),
        "reused": bool(report.get("reused", False)),
    }


def run_aug(experiment: AugExperiment, config: ExperimentConfig) -> ExperimentResult:
    began = time.perf_counter()
    config.out_dir.mkdir(parents=True, exist_ok=True)
    demo = expert_demo(config.out_dir, experiment.scene, config.seed)
    policy_path, report = augmented_policy(demo, config.out_dir, config.seed, experiment.name)
    cells: list[Cell] = []
    for instance in experiment.instances:
        cells.append(("ours", instance, experiment.condition, {"method": "augmented"}))
        cells.append(("ral", instance, experiment.condition, {}))
    result = run_cells(
        experiment.name,
        config,
        {"default": str(demo.path)},
        cells,
        lambda m, i, c: experiment.paper.get((m, i), (None, None)),
        augmented={"default": str(policy_path)},
    )
    result.wall_s = time.perf_counter() - began
    spent = cost(report, demo)
    result.extra["augmentation"] = {experiment.scene: spent}
    reused = " (made earlier, reused)" if spent["reused"] else ""
    skipped = "".join(f"; seed {s} skipped ({why})" for s, why in demo.skipped.items())
    where = f"expert on {experiment.scene}, seed {demo.seed}"
    result.notes.insert(0, f"demonstration: {where}{skipped}")
    result.notes.insert(
        1,
        f"augmentation on {experiment.scene}{reused}: {spent['hypotheses_tried']} hypotheses "
        f"tried, {spent['resets']} resets, {spent['robot_time_s']:.1f} s robot time, "
        f"{spent['wall_time_s']:.1f} s wall; f̂ chosen per segment: "
        f"{', '.join(spent['chosen'])}",
    )
    result.notes.append("ours = augmented policy; ral = RA-L extraction, no augmentation")
    return result


EXPERIMENTS: dict[str, Callable[[ExperimentConfig], ExperimentResult]] = {
    e.name: functools.partial(run_aug, e) for e in AUG_EXPERIMENTS
}
