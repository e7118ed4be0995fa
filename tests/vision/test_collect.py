"""The collector's own geometry: the sweeps' pace, the wrist's range, and pairing a frame with
the state of its exposure."""

from __future__ import annotations

import dataclasses
import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from controller.client import SkillResult
from controller.streams import RobotState
from drivers.panda.kinematics import flange_pose
from drivers.spatial import so3_exp
from vision.camera_feed import CameraSilentError
from vision.collect import (
    LIMIT_ROOM_RAD,
    MIN_LEG_S,
    PATH_STEP_RAD,
    SWEEP_ANGULAR_SPEED_RAD_PER_S,
    SWEEP_SPEED_M_PER_S,
    WRIST_RANGE_RAD,
    CollectSummary,
    Reach,
    _Sweep,
    _turn_about_z,
    sweep_spec,
    within_wrist_range,
)
from vision.state_history import MAX_STATE_GAP_S, StateHistory


def _pose(position: tuple[float, float, float], rotvec: tuple[float, float, float]) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = so3_exp(np.array(rotvec))
    out[:3, 3] = position
    return out


def test_a_sweep_keeps_to_its_pace_between_waypoints() -> None:
    a = _pose((0.5, 0.0, 0.4), (np.pi, 0.0, 0.0))
    b = _pose((0.5, 0.06, 0.4), (np.pi, 0.0, 0.0))  # 6 cm on
    c = b @ _pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.8))  # then 0.8 rad about the approach
    spec = sweep_spec([a, b, c])
    times = spec["params"]["times_s"]
    assert times[1] == pytest.approx(max(MIN_LEG_S, 0.06 / SWEEP_SPEED_M_PER_S))
    assert times[2] - times[1] == pytest.approx(0.8 / SWEEP_ANGULAR_SPEED_RAD_PER_S)
    assert spec["type"] == "track_trajectory" and len(spec["params"]["positions"]) == 3


def test_views_beyond_the_wrist_s_reach_are_turned_half_a_turn() -> None:
    tcp_T_camera = _pose((0.065, 0.0, -0.08), (0.0, 0.0, 0.0))
    hand = _pose((0.5, 0.0, 0.4), (np.pi, 0.0, 0.0))
    q7 = 2.0
    rolls = np.linspace(-np.pi / 2, np.pi / 2, 9)
    cameras = np.array([hand @ _pose((0, 0, 0), (0, 0, r)) @ tcp_T_camera for r in rolls])
    kept = within_wrist_range(cameras, hand, q7, tcp_T_camera)
    for before, after, roll in zip(cameras, kept, rolls, strict=True):
        turn = _turn_about_z(hand[:3, :3], (after @ np.linalg.inv(tcp_T_camera))[:3, :3])
        assert abs(q7 + turn) <= WRIST_RANGE_RAD + 1e-9
        if abs(q7 + roll) <= WRIST_RANGE_RAD:
            assert np.allclose(after, before)  # in reach: untouched
        else:  # the same optical axis and position, the image upside down
            assert np.allclose(after[:3, 2], before[:3, 2])
            assert np.allclose(after[:3, 3], before[:3, 3])
            assert np.allclose(after[:3, 0], -before[:3, 0])


def _state(time_s: float, x: float) -> RobotState:
    pose = np.eye(4)
    pose[0, 3] = x
    z7 = np.zeros(7)
    return RobotState(
        0,
        time_s,
        0,
        0,
        z7,
        z7,
        z7,
        z7,
        pose,
        np.zeros(6),
        np.zeros(3),
        np.zeros(3),
        math.nan,
        "hold",
        "",
        (),
    )


def test_a_frame_is_paired_with_the_state_nearest_its_exposure_or_none() -> None:
    history = StateHistory()
    history.extend(_state(t, x=t) for t in np.arange(0.0, 1.0, 0.01))
    pose = history.at(0.503)
    assert pose is not None and pose[0, 3] == pytest.approx(0.50)
    assert history.at(1.0 + 2 * MAX_STATE_GAP_S) is None  # after the last state: no pose
    assert StateHistory().at(0.5) is None


def test_views_are_kept_where_the_arm_reaches_them_with_room_at_every_joint() -> None:
    ready = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    flange_T_tcp = _pose((0.0, 0.0, 0.1034), (0.0, 0.0, -np.pi / 4))
    tcp_T_camera = _pose((0.065, 0.0, -0.08), (0.0, 0.0, 0.0))
    reach = Reach(ready, flange_T_tcp, tcp_T_camera)
    here = flange_pose(ready) @ flange_T_tcp @ tcp_T_camera
    far = here.copy()
    far[:3, 3] += (1.0, 0.0, 0.0)  # beyond the arm's 0.855 m
    assert reach.view(here) is here
    assert reach.view(far) is None
    # Joint 6 within the room of its upper limit: not that view as it is.
    bent = ready.copy()
    bent[5] = 3.7525 - 0.5 * LIMIT_ROOM_RAD
    view = reach.view(flange_pose(bent) @ flange_T_tcp @ tcp_T_camera)
    assert view is None or not np.allclose(view, flange_pose(bent) @ flange_T_tcp @ tcp_T_camera)


class _Stream:
    def __enter__(self) -> _Stream:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def drain(self) -> list[RobotState]:
        return []


