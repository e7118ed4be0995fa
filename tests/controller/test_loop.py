"""The control loop in-process (sim and mock arms, no zenoh): streamed twists and the
watchdog, rejected commands, skills, safety stops and reflexes."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from controller.daemon.loop import LoopError
from controller.daemon.modes import Mode
from controller.daemon.skills import (
    Skill,
    SkillInput,
    SkillOutput,
    SkillSpecError,
    build_skill,
    register_skill,
)
from controller.protocol import tether_pb2 as pb
from drivers.errors import ControlError
from drivers.mock.arm import MockArm
from drivers.mock.force_torque import MockForceTorque
from tests.controller.loop_harness import Harness, make_loop


@pytest.fixture
def mock() -> Iterator[tuple[Harness, MockForceTorque]]:
    arm = MockArm().connect()
    # Stamped with the arm's clock: the mock arm's time runs ahead of the wall clock.
    sensor = MockForceTorque(
        noise_force_n=0.0, noise_torque_nm=0.0, clock=lambda: arm.read_state().time_s
    ).connect()
    harness = make_loop(arm, sensor)
    yield harness, sensor
    arm.close()


def test_the_loop_starts_holding_and_publishes_state_every_tick(sim: Harness) -> None:
    sim.step(10)
    assert sim.mode is Mode.HOLD
    assert len(sim.states.messages) == 11
    state = sim.last_state()
    assert state.mode == "hold" and state.seq == 11
    assert state.gripper_width_m == 0.04


def test_a_twist_moves_the_robot_until_its_deadline_then_the_watchdog_holds(sim: Harness) -> None:
    start = sim.last_state().position_m.copy()
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1, deadline_ms=20)
    sim.step()
    assert sim.mode is Mode.TWIST
    received = sim.last_state().time_s
    ticks = sim.step_until(lambda: sim.mode is Mode.HOLD)
    (event,) = sim.events("WATCHDOG")
    assert event.details["received_s"] == pytest.approx(received)
    assert event.details["deadline_s"] == pytest.approx(received + 0.020)
    assert 0.0 <= event.details["late_ms"] < 1.0
    assert ticks in (19, 20)  # the first tick at or after the deadline
    sim.step(500)
    moved = sim.last_state().position_m - start
    # It moved along x (at most the 1 mm the twist asked for) and the hold keeps it there.
    assert 0.0001 < moved[0] < 0.0011


def test_stale_twists_are_ignored_within_a_live_stream(sim: Harness) -> None:
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=10)
    sim.step()
    sim.twist([0.0, 0.05, 0, 0, 0, 0], seq=9)  # overtaken: older than the last one
    sim.step(50)
    twist = sim.last_state().ee_twist
    assert twist[0] > 0.01 and abs(twist[1]) < 0.005


@pytest.mark.parametrize("mode", ["teach", "idle"])
def test_twists_are_rejected_outside_hold_and_twist(sim: Harness, mode: str) -> None:
    sim.loop.request_mode(Mode(mode))
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1)
    sim.step()
    assert sim.mode is Mode(mode)
    (event,) = sim.events("REJECTED")
    assert event.details["field"] == "mode"


def test_garbage_commands_are_rejected_and_a_garbled_stop_still_stops(sim: Harness) -> None:
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1)
    sim.step()
    sim.twists.push(b"\xff\xfe\xfd")
    sim.stops.push(b"\xff\xfe\xfd")
    sim.step()
    assert sim.mode is Mode.HOLD
    sources = sorted(e.source for e in sim.events("REJECTED"))
    assert sources == ["cmd/stop", "cmd/twist"]


def test_a_stop_ends_a_skill(sim: Harness) -> None:
    sim.loop.start_skill(build_skill({"type": "hold_at_pose", "id": "h"}))
    sim.step()
    assert sim.mode is Mode.SKILL and sim.last_state().active_skill == "h"
    sim.stops.push(pb.StopCommand(reason="enough").SerializeToString())
    sim.step()
    assert sim.mode is Mode.HOLD
    status = sim.loop.runner.status("h")
    assert status is not None and status["status"] == "aborted"
    assert "enough" in status["message"]


def test_move_to_pose_runs_in_the_loop_and_ends_done(sim: Harness) -> None:
    start = sim.last_state().position_m.copy()
    plan = build_skill({"type": "move_to_pose", "params": {"offset_m": [0.03, -0.02, 0.02]}})
    sim.loop.start_skill(plan)
    sim.step_until(lambda: sim.mode is Mode.HOLD)
    (done,) = sim.events("SKILL_DONE")
    assert done.details["id"] == plan.id
    assert done.details["result"]["final_position_error_m"] < 0.002
    sim.step(300)
    assert np.linalg.norm(sim.last_state().position_m - start - [0.03, -0.02, 0.02]) < 0.002
    assert [e.kind for e in sim.events() if e.kind.startswith("SKILL")] == [
        "SKILL_STARTED",
        "SKILL_DONE",
    ]


def test_a_skill_outside_the_workspace_is_rejected_before_anything_moves(sim: Harness) -> None:
    plan = build_skill({"type": "move_to_pose", "params": {"position_m": [0.3, 0.0, 1.5]}})
    with pytest.raises(SkillSpecError) as error:
        sim.loop.start_skill(plan)
    assert error.value.field == "position_m"
    assert sim.mode is Mode.HOLD
    with pytest.raises(LoopError, match="running"):
        sim.loop.start_skill(build_skill({"type": "hold_at_pose"}))
        sim.loop.start_skill(build_skill({"type": "hold_at_pose"}))


def test_the_force_limit_stops_a_skill_and_holds(mock: tuple[Harness, MockForceTorque]) -> None:
    harness, sensor = mock
    harness.loop.start_skill(build_skill({"type": "hold_at_pose", "id": "pressing"}))
    harness.step()
    sensor.set_wrench([0.0, 0.0, 44.0, 0.0, 0.0, 0.0])
    harness.step(80)  # the filtered force passes 40 N after ~35 ms, then the debounce
    assert harness.mode is Mode.HOLD
    (stop,) = harness.events("SAFETY_STOP")
    assert stop.details["condition"] == "contact_force"
    assert stop.details["skill"] == "pressing"
    (failed,) = harness.events("SKILL_FAILED")
    assert "safety stop" in failed.details["message"]
    harness.step(10)
    assert len(harness.events("SAFETY_STOP")) == 1  # persisting: reported once
    assert "contact_force" in harness.last_state().errors


def test_a_skill_force_limit_below_the_daemons_applies(
    mock: tuple[Harness, MockForceTorque],
) -> None:
    harness, sensor = mock
    harness.loop.start_skill(build_skill({"type": "hold_at_pose", "max_force_n": 10.0}))
    sensor.set_wrench([12.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    harness.step(60)
    assert harness.mode is Mode.HOLD
    assert harness.events("SAFETY_STOP")[0].details["condition"] == "contact_force"


def test_an_impact_spike_does_not_trip_the_force_limit(
    mock: tuple[Harness, MockForceTorque],
) -> None:
    """A knock on a metal stop peaks at 100 N for a few ms; the limit is for pushes that stay."""
    harness, sensor = mock
    harness.loop.start_skill(build_skill({"type": "hold_at_pose", "id": "knock"}))
    harness.step()
    sensor.set_wrench([0.0, 100.0, 0.0, 0.0, 0.0, 0.0])
    harness.step(4)
    sensor.set_wrench([0.0, 5.0, 0.0, 0.0, 0.0, 0.0])
    harness.step(50)
    assert harness.mode is Mode.SKILL
    assert not harness.events("SAFETY_STOP")


def test_a_reflex_stops_the_arm_and_a_mode_request_recovers_it(
    mock: tuple[Harness, MockForceTorque], monkeypatch: pytest.MonkeyPatch
) -> None:
    harness, _ = mock
    arm = harness.loop.arm
    real_read_once = arm.read_once
    calls = {"n": 0}

    def failing_read_once():
        calls["n"] += 1
        if calls["n"] == 1:
            raise ControlError(("joint_velocity_violation",), "test")
        return real_read_once()

    monkeypatch.setattr(arm, "read_once", failing_read_once)
    harness.step()
    assert harness.mode is Mode.STOPPED
    (stop,) = harness.events("SAFETY_STOP")
    assert stop.source == "arm" and stop.details["reasons"] == ["joint_velocity_violation"]
    harness.loop._pacer.period_s = 0.0  # don't wait in the test
    harness.step()
    assert harness.last_state().mode == "stopped"
    harness.twist([0.01, 0, 0, 0, 0, 0], seq=1)
    harness.step()
    assert harness.events("REJECTED")[-1].details["field"] == "mode"
    harness.loop.request_mode(Mode.HOLD)
    harness.step(5)
    assert harness.mode is Mode.HOLD and harness.last_state().mode == "hold"


def test_a_skill_that_raises_fails_alone(sim: Harness) -> None:
    class Broken(Skill):
        type_name = "test_broken"

        @classmethod
        def from_params(cls, params, build):
            return cls()

        def step(self, tick: SkillInput) -> SkillOutput:
            raise ZeroDivisionError("oops")

    register_skill(Broken)
    sim.loop.start_skill(build_skill({"type": "test_broken"}))
    sim.step(2)
    assert sim.mode is Mode.HOLD
    (failed,) = sim.events("SKILL_FAILED")
    assert "ZeroDivisionError" in failed.details["message"]
    sim.step(10)
    assert sim.last_state().mode == "hold"


def test_an_internal_error_in_a_tick_is_reported_and_the_robot_held(
    sim: Harness, monkeypatch: pytest.MonkeyPatch
) -> None:
    loop = sim.loop
    real_publish = loop._publish
    calls = {"n": 0}

    def flaky_publish(tick):
        calls["n"] += 1
        if calls["n"] == 3:
            raise RuntimeError("a bug")
        real_publish(tick)
        if calls["n"] == 10:
            loop.request_stop()

    monkeypatch.setattr(loop, "_publish", flaky_publish)
    sim.twist([0.02, 0, 0, 0, 0, 0], seq=1)
    loop.run()  # returns after the stop request, having held through the error
    (event,) = [e for e in sim.events("SAFETY_STOP") if e.source == "daemon"]
    assert "a bug" in event.message
    assert loop.mode is Mode.HOLD and not loop.running


def test_a_silent_ft_sensor_holds_a_moving_arm_and_refuses_motion_until_it_resumes() -> None:
    """F/T samples stop coming (the sensor's box unplugged, its stream stalled): with the
    force limit blind, a moving arm holds at once (at 20 ms of silence, within the 50 ms
    that docs/architecture.md allows) and nothing is let move it until samples resume."""
    arm = MockArm().connect()
    frozen: list[float] = []  # a time here freezes the sensor's samples at it

    def clock() -> float:
        return frozen[0] if frozen else arm.read_state().time_s

    sensor = MockForceTorque(noise_force_n=0.0, noise_torque_nm=0.0, clock=clock).connect()
    harness = make_loop(arm, sensor)
    try:
        harness.step(5)
        for seq in range(1, 11):
            harness.twist([0.02, 0, 0, 0, 0, 0], seq=seq)
            harness.step()
        assert harness.mode is Mode.TWIST
        frozen.append(arm.read_state().time_s)
        for seq in range(11, 61):  # the client streams on through the silence
            harness.twist([0.02, 0, 0, 0, 0, 0], seq=seq)
            harness.step()
        assert harness.mode is Mode.HOLD
        messages = [e.message for e in harness.events()]
        assert "F/T sensor silent: the force limit is blind" in messages
        assert any("safety stop: F/T sensor silent" in m for m in messages)
        refused = [
            e for e in harness.events("REJECTED") if e.details.get("field") == "force_torque"
        ]
        assert refused, "twists during the silence are refused, by name"
        with pytest.raises(LoopError, match="F/T sensor silent"):
            harness.loop.start_skill(build_skill({"type": "hold_at_pose"}))
        frozen.clear()
        harness.step(2)
        assert "F/T samples resumed" in [e.message for e in harness.events()]
        harness.twist([0.02, 0, 0, 0, 0, 0], seq=100)
        harness.step()
        assert harness.mode is Mode.TWIST
    finally:
        arm.close()


def test_a_skill_s_own_posture_steers_the_arm_s_redundancy_and_not_the_hand(sim: Harness) -> None:
    sim.step(5)
    start = sim.last_state()
    posture = np.array(start.q)
    posture[2] += 0.4  # the elbow swung
    spec = {"type": "hold_at_pose", "posture_rad": posture.tolist(), "timeout_s": 2.0}
    sim.loop.start_skill(build_skill(spec))
    sim.step(1500)
    now = sim.last_state()
    # Toward it along the self-motion (which cannot reach it: it holds another hand pose).
    assert now.q[2] - start.q[2] > 0.05
    assert np.linalg.norm(np.array(now.q) - posture) < 0.4 - 0.03
    assert np.linalg.norm(now.position_m - start.position_m) < 0.003  # the hand held still
    # Without one, the arm keeps the posture it settled in.
    sim.loop.abort_skill(None)
    settled = np.array(sim.last_state().q)
    sim.loop.start_skill(build_skill({"type": "hold_at_pose", "timeout_s": 2.0}))
    sim.step(1500)
    assert np.linalg.norm(np.array(sim.last_state().q) - settled) > 0.1  # back toward the start


def test_a_posture_outside_the_joint_limits_or_of_six_joints_is_refused_naming_it(
    sim: Harness,
) -> None:
    sim.step(5)
    q = list(sim.last_state().q)
    with pytest.raises(LoopError) as outside:
        sim.loop.start_skill(build_skill({"type": "hold_at_pose", "posture_rad": [4.0, *q[1:]]}))
    assert outside.value.field == "posture_rad" and "joint 1 at 4.000 rad" in str(outside.value)
    with pytest.raises(SkillSpecError) as short:
        build_skill({"type": "hold_at_pose", "posture_rad": q[:6]})
    assert short.value.field.startswith("posture_rad")
    assert sim.mode is Mode.HOLD


def test_what_is_told_after_a_resync_carries_the_new_worlds_time(
    mock: tuple[Harness, MockForceTorque],
) -> None:
    """A backend that resets its world puts the device clock back: the resync's hold and
    the mode asked for next are stamped on the new clock, not the old world's last tick."""
    harness, _ = mock
    harness.step(100)
    assert harness.loop.now_s > 0.09
    harness.loop.arm._time = 0.0  # type: ignore[attr-defined]  # the world reset its clock
    harness.loop.resync("world reset")
    harness.loop.request_mode(Mode.TEACH)
    told = harness.events("MODE_CHANGED")[-2:]
    assert [e.message for e in told] == ["hold -> hold (world reset)", "hold -> teach (requested)"]
    assert [e.time_s for e in told] == [0.0, 0.0]
