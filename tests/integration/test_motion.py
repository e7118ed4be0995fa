"""Moving the robot through the daemon: twist streams, the watchdog, skills, the gripper."""

from __future__ import annotations

import time

import numpy as np
import pytest
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from controller.client import SkillFailedError, TetherClient
from controller.streams import Stream
from sim.plugin.client import SimClient
from tests.integration.conftest import servo_to, settle, stream_twist, wait_event, wait_for


def test_a_twist_stream_moves_the_end_effector_5_cm_within_2_mm(robot: TetherClient) -> None:
    start = settle(robot).position_m.copy()
    goal = start + np.array([0.05, 0.0, 0.0])
    servo_to(robot, goal, 2e-4, 10.0)
    # The stream has stopped: the watchdog holds the robot where it got to.
    wait_for(lambda: robot.state().mode == "hold", 5.0, "hold after the stream")
    final = settle(robot).position_m
    assert np.linalg.norm(final - goal) < 0.002
    assert abs(np.linalg.norm(final - start) - 0.05) < 0.002


def test_the_watchdog_holds_within_one_tick_after_the_deadline(robot: TetherClient) -> None:
    with robot.events() as events, robot.subscribe_state(capacity=20_000) as states:
        stream_twist(robot, [0.0, 0.02, 0.0, 0.0, 0.0, 0.0], seconds=0.3)
        event = wait_event(events, lambda e: e.kind == "WATCHDOG", timeout_s=5.0)
        time.sleep(0.05)
        trace = [(s.time_s, s.mode) for s in states.drain()]
    d = event.details
    # The deadline counts from the last twist's stamp: 100 ms less the time it took to arrive.
    assert 0.080 < d["deadline_s"] - d["received_s"] <= 0.100 + 1e-9
    # The hold began on the first tick at or after the deadline: within one tick of it.
    assert d["previous_tick_s"] < d["deadline_s"] <= d["tripped_s"]
    assert d["tripped_s"] - d["deadline_s"] < 0.001 + 1e-9
    # The published state agrees: twist before the deadline, hold from the trip on.
    assert any(mode == "twist" for _, mode in trace)
    assert all(mode == "twist" for t, mode in trace if d["received_s"] <= t < d["deadline_s"])
    after = [mode for t, mode in trace if t >= d["tripped_s"] - 1e-9]
    assert after and set(after) == {"hold"}


def test_the_robot_comes_to_rest_after_the_watchdog(robot: TetherClient) -> None:
    stream_twist(robot, [0.03, 0.0, 0.0, 0.0, 0.0, 0.0], seconds=0.5)
    wait_for(lambda: robot.state().mode == "hold", 5.0)
    rest = settle(robot)
    time.sleep(0.3)
    assert np.linalg.norm(robot.state().position_m - rest.position_m) < 5e-4


def test_move_to_pose_reaches_its_target(robot: TetherClient) -> None:
    start = robot.state().position_m.copy()
    result = robot.run_skill(
        {
            "type": "move_to_pose",
            "params": {"offset_m": [0.0, 0.05, -0.03], "max_speed_m_per_s": 0.15},
        },
        timeout_s=10.0,
    )
    assert result.status == "done"
    assert result.result["final_position_error_m"] < 0.002
    target = start + np.array([0.0, 0.05, -0.03])
    assert np.allclose(result.result["target_position_m"], target, atol=1e-6)
    assert np.linalg.norm(settle(robot).position_m - target) < 0.002
    assert robot.state().mode == "hold"


def test_hold_at_pose_ends_after_its_duration(robot: TetherClient) -> None:
    result = robot.run_skill({"type": "hold_at_pose", "params": {"duration_s": 0.2}}, timeout_s=5)
    assert result.status == "done" and result.result["elapsed_s"] >= 0.2