class _Robot:
    """Just enough of a TetherClient for one sweep: moves arrive, skills start."""

    def __init__(self, q: np.ndarray) -> None:
        self.q = q
        self.aborted: list[str] = []
        self.started: list[dict[str, object]] = []

    def state(self, timeout_s: float = 1.0) -> RobotState:
        return dataclasses.replace(_state(1.0, 0.3), q=self.q)

    def run_skill(self, spec: dict[str, object], **_: object) -> SkillResult:
        self.started.append(spec)
        return SkillResult("m", "move_to_pose", "done", "", {}, 0.0, 1.0)

    def subscribe_state(self, capacity: int = 0) -> _Stream:
        return _Stream()

    def start_skill(self, spec: dict[str, object]) -> str:
        self.started.append(spec)
        return "sweep"

    def abort_skill(self, skill_id: str) -> None:
        self.aborted.append(skill_id)


class _SilentFeed:
    def frame(self, timeout_s: float) -> None:
        raise CameraSilentError(f"camera silent: no frame for {timeout_s} s")


def _silent_sweep(
    ready: np.ndarray, shift_m: tuple[float, float, float]
) -> tuple[_Robot, CollectSummary]:
    """A two-view sweep, 2 cm long, from the hand at ``ready`` moved by ``shift_m`` in the
    base frame, run on a silent camera: the robot and the summary it leaves."""
    robot = _Robot(ready)
    summary = CollectSummary()
    reach = Reach(ready, _pose((0.0, 0.0, 0.1034), (0.0, 0.0, 0.0)), np.eye(4))
    demo = SimpleNamespace(tcp_T_camera=np.eye(4))
    hand = flange_pose(ready) @ reach.flange_T_tcp
    hand[:3, 3] += shift_m
    waypoints = [hand, hand @ _pose((0.0, 0.02, 0.0), (0.0, 0.0, 0.0))]
    sweep = _Sweep(robot, _SilentFeed(), demo, None, summary, None, 10, reach)  # type: ignore[arg-type]
    sweep.run(waypoints, quota=10, appearance_seed=0)
    return robot, summary


def test_a_camera_gone_silent_ends_the_sweep_as_a_counted_failure() -> None:
    ready = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    robot, summary = _silent_sweep(ready, (0.0, 0.0, 0.0))
    assert robot.aborted == ["sweep"]  # the arm is not left sweeping blind
    assert summary.failed_sweeps == 1 and summary.images == 0
    assert "camera silent" in summary.last_failure
    assert all(s.get("posture_rad") == ready.tolist() for s in robot.started)


def test_a_sweep_out_of_reach_is_skipped_without_moving_the_arm() -> None:
    ready = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    robot, summary = _silent_sweep(ready, (1.0, 0.0, 0.0))  # beyond the arm's 0.855 m
    assert robot.started == [] and robot.aborted == []  # planned out: nothing moved
    # Not a failed sweep (those, five in a row, say the arm is stuck): a skipped one.
    assert summary.skipped_sweeps == 1 and summary.failed_sweeps == 0
    assert summary.last_failure == "no two views of the sweep within reach"


def test_a_sweep_keeps_the_views_the_arm_takes_one_after_the_other() -> None:
    ready = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    flange_T_tcp = _pose((0.0, 0.0, 0.1034), (0.0, 0.0, -np.pi / 4))
    reach = Reach(ready, flange_T_tcp, np.eye(4))
    hand = flange_pose(ready) @ flange_T_tcp
    # Rolled about the approach a quarter turn a step: joint 7 turns with the roll, from
    # π/4 to past its 2.90 rad limit, where only the half-turned view is in reach.
    cameras = [hand @ _pose((0, 0, 0), (0, 0, r)) for r in (0.0, 0.6, 1.2, 1.8, 2.4)]
    views, joints = reach.sweep(ready, cameras)
    assert len(views) == len(joints) == len(cameras)
    for view, q in zip(views, joints, strict=True):  # each view with the joints taking it
        assert np.allclose(flange_pose(q) @ flange_T_tcp, view, atol=1e-3)
    assert all(np.allclose(v, c) for v, c in zip(views[:3], cameras[:3], strict=True))
    # 2.4 rad on needs q7 ≈ 3.2: that view is taken half a turn round (the same label).
    assert np.allclose(views[4], cameras[4] @ np.diag([-1.0, -1.0, 1.0, 1.0]))
    far = hand.copy()
    far[:3, 3] += (1.0, 0.0, 0.0)  # beyond the arm's 0.855 m
    assert len(reach.sweep(ready, [hand, far, hand])[0]) == 2  # the one out of reach left out


def test_the_way_between_two_postures_turns_the_wrist_the_way_its_joints_do() -> None:
    ready = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    flange_T_tcp = _pose((0.0, 0.0, 0.1034), (0.0, 0.0, -np.pi / 4))
    reach = Reach(ready, flange_T_tcp, np.eye(4))
    wound = ready.copy()
    wound[6] = 2.8  # joint 7 near its limit, as a stopped sweep leaves it
    path = reach.path(wound, ready)
    assert np.allclose(path[0], flange_pose(wound) @ flange_T_tcp)
    assert np.allclose(path[-1], flange_pose(ready) @ flange_T_tcp)
    # 2.01 rad back in steps of at most PATH_STEP_RAD, each turning the hand back about
    # its approach: never the other way round, through the limit.
    assert len(path) - 1 == math.ceil((2.8 - np.pi / 4) / PATH_STEP_RAD)
    turns = [_turn_about_z(a[:3, :3], b[:3, :3]) for a, b in itertools.pairwise(path)]
    assert all(-PATH_STEP_RAD - 1e-9 <= t < 0.0 for t in turns)
