"""The augmentation paper's grasping experiment in sim (Sec. V-A 1, Table I): servo to the
knob of a latch lock that a person moves during the approach, grasp it, and hold it.

One grasp demonstration (the scripted expert on latch lock 1) gives the servo its hand-eye
pose and where the box's centre lies on the gripper (``vision.servo``); the detectors are
trained beforehand (``tether vision collect`` / ``train``: ``--model`` is ours, on the
augmented images of lock 1; ``--wo-model`` the same network on the demonstration's images
alone, the paper's "w/o augmentation"). Each trial, on a sim daemon of the lock's own at
real-time pace:

1. the hand starts free (``srv/sim/reset``, start ``free``, the trial's seed), the table,
   background, lighting and camera noise are drawn anew with 5 distractors on the table
   (``srv/sim/appearance``; the lock keeps its own look);
2. the servo runs; at a random time 0.3–1.5 s in, the lock is moved once, 3–5 cm in a random
   direction and turned 10–30° either way (``srv/sim/move``), as the paper's person does;
3. at the pre-grasp pose the hand goes in and the fingers close with the hand's force;
4. the judge, from the sim's ground truth alone: both finger pads on the knob, then a 2 cm
   pull along the lock's first opening motion (its slide, from the lock's kinematics: the
   judge's, never the policy's) that the knob must follow by at least 1 cm with both pads
   still on it. The paper's judge is "grasps the knob and lifts it"; these locks are
   mounted, so the knob is moved the one way it can go. That way runs along the closing
   axis, so a pad can push the knob along it: this judge asks that the fingers stay closed
   on the knob, and the full task (``experiments.aug_full``) asks that its lift, which only
   the pads' friction carries, holds.

A trial succeeds when the judge says so and no safety stop or error ended it; the reasons
of every failure are kept per trial.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controller.client import ClientError, TetherClient
from controller.recording import RecordingError
from experiments import paper
from experiments.ral import ExperimentConfig
from experiments.results import ExperimentResult, Row
from sim.mechanisms import MechanismState
from sim.scenes import load_scene
from tether.daemon_process import DaemonProcess
from tether.demos.record import record_demo
from vision.camera_feed import CameraFeed, CameraFrame
from vision.collect import move_spec
from vision.figures import servo_strip_figure
from vision.grasp_demo import GraspDemonstration, load_grasp_demonstration
from vision.servo import FrameLaw, ModelDetector, close_on_grasp, detector_law, run_servo
from vision.servo_law import ServoStep
from vision.sift_servo import SiftLaw
from vision.training import load_model

LOCKS = tuple(f"latch_lock_{i}" for i in range(1, 4))
#: The person's move during the approach: when [s], how far [m], how much turned [deg].
MOVE_AT_S = (0.3, 1.5)
MOVE_SHIFT_M = (0.03, 0.05)
MOVE_TURN_DEG = (10.0, 30.0)
#: The judge's pull [m] and how far the knob must follow it [m].
PULL_M = 0.02
FOLLOW_M = 0.01
#: The look drawn each trial: everything but the lock itself.
LOOK_PARTS = ["table", "background", "lighting", "camera"]
DISTRACTORS = 5
SERVO_TIMEOUT_S = 30.0
#: Demonstration seeds tried, from the experiment's seed on.
DEMO_TRIES = 5


@dataclass(frozen=True)
class Move:
    at_s: float
    dx_m: float
    dy_m: float
    dyaw_deg: float

    @classmethod
    def draw(cls, rng: np.random.Generator, turn_deg: tuple[float, float] = MOVE_TURN_DEG) -> Move:
        direction = rng.uniform(0.0, 2.0 * math.pi)
        shift = rng.uniform(*MOVE_SHIFT_M)
        turn = rng.uniform(*turn_deg) * rng.choice([-1.0, 1.0])
        return cls(
            float(rng.uniform(*MOVE_AT_S)),
            float(shift * math.cos(direction)),
            float(shift * math.sin(direction)),
            float(turn),
        )


def pull_direction(scene: str, grasp_frame: np.ndarray) -> np.ndarray:
    """The unit direction (3,) in base the grasp site takes along the lock's first opening
    segment, from the lock's kinematics at its closed state (the judge's only). The lock
    has been moved and turned since it was built: the direction turns with its grasp frame."""
    direction = grasp_frame[:3, :3] @ np.array(_opening_in_grasp_frame(scene))
    unit: np.ndarray = direction / np.linalg.norm(direction)
    return unit


@functools.cache
def _opening_in_grasp_frame(scene: str) -> tuple[float, float, float]:
    """The grasp site's first step along the lock's opening, in the closed grasp frame: one
    compile of the scene per lock, not per trial."""
    built = load_scene(scene)
    assert built.mechanism is not None
    state = MechanismState(built.spec.compile(), built.mechanism)
    closed = state.site_pose_at({})
    segment = built.mechanism.opening_path()[0]
    ahead = state.site_pose_at({j: 0.01 * v for j, v in segment.goal.items()})
    x, y, z = closed[:3, :3].T @ (ahead[:3, 3] - closed[:3, 3])
    return (float(x), float(y), float(z))


class FrameStrip:
    """Every ``every``-th wrist frame of a servo run with its status, for
    ``vision.figures.servo_strip_figure`` (at most ``STRIP_FRAMES``, evenly spread), and the
    scene camera's pictures at the trial's turns (``snap``)."""

    def __init__(self, every: int = 3) -> None:
        self.every = every
        self.frames: list[tuple[np.ndarray, str]] = []
        self.scene: list[tuple[np.ndarray, str]] = []
        self._seen = 0

    def add(self, frame: CameraFrame, step: ServoStep) -> None:
        if self._seen % self.every == 0 or step.status.value in ("reached", "gave_up"):
            self.frames.append((frame.color, f"{self._seen}: {step.status.value}"))
        self._seen += 1

    def snap(self, sim: Any, caption: str) -> None:
        """The scene camera's picture now (``srv/sim/snapshot``); a failed one is a blank
        with the error in its caption: the figure must not end a trial."""
        try:
            self.scene.append((sim.snapshot(), caption))
        except ClientError as exc:
            self.scene.append((np.zeros((240, 320, 3), np.uint8), f"{caption}: {exc}"[:60]))

    def picked(self) -> list[tuple[np.ndarray, str]]:
        if len(self.frames) <= STRIP_FRAMES:
            return self.frames
        index = np.linspace(0, len(self.frames) - 1, STRIP_FRAMES).round().astype(int)
        return [self.frames[i] for i in index]


#: Wrist frames in a trial's strip.
STRIP_FRAMES = 8


#: Each method builds its servo law from the demonstration: ours and "w/o augmentation"
#: the grasp servo on their detector (``vision.servo.detector_law``), the baseline SIFT-IBVS
#: (``vision.sift_servo.SiftLaw``). All go in and close the same way once reached.
LawFactory = Callable[[GraspDemonstration], FrameLaw]


#: What follows a grasp with both pads on the knob: ``(client, scene, seed, goal)`` (the
#: servo's grasp pose (4, 4)) to the trial's record of it and the reason it failed ("": it
#: did not). ``pull_judge`` for the grasp
#: alone; ``experiments.aug_full`` opens the mechanism.
AfterGrasp = Callable[[TetherClient, str, int, np.ndarray], tuple[dict[str, Any], str]]


def pull_judge(
    client: TetherClient, scene: str, seed: int, goal: np.ndarray
) -> tuple[dict[str, Any], str]:
    """The grasp's judge (see the module): the knob follows a pull with both pads on it."""
    followed = _pull(client, client.extension("sim"), scene)
    failed = followed["followed_m"] < FOLLOW_M or followed["fingers_on_knob"] != 2
    return {"pull": followed}, "the knob did not follow the pull" if failed else ""