def test_a_skill_can_be_aborted_and_its_status_queried(robot: TetherClient) -> None:
    skill_id = robot.start_skill({"type": "hold_at_pose", "id": "wait-forever"})
    assert robot.skill_status(skill_id).status == "running"
    assert robot.state().active_skill == "wait-forever"
    robot.abort_skill(skill_id)
    status = robot.skill_status(skill_id)
    assert status.status == "aborted"
    with pytest.raises(SkillFailedError, match="timed out"):
        robot.run_skill({"type": "hold_at_pose", "timeout_s": 0.1}, timeout_s=5)


def test_modes_switch_on_request(robot: TetherClient) -> None:
    for mode in ("teach", "idle", "twist", "hold"):
        assert robot.set_mode(mode) == mode
        expected = {mode, "hold"}
        wait_for(lambda: robot.state().mode in expected, 5.0)  # noqa: B023 - used at once
    # Twist mode without a stream falls back to hold once the default deadline passes.
    robot.set_mode("twist")
    wait_for(lambda: robot.state().mode == "hold", 5.0, "twist without commands -> hold")


def test_the_gripper_moves_and_reports_its_width(robot: TetherClient) -> None:
    assert robot.gripper_move(0.02, 0.1)
    wait_for(lambda: abs(robot.state().gripper_width_m - 0.02) < 0.003, 5.0, "width in state")
    assert robot.gripper_move(0.08, 0.1)


def test_the_camera_publishes_color_depth_and_calibration(robot: TetherClient) -> None:
    keys = robot.keys
    streams = {
        stream: Stream(robot.session, keys.camera("wrist", stream), lambda b, n: b, 4)
        for stream in ("color", "depth", "info")
    }
    try:
        color = RawImage.FromString(streams["color"].fresh(10.0))
        depth = RawImage.FromString(streams["depth"].fresh(10.0))
        info = CameraCalibration.FromString(streams["info"].fresh(10.0))
    finally:
        for s in streams.values():
            s.close()
    assert (color.encoding, color.width, color.height) == ("rgb8", 320, 240)
    assert len(color.data) == 320 * 240 * 3
    assert depth.encoding == "16UC1" and len(depth.data) == 320 * 240 * 2
    assert info.width == 320 and len(info.K) == 9 and info.K[0] > 0


def test_info_and_the_sim_services_answer(robot: TetherClient, sim: SimClient) -> None:
    info = robot.info()
    assert info.robot == "panda" and info.protocol == "tether.v1"
    assert info.backends["arm"] == "sim" and info.backend_info["scene"] == "empty"
    assert {"hold_at_pose", "move_to_pose"} <= set(info.skills)
    assert "pytest" in info.clients
    assert {"sim/reset", "world/reset", "record/fetch"} <= set(info.services)
    truth = sim.ground_truth()
    assert truth.scene == "empty" and truth.time_s > 0 and not truth.is_open
    time.sleep(0.3)  # the fixture's reset was just now: let the clock run past the next one's
    before = robot.state().time_s
    sim.reset(seed=1)
    assert robot.state().time_s < before  # the sim clock started over
    stats = robot.stats()
    assert stats.ticks > 0 and stats.peak_rss_mb > 0 and stats.period_us.HasField("p99")


def test_a_world_reset_is_the_backends_own(robot: TetherClient) -> None:
    time.sleep(0.3)
    before = robot.state().time_s
    reply = robot.reset_world("the test put it back")
    assert "reset" in reply.how and reply.state_seq > 0
    assert robot.state().time_s < before  # the sim did it: its clock started over


def test_a_reset_names_the_last_state_of_the_old_world(robot: TetherClient, sim: SimClient) -> None:
    time.sleep(0.2)  # let the sim clock run past where a reset puts it
    with robot.subscribe_state() as states:
        states.fresh()
        answer = sim.reset(seed=1)
        after = robot.state()
        time.sleep(0.05)  # the old world's last states may still be on their way
        seen = states.drain()
    assert after.seq > answer.state_seq > 0
    old = [s.time_s for s in seen if s.seq <= answer.state_seq]
    new = [s.time_s for s in seen if s.seq > answer.state_seq]
    assert old and new
    assert min(old) > max(new)  # the sim clock started over exactly after state_seq
