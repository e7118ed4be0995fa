"""``hold_at_pose``: hold a pose under Cartesian impedance, for a while or until aborted.

The pose (the pose keys of ``skills.params``; default: where the robot is at the start) must
be near the start (``MAX_JUMP_M``, ``MAX_JUMP_RAD``): a hold never jumps. Use ``move_to_pose``
to get somewhere first.

Params (``HoldAtPoseParams``): the pose and gain keys of ``skills.params`` and::

    duration_s        DONE after this long (default: hold until aborted or timed out)
    max_deviation_m   FAIL when pushed farther than this from the pose (default: never)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from pydantic import Field

from controller.daemon.skills import params as p
from controller.daemon.skills.base import (
    Pose,
    Skill,
    SkillBuilder,
    SkillInput,
    SkillLimits,
    SkillOutput,
    SkillSpecError,
    SkillStatus,
)
from controller.laws.pose_error import rotation_error
from drivers.schema import Finite, limits, validate

#: Farthest a hold target may be from the start pose [m], [rad].
MAX_JUMP_M = 0.03
MAX_JUMP_RAD = 0.2


class HoldAtPoseParams(p.PoseParams, p.GainParams):
    duration_s: Annotated[Finite, limits(0.0, 24 * 3600.0, "s")] | None = Field(
        None, description="DONE after this long; default: until aborted or timed out"
    )
    max_deviation_m: Annotated[Finite, limits(1e-4, 1.0, "m")] | None = Field(
        None, description="FAIL when pushed farther than this from the pose"
    )


class HoldAtPose(Skill):
    type_name = "hold_at_pose"

    def __init__(self, params: HoldAtPoseParams) -> None:
        self.pose = p.PoseSpec.of(params)
        self.duration = params.duration_s
        self.max_deviation = params.max_deviation_m
        self.gains = params.gains()

    @classmethod
    def from_params(cls, params: Mapping[str, Any], build: SkillBuilder) -> Skill:
        return cls(validate(HoldAtPoseParams, params, SkillSpecError))

    def start(self, first: SkillInput, limits: SkillLimits) -> None:
        start = first.state.ee_pose
        self.target = self.pose.resolve(start)
        key = "position_m" if self.pose.position_m is not None else "offset_m"
        limits.check_position(key, self.target[:3, 3])
        jump = float(np.linalg.norm(self.target[:3, 3] - start[:3, 3]))
        if jump > MAX_JUMP_M:
            raise SkillSpecError(
                key,
                f"{jump * 1e3:.0f} mm from the robot; a hold moves at most "
                f"{MAX_JUMP_M * 1e3:.0f} mm (use move_to_pose)",
            )
        turn = float(np.linalg.norm(rotation_error(self.target[:3, :3], start[:3, :3])))
        if turn > MAX_JUMP_RAD:
            raise SkillSpecError(
                "orientation", f"{turn:.2f} rad from the robot; a hold turns at most {MAX_JUMP_RAD}"
            )
        self.max_seen = 0.0

    def step(self, tick: SkillInput) -> SkillOutput:
        command = Pose(self.target, None, None, self.gains)
        deviation = float(np.linalg.norm(tick.state.ee_pose[:3, 3] - self.target[:3, 3]))
        self.max_seen = max(self.max_seen, deviation)
        if self.max_deviation is not None and deviation > self.max_deviation:
            return SkillOutput(
                command,
                SkillStatus.FAILED,
                message=f"pushed {deviation * 1e3:.1f} mm away "
                f"(limit {self.max_deviation * 1e3:.1f} mm)",
                result=self._result(tick, deviation),
            )
        if self.duration is not None and tick.time_s >= self.duration:
            return SkillOutput(command, SkillStatus.DONE, result=self._result(tick, deviation))
        return SkillOutput(command)

    def _result(self, tick: SkillInput, deviation: float) -> dict[str, Any]:
        return {
            "position_m": tick.state.ee_pose[:3, 3].tolist(),
            "deviation_m": deviation,
            "max_deviation_seen_m": self.max_seen,
            "elapsed_s": tick.time_s,
        }

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.type_name}
        if hasattr(self, "target"):
            out["target_position_m"] = self.target[:3, 3].tolist()
        return out
