"""The collector's own geometry: the sweeps' pace, the wrist's range, and pairing a frame with
the state of its exposure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller.streams import RobotState
from drivers.spatial import so3_exp
from vision.collect import (
    MAX_STATE_GAP_S,
    MIN_LEG_S,
    SWEEP_ANGULAR_SPEED_RAD_PER_S,
    SWEEP_SPEED_M_PER_S,
    WRIST_RANGE_RAD,
    _StateHistory,
    _turn_about_z,
    sweep_spec,
    within_wrist_range,
)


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
    history = _StateHistory()
    history.extend(_state(t, x=t) for t in np.arange(0.0, 1.0, 0.01))
    pose = history.at(0.503)
    assert pose is not None and pose[0, 3] == pytest.approx(0.50)
    assert history.at(1.0 + 2 * MAX_STATE_GAP_S) is None  # after the last state: no pose
    assert _StateHistory().at(0.5) is None
