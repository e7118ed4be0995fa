"""The augmentation paper's full task in sim (Sec. V-A 3 and V-B; Table III and the drawer
result of its text): see the knob, reach it while the mechanism is moved, grasp it, open.

Two demonstrations by the scripted expert on the demonstrated mechanism (lock 1, drawer 1):
one of the grasp (``vision.servo``'s hand-eye pose and grasp offset), one of the opening,
which the robot augments on a daemon of its own (``experiments.aug``: the policy "ours" of
the opening experiments). The detector is trained beforehand (``--model``, as for
``aug-grasp``). Each trial runs as ``experiments.aug_grasp`` does, up to the grasp: a free
start, a new look with distractors, the mechanism moved once during the approach, the
fingers closed with the hand's force. Then, on that grasp (friction only: no weld):

1. the policy is turned by the turn the grasps tell (``vision.grasp_target.grasp_turn``:
   the servo's grasp against the opening demonstration's, about the approach), since its
   directions are the base frame's and the mechanism has turned since;
2. the F/T sensor is tared and the policy runs as a ``hybrid_automaton`` skill;
3. the judge, from the sim's ground truth: the mechanism open, and the skill done with no
   safety stop. A failed opening with fewer than two pads on the knob at its end is put
   down to the knob slipping out of the fingers.

The drawers are moved along the table but not turned: the grasp's approach is
perpendicular to the drawer's front, which a turn about the vertical would tilt, and the
detector's yaw is the turn about that approach alone (the paper's premise, Sec. IV).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller.client import ClientError, TetherClient
from experiments import paper
from experiments.aug import augmented_policy, expert_demo
from experiments.aug_grasp import (
    LOCKS,
    MOVE_TURN_DEG,
    AfterGrasp,
    GraspTrials,
    detector_laws,
    grasp_demo,
    run_grasp_trials,
)
from experiments.ral import ExperimentConfig
from experiments.ral_worker import MAX_FORCE_N
from experiments.results import ExperimentResult
from learning.demonstration import load_demonstration
from learning.policy import Policy, load_policy
from vision.grasp_target import grasp_turn

#: How long the opening may take [s] (real-time pace).
OPENING_TIMEOUT_S = 90.0
#: A failed opening's reason when fewer than two pads were left on the knob.
SLIPPED = "the knob slipped out of the fingers"


@dataclass(frozen=True)
class FullTask:
    name: str
    scene: str  # where both demonstrations are given
    instances: tuple[str, ...]
    paper: dict[tuple[str, str], tuple[int | None, int | None]]
    turn_deg: tuple[float, float]


FULL_TASKS = (
    FullTask("aug-full", "latch_lock_1", LOCKS, paper.AUG_FULL, MOVE_TURN_DEG),
    FullTask(
        "aug-drawer-full",
        "drawer_handle_1",
        ("drawer_handle_1", "drawer_handle_2"),
        paper.AUG_DRAWER_FULL,
        (0.0, 0.0),
    ),
)


def opening_judge(policy: Policy, demonstrated_grasp: np.ndarray) -> AfterGrasp:
    """The after-grasp step of a full-task trial (see the module): open with ``policy``,
    turned from ``demonstrated_grasp`` (3, 3: the hand's rotation at the opening
    demonstration's start, the grasp) to the servo's grasp."""

    def open_it(
        client: TetherClient, scene: str, seed: int, goal: np.ndarray
    ) -> tuple[dict[str, Any], str]:
        sim = client.extension("sim")
        turn = grasp_turn(demonstrated_grasp, goal)
        turned = policy.turned(turn)
        client.bias_ft(samples=50)
        skill = {
            "type": "hybrid_automaton",
            "timeout_s": OPENING_TIMEOUT_S,
            "params": {**turned.to_json(), "seed": seed},
        }
        try:
            result = client.run_skill(skill, timeout_s=OPENING_TIMEOUT_S + 30.0, check=False)
            status, message = result.status, result.message
        except ClientError as exc:
            status, message = "error", str(exc)
        truth = sim.ground_truth()
        record = {
            "opening": {
                "turned_deg": turned.source["turned_deg"],
                "status": status,
                "message": message,
                "opened": bool(truth.is_open),
                "fingers_on_knob": int(truth.fingers_on_knob),
                "joints": dict(truth.joints),
            }
        }
        if truth.is_open and status == "done":
            return record, ""
        if not truth.is_open and truth.fingers_on_knob < 2:
            return record, SLIPPED
        if status != "done":
            return record, f"opening {status}: {message}"
        return record, "not opened"

    return open_it


def run_full_task(
    task: FullTask,
    config: ExperimentConfig,
    model: Path,
    demo_path: Path | None = None,
    frames_dir: Path | None = None,
) -> ExperimentResult:
    """``task``'s trials with our detector ``model``; the grasp demonstration at
    ``demo_path`` or the expert's, the opening demonstration and its augmented policy made
    (or taken) in the experiment's folder."""
    config.out_dir.mkdir(parents=True, exist_ok=True)
    opening = expert_demo(config.out_dir, task.scene, config.seed)
    policy_path, report = augmented_policy(opening, config.out_dir, config.seed, task.name)
    demonstrated = load_demonstration(opening.path).rotations[0]
    trials = GraspTrials(
        task.name,
        task.instances,
        detector_laws({"ours": model}),
        grasp_demo(config, task.scene, demo_path),
        task.paper,
        opening_judge(load_policy(policy_path), demonstrated),
        ("--max-force-n", f"{MAX_FORCE_N:g}"),
        task.turn_deg,
    )
    result = run_grasp_trials(trials, config, frames_dir)
    slipped = sum(t["reason"] == SLIPPED for t in result.trials)
    result.extra["augmentation"] = {task.scene: report}
    result.extra["slipped"] = slipped
    result.notes.append(
        f"opening policy: {task.scene}'s expert demonstration (seed {opening.seed}) augmented "
        f"({report['tests']} hypotheses tried); f̂ per segment {', '.join(report['chosen'])}"
    )
    result.notes.append(f"knob slipped out of the fingers in {slipped} trials")
    return result


EXPERIMENTS = {t.name: functools.partial(run_full_task, t) for t in FULL_TASKS}