def run_trial(
    client: TetherClient,
    feed: CameraFeed,
    demo: GraspDemonstration,
    law_for: LawFactory,
    scene: str,
    seed: int,
    strip: FrameStrip | None = None,
    after_grasp: AfterGrasp = pull_judge,
    turn_deg: tuple[float, float] = MOVE_TURN_DEG,
) -> dict[str, Any]:
    """One trial (see the module); its record, ``success`` and ``reason`` among it.
    ``strip`` keeps some of the servo's wrist frames, for a figure; ``after_grasp`` judges
    what the grasp is for; ``turn_deg`` bounds the person's turn of the mechanism."""
    sim = client.extension("sim")
    rng = np.random.default_rng(seed)
    sim.reset(seed=seed, start="free")
    sim.appearance(seed=seed, randomize=True, distractors=DISTRACTORS, parts=LOOK_PARTS)
    client.set_mode("hold")
    client.gripper_move(0.08)
    move = Move.draw(rng, turn_deg)
    moved: list[str] = []

    def person() -> None:
        try:
            sim.move(move.dx_m, move.dy_m, move.dyaw_deg)
            moved.append("moved")
        except ClientError as exc:
            moved.append(f"not moved: {exc}")

    record: dict[str, Any] = {"scene": scene, "seed": seed, "move": move.__dict__}
    snap = strip.snap if strip is not None else lambda sim, caption: None
    snap(sim, "start")
    with client.events() as events:
        timer = threading.Timer(move.at_s, person)
        timer.start()
        try:
            on_frame = strip.add if strip else None
            servo = run_servo(client, feed, law_for(demo), demo, SERVO_TIMEOUT_S, on_frame)
        finally:
            timer.join()
        record["servo"] = servo.to_json()
        record["moved"] = moved[0] if moved else "not moved"
        snap(sim, f"servo {servo.status}")
        if servo.status != "reached" or servo.goal is None:
            return _ended(record, events, f"servo {servo.status}")
        goal = np.array(servo.goal)
        record["goal_error"] = _goal_error(goal, sim.ground_truth())
        grasp = close_on_grasp(client, goal, demo)
        record["grasp"] = grasp.to_json()
        truth = sim.ground_truth()
        record["fingers_on_knob"] = int(truth.fingers_on_knob)
        snap(sim, f"closed, {truth.fingers_on_knob} pads on")
        if not grasp.closed or truth.fingers_on_knob != 2:
            why = grasp.reason or f"{truth.fingers_on_knob} of 2 pads on the knob"
            return _ended(record, events, why)
        judged, reason = after_grasp(client, scene, seed, goal)
        record.update(judged)
        snap(sim, reason or "succeeded")
        return _ended(record, events, reason)


