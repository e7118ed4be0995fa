"""The grasping experiment's pieces: the person's move is drawn within the paper's ranges,
the judge's pull follows the lock's slide however the lock was turned and passes a grasp
but not an open hand, and a trial's strip of wrist and scene frames."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from controller.client import ClientError, TetherClient
from experiments.aug_grasp import (
    MOVE_AT_S,
    MOVE_SHIFT_M,
    MOVE_TURN_DEG,
    STRIP_FRAMES,
    FrameStrip,
    Move,
    pull_direction,
    pull_judge,
)
from experiments.ral_worker import daemon_args
from sim.mechanisms import MechanismState
from sim.scenes import load_scene
from tether.daemon_process import DaemonProcess
from vision.camera_feed import CameraFrame
from vision.collect import move_spec
from vision.figures import servo_strip_figure
from vision.servo import approach_spec
from vision.servo_law import ServoStatus, ServoStep, standoff


def test_the_move_is_drawn_within_the_papers_ranges_both_ways() -> None:
    rng = np.random.default_rng(0)
    moves = [Move.draw(rng) for _ in range(200)]
    shifts = [math.hypot(m.dx_m, m.dy_m) for m in moves]
    turns = [m.dyaw_deg for m in moves]
    assert MOVE_SHIFT_M[0] <= min(shifts) and max(shifts) <= MOVE_SHIFT_M[1]
    assert all(MOVE_TURN_DEG[0] <= abs(t) <= MOVE_TURN_DEG[1] for t in turns)
    assert min(turns) < 0 < max(turns)
    assert all(MOVE_AT_S[0] <= m.at_s <= MOVE_AT_S[1] for m in moves)


@pytest.mark.parametrize("turn_deg", [0.0, 25.0, -40.0])
def test_the_pull_follows_the_slide_of_a_turned_lock(turn_deg: float) -> None:
    scene = load_scene("latch_lock_1")
    assert scene.mechanism is not None
    state = MechanismState(scene.spec.compile(), scene.mechanism)
    closed = state.site_pose_at({})
    turn = np.eye(4)
    c, s = math.cos(math.radians(turn_deg)), math.sin(math.radians(turn_deg))
    turn[:2, :2] = [[c, -s], [s, c]]
    frame = turn @ closed  # the grasp frame of the lock turned on the table
    direction = pull_direction("latch_lock_1", frame)
    # Lock 1 slides along its bolt, the lock frame's x ("left", the way it opens).
    slide = state.site_pose_at({"slide": 0.01})[:3, 3] - closed[:3, 3]
    expected = turn[:3, :3] @ (slide / np.linalg.norm(slide))
    assert np.allclose(direction, expected, atol=1e-6)


def test_a_trials_strip_keeps_a_few_frames_the_last_among_them(tmp_path: Path) -> None:
    strip = FrameStrip(every=3)
    color = np.zeros((240, 320, 3), np.uint8)
    frame = CameraFrame(color, np.zeros((240, 320), np.float32), np.eye(3), "wrist", 0, 0)
    for i in range(60):
        status = ServoStatus.REACHED if i == 59 else ServoStatus.TRACKING
        strip.add(frame, ServoStep(status, np.zeros(6), None))
    picked = strip.picked()
    assert len(picked) == STRIP_FRAMES
    assert picked[0][1] == "0: tracking" and picked[-1][1] == "59: reached"
    png = servo_strip_figure(picked, tmp_path / "strip.png", "ours on latch_lock_1")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    class Sim:  # the scene camera: a picture, then a refusal
        def __init__(self) -> None:
            self.calls = 0

        def snapshot(self) -> np.ndarray:
            self.calls += 1
            if self.calls > 1:
                raise ClientError("sim/snapshot: renderer gone")
            return np.full((240, 320, 3), 200, np.uint8)

    sim = Sim()
    strip.snap(sim, "start")
    strip.snap(sim, "servo reached")
    assert strip.scene[0][1] == "start"
    assert "renderer gone" in strip.scene[1][1] and not strip.scene[1][0].any()
    both = servo_strip_figure(picked, tmp_path / "both.png", "with the scene", strip.scene)
    assert both.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_judge_passes_a_closed_grasp_and_fails_an_open_hand() -> None:
    # Ground truth places the hand (the judge's side, never a policy's): straight in to
    # lock 1's grasp from the free start, then the judge's pull, with and without a grasp.
    with DaemonProcess(daemon_args("latch_lock_1", 0)) as daemon:
        with TetherClient(transport=daemon.transport) as client, client.control():
            sim = client.extension("sim")
            verdicts = []
            for close in (True, False):
                sim.reset(seed=0, start="free")
                client.set_mode("hold")
                goal = np.array(sim.ground_truth().grasp_frame).reshape(4, 4)
                client.run_skill(move_spec(standoff(goal, 0.15)))
                client.run_skill(approach_spec(goal))
                if close:
                    client.gripper_grasp(0.01, force_n=20.0, epsilon_inner_m=0.01,
                                         epsilon_outer_m=0.01)  # fmt: skip
                    assert sim.ground_truth().fingers_on_knob == 2
                verdicts.append(pull_judge(client, "latch_lock_1", 0, goal))
    (closed, reason), (opened, why) = verdicts
    assert reason == "" and closed["pull"]["followed_m"] >= 0.01, closed
    assert why == "the knob did not follow the pull", opened
