"""Skills as data: the registry checks descriptions, the runner contains failures, and the
built-in skills' maths holds."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from controller.daemon.skills import (
    Skill,
    SkillBuilder,
    SkillEvent,
    SkillInput,
    SkillLimits,
    SkillOutput,
    SkillSpecError,
    SkillStatus,
    Twist,
    Wrench,
    build_skill,
    register_skill,
    registry,
    skill_types,
)
from controller.daemon.skills.move_to_pose import min_jerk
from controller.daemon.skills.params import PoseSpec
from controller.daemon.skills.runner import SkillRunner
from controller.laws import ModelTerms
from drivers.arm import ArmState

LIMITS = SkillLimits(np.array([0.0, -1.0, 0.0]), np.array([1.0, 1.0, 1.0]), 0.5, 1.5)


def _input(
    time_s: float = 0.0, position: tuple[float, float, float] = (0.4, 0.0, 0.4)
) -> SkillInput:
    pose = np.eye(4)
    pose[:3, 3] = position
    state = ArmState(time_s, np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(7), pose)
    return SkillInput(
        state,
        ModelTerms(np.zeros((6, 7)), np.zeros(7)),
        np.zeros(6),
        np.zeros(6),
        0.04,
        0.001,
        time_s,
    )


def test_the_built_in_skills_are_registered() -> None:
    assert {"hold_at_pose", "move_to_pose"} <= set(skill_types())


@pytest.mark.parametrize(
    ("spec", "field"),
    [
        ("move_to_pose", "skill"),
        ({}, "type"),
        ({"type": "teleport"}, "type"),
        ({"type": "move_to_pose", "colour": "red"}, "colour"),
        ({"type": "move_to_pose", "id": "has space"}, "id"),
        ({"type": "move_to_pose", "timeout_s": 0}, "timeout_s"),
        ({"type": "move_to_pose", "max_force_n": math.nan}, "max_force_n"),
        ({"type": "move_to_pose", "params": []}, "params"),
        ({"type": "move_to_pose", "params": {"offset_m": [0, 0]}}, "params.offset_m"),
        (
            {"type": "move_to_pose", "params": {"offset_m": [0, 0, 0], "position_m": [0, 0, 0]}},
            "params.offset_m",
        ),
        (
            {"type": "move_to_pose", "params": {"quaternion_xyzw": [0, 0, 0, 2]}},
            "params.quaternion_xyzw[3]",
        ),
        (
            {"type": "move_to_pose", "params": {"quaternion_xyzw": [0, 0, 0.5, 0.5]}},
            "params.quaternion_xyzw",
        ),
        ({"type": "move_to_pose", "params": {"max_speed_m_per_s": -1}}, "params.max_speed_m_per_s"),
        (
            {"type": "move_to_pose", "params": {"stiffness_n_per_m": 1e6}},
            "params.stiffness_n_per_m",
        ),
        ({"type": "hold_at_pose", "params": {"duration_s": "long"}}, "params.duration_s"),
    ],
)
def test_bad_descriptions_are_rejected_naming_the_field(spec: object, field: str) -> None:
    with pytest.raises(SkillSpecError) as error:
        build_skill(spec)
    assert error.value.field == field


def test_a_description_keeps_its_run_settings() -> None:
    plan = build_skill(
        {"type": "hold_at_pose", "id": "wait", "timeout_s": 3, "max_force_n": 12, "params": {}}
    )
    assert (plan.id, plan.type_name, plan.timeout_s, plan.max_force_n) == (
        "wait",
        "hold_at_pose",
        3.0,
        12.0,
    )
    assert build_skill({"type": "hold_at_pose"}).id.startswith("hold_at_pose-")


@given(st.floats(0.0, 1.0))
def test_the_minimum_jerk_profile_runs_from_0_to_1_without_going_back(tau: float) -> None:
    s, ds = min_jerk(tau)
    assert -1e-12 <= s <= 1.0 + 1e-12 and ds >= -1e-12
    s2, _ = min_jerk(min(tau + 1e-3, 1.0))
    assert s2 >= s - 1e-12
    assert min_jerk(0.0) == (0.0, 0.0) and min_jerk(1.0)[0] == pytest.approx(1.0)
    # Its peak speed is 1.875 times the mean, at the middle.
    assert min_jerk(0.5)[1] == pytest.approx(1.875)


def test_ds_is_the_derivative_of_s() -> None:
    for tau in np.linspace(0.05, 0.95, 19):
        h = 1e-6
        numeric = (min_jerk(tau + h)[0] - min_jerk(tau - h)[0]) / (2 * h)
        assert numeric == pytest.approx(min_jerk(tau)[1], rel=1e-5)


def test_poses_resolve_against_the_start() -> None:
    start = np.eye(4)
    start[:3, 3] = [0.4, 0.1, 0.3]
    assert np.allclose(
        PoseSpec.parse({"offset_m": [0.0, 0.0, -0.1]}).resolve(start)[:3, 3], [0.4, 0.1, 0.2]
    )
    absolute = PoseSpec.parse({"position_m": [0.5, 0.0, 0.2], "rpy_rad": [math.pi, 0.0, 0.0]})
    target = absolute.resolve(start)
    assert np.allclose(target[:3, 3], [0.5, 0.0, 0.2])
    assert np.allclose(target[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_move_to_pose_checks_its_target_against_the_workspace_at_start() -> None:
    plan = build_skill({"type": "move_to_pose", "params": {"offset_m": [0.0, 0.0, 0.7]}})
    with pytest.raises(SkillSpecError) as error:
        plan.skill.start(_input(), LIMITS)
    assert error.value.field == "offset_m"
    fast = build_skill(
        {"type": "move_to_pose", "params": {"offset_m": [0, 0, 0.1], "max_speed_m_per_s": 1.0}}
    )
    with pytest.raises(SkillSpecError, match="above the daemon"):
        fast.skill.start(_input(), LIMITS)


class _Pusher(Skill):
    """A skill of the kind the RA-L issue adds: a wrench out, an event, done after a while."""

    type_name = "test_pusher"

    def __init__(self, force_n: float, child: Skill | None) -> None:
        self.force_n = force_n
        self.child = child

    @classmethod
    def from_params(cls, params: Mapping[str, Any], build: SkillBuilder) -> Skill:
        child = build(params["then"]) if "then" in params else None
        return cls(float(params.get("force_n", 1.0)), child)

    def step(self, tick: SkillInput) -> SkillOutput:
        if tick.time_s >= 0.002:
            return SkillOutput(Twist(np.zeros(6)), SkillStatus.DONE, result={"pushed": True})
        return SkillOutput(
            Wrench(np.array([0.0, 0.0, -self.force_n, 0.0, 0.0, 0.0])),
            events=(SkillEvent("contact", "touched", {"n": 1}),),
        )


def test_a_registered_skill_builds_its_children_and_runs() -> None:
    register_skill(_Pusher)
    plan = build_skill(
        {"type": "test_pusher", "params": {"force_n": 3.0, "then": {"type": "hold_at_pose"}}}
    )
    assert isinstance(plan.skill, _Pusher) and plan.skill.child is not None
    runner = SkillRunner()
    runner.start(plan, _input(), LIMITS, 10.0)
    first = runner.step(_input(0.0))
    assert isinstance(first.command, Wrench) and first.command.wrench[2] == -3.0
    assert first.events[0].kind == "contact"
    assert runner.step(_input(0.002)).status is SkillStatus.DONE
    record = runner.finish(SkillStatus.DONE, 10.002, "", {"pushed": True})
    assert record is not None and record.status is SkillStatus.DONE
    assert runner.status(plan.id)["result"] == {"pushed": True}  # type: ignore[index]
    with pytest.raises(SkillSpecError, match="child"):
        build_skill({"type": "test_pusher", "params": {"then": {"no_type": 1}}})


class _Nan(Skill):
    type_name = "test_nan"

    @classmethod
    def from_params(cls, params: Mapping[str, Any], build: SkillBuilder) -> Skill:
        return cls()

    def step(self, tick: SkillInput) -> SkillOutput:
        return SkillOutput(Wrench(np.full(6, math.nan)))


def test_the_runner_fails_bad_commands_and_timeouts() -> None:
    register_skill(_Nan)
    runner = SkillRunner()
    runner.start(build_skill({"type": "test_nan"}), _input(), LIMITS, 0.0)
    out = runner.step(_input())
    assert out.status is SkillStatus.FAILED and "not finite" in out.message
    runner.finish(SkillStatus.FAILED, 0.0)
    runner.start(build_skill({"type": "hold_at_pose", "timeout_s": 0.5}), _input(), LIMITS, 0.0)
    assert runner.step(_input(0.4)).status is SkillStatus.RUNNING
    late = runner.step(_input(0.6))
    assert late.status is SkillStatus.FAILED and "timed out" in late.message


def test_no_test_skill_type_outlives_its_test() -> None:
    """The tests above registered skill types of their own; none is left (this runs last)."""
    assert not [
        name for name, cls in registry._registered.items() if cls.__module__.startswith("tests.")
    ]