def _goal_error(goal: np.ndarray, truth: Any) -> dict[str, float]:
    """How far the servo's grasp goal is from the lock's grasp frame (ground truth, for the
    record): position [mm], and the turn of the closing axis about the approach [deg]
    (modulo a half turn: the parallel gripper's two grasps are one)."""
    frame = np.array(truth.grasp_frame).reshape(4, 4)
    y_goal, y_true = goal[:3, 1], frame[:3, 1]
    turn = math.degrees(math.acos(min(1.0, abs(float(y_goal @ y_true)))))
    return {
        "position_mm": round(float(np.linalg.norm(goal[:3, 3] - frame[:3, 3])) * 1000, 1),
        "yaw_deg": round(turn, 1),
    }


def _pull(client: TetherClient, sim: Any, scene: str) -> dict[str, Any]:
    before = np.array(sim.ground_truth().grasp_frame).reshape(4, 4)
    direction = pull_direction(scene, before)
    tcp = client.state(timeout_s=5.0).ee_pose
    target = tcp.copy()
    target[:3, 3] += PULL_M * direction
    try:
        client.run_skill(move_spec(target), check=False)
    except ClientError:
        pass  # the knob's own stop may leave the move short: the judge looks at the knob
    after = sim.ground_truth()
    moved = np.array(after.grasp_frame).reshape(4, 4)[:3, 3] - before[:3, 3]
    return {
        "followed_m": round(float(moved @ direction), 4),
        "fingers_on_knob": int(after.fingers_on_knob),
    }


def _ended(record: dict[str, Any], events: Any, reason: str) -> dict[str, Any]:
    stops = [f"{e.kind}: {e.message}" for e in events.drain() if e.kind in STOP_KINDS]
    record["stops"] = stops
    if stops and not reason:
        reason = f"safety stop ({stops[0]})"
    record["success"] = not reason
    record["reason"] = reason
    return record


#: Events of a safety stop (docs/protocol.md).
STOP_KINDS = frozenset({"SAFETY_STOP"})


@dataclass(frozen=True)
class GraspTrials:
    """Trials of grasps: each method's servo law (name -> factory) on each scene, then
    ``after_grasp``; ``paper`` the paper's cells ((method, scene) -> (successes, trials)).
    ``daemon_args`` are added to each scene's daemon; ``turn_deg`` is the person's turn of
    the mechanism (``Move``)."""

    name: str
    scenes: tuple[str, ...]
    laws: dict[str, LawFactory]
    demo: GraspDemonstration
    paper: dict[tuple[str, str], tuple[int | None, int | None]]
    after_grasp: AfterGrasp = pull_judge
    daemon_args: tuple[str, ...] = ()
    turn_deg: tuple[float, float] = MOVE_TURN_DEG


def run_grasp_trials(
    trials: GraspTrials, config: ExperimentConfig, frames_dir: Path | None = None
) -> ExperimentResult:
    """``config.trials`` trials per method and scene, each scene on a daemon of its own at
    real-time pace; with ``frames_dir``, a strip of wrist frames per trial there
    (``<method>_<scene>_<seed>.png``)."""
    began = time.monotonic()
    records: list[dict[str, Any]] = []
    rows = []
    for scene in trials.scenes:
        own = ("--scene", scene, "--seed", str(config.seed), "--camera-hz", "15")
        with DaemonProcess((*own, *trials.daemon_args)) as daemon:
            with TetherClient(transport=daemon.transport) as client, client.control():
                with CameraFeed(client.session, client.keys) as feed:
                    for method, law_for in trials.laws.items():
                        done = []
                        for i in range(config.trials):
                            seed = config.seed * 1000 + i
                            strip = FrameStrip() if frames_dir is not None else None
                            trial = run_trial(
                                client,
                                feed,
                                trials.demo,
                                law_for,
                                scene,
                                seed,
                                strip,
                                trials.after_grasp,
                                trials.turn_deg,
                            )
                            trial["method"] = method
                            if strip is not None and frames_dir is not None and strip.frames:
                                trial["frames_png"] = str(
                                    _strip_figure(strip, frames_dir, method, scene, seed, trial)
                                )
                            done.append(trial)
                        records += done
                        rows.append(
                            Row(
                                method,
                                scene,
                                "moved, cluttered",
                                sum(t["success"] for t in done),
                                len(done),
                                *trials.paper.get((method, scene), (None, None)),
                            )
                        )
    return ExperimentResult(trials.name, time.monotonic() - began, rows, trials=records)


def _strip_figure(
    strip: FrameStrip, out_dir: Path, method: str, scene: str, seed: int, trial: dict[str, Any]
) -> Path:
    verdict = "succeeded" if trial["success"] else trial["reason"]
    return servo_strip_figure(
        strip.picked(),
        out_dir / f"{method}_{scene}_{seed}.png",
        f"{method} on {scene}, seed {seed}: {verdict} (wrist camera; scene camera below)",
        strip.scene,
    )


def grasp_demo(config: ExperimentConfig, scene: str, path: Path | None) -> GraspDemonstration:
    """The grasp demonstration at ``path``, or the expert's on ``scene`` recorded into the
    experiment's folder: the first from the experiment's seed on in which the hand closed
    on the knob (a safety stop or a miss ends a demonstration; the person gives another).
    Raises RuntimeError if none of ``DEMO_TRIES`` did."""
    if path is not None:
        return load_grasp_demonstration(path)
    failed = []
    for seed in range(config.seed, config.seed + DEMO_TRIES):
        path = config.out_dir / f"grasp-demo-{scene}-{seed}.mcap"
        if not path.exists():
            record_demo(scene, "expert", path, seed=seed, task="grasp")
        try:
            return load_grasp_demonstration(path)
        except RecordingError as exc:
            failed.append(f"seed {seed}: {exc}")
    raise RuntimeError(f"no grasp demonstration of {scene}: {'; '.join(failed)}")


def detector_laws(models: dict[str, Path]) -> dict[str, LawFactory]:
    """Our grasp servo on each detector (method name -> model file)."""
    return {
        name: functools.partial(detector_law, ModelDetector(load_model(path)[0]))
        for name, path in models.items()
    }


def run_aug_grasp(
    config: ExperimentConfig,
    models: dict[str, Path],
    demo_path: Path | None = None,
    frames_dir: Path | None = None,
) -> ExperimentResult:
    """``aug-grasp``: each method (name -> model file) and SIFT-IBVS on each lock,
    ``config.trials`` each; with ``frames_dir``, a strip of wrist frames per trial."""
    laws = {**detector_laws(models), "sift": SiftLaw}
    demo = grasp_demo(config, "latch_lock_1", demo_path)
    trials = GraspTrials("aug-grasp", LOCKS, laws, demo, paper.AUG_GRASP)
    return run_grasp_trials(trials, config, frames_dir)
