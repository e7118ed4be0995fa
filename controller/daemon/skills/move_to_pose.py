"""``move_to_pose``: a straight-line move to a target pose under Cartesian impedance.

The reference follows a minimum-jerk profile from the start pose to the target (position on a
line, orientation about one axis), at most ``max_speed_m_per_s`` / ``max_angular_speed_rad_per_s``
at its peak. The daemon's Cartesian impedance tracks the reference with the profile's velocity
as feed-forward. The skill is DONE once the profile has ended and the end effector is within
tolerance of the target and nearly still; it FAILS if the tracking error grows past
``max_tracking_error_m`` (the motion is blocked) or the end effector does not settle within
``settle_time_s`` after the profile.

Params (``MoveToPoseParams``): the pose and gain keys of ``skills.params`` and::

    max_speed_m_per_s            peak linear speed (default 0.1)
    max_angular_speed_rad_per_s  peak angular speed (default 0.5)
    position_tolerance_m         default 0.002
    rotation_tolerance_rad       default 0.02
    settle_time_s                default 2.0
    max_tracking_error_m         default 0.05
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from numpy.typing import NDArray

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
from drivers.spatial import so3_exp

#: End-effector speed [m/s] below which a finished move counts as settled.
SETTLED_SPEED_M_PER_S = 0.01
#: Minimum-jerk peak speed over mean speed.
_MINJERK_PEAK = 1.875


def min_jerk(tau: float) -> tuple[float, float]:
    """(s, ds/dτ) of the minimum-jerk profile at normalised time τ in [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    t2 = tau * tau
    return t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2)


class MoveToPoseParams(p.PoseParams, p.GainParams):
    max_speed_m_per_s: Annotated[Finite, limits(1e-4, 2.0, "m/s", "peak linear speed")] = 0.1
    max_angular_speed_rad_per_s: Annotated[
        Finite, limits(1e-4, 3.0, "rad/s", "peak angular speed")
    ] = 0.5
    position_tolerance_m: Annotated[Finite, limits(1e-5, 0.1, "m")] = 0.002
    rotation_tolerance_rad: Annotated[Finite, limits(1e-4, 1.0, "rad")] = 0.02
    settle_time_s: Annotated[Finite, limits(0.0, 60.0, "s", "to settle after the profile")] = 2.0
    max_tracking_error_m: Annotated[Finite, limits(1e-3, 1.0, "m", "FAIL beyond it")] = 0.05


class MoveToPose(Skill):
    type_name = "move_to_pose"

    def __init__(self, params: MoveToPoseParams) -> None:
        self.pose = p.PoseSpec.of(params)
        self.max_speed = params.max_speed_m_per_s
        self.max_angular_speed = params.max_angular_speed_rad_per_s
        self.position_tolerance = params.position_tolerance_m
        self.rotation_tolerance = params.rotation_tolerance_rad
        self.settle_time = params.settle_time_s
        self.max_tracking_error = params.max_tracking_error_m
        self.gains = params.gains()

    @classmethod
    def from_params(cls, params: Mapping[str, Any], build: SkillBuilder) -> Skill:
        return cls(validate(MoveToPoseParams, params, SkillSpecError))

    def start(self, first: SkillInput, limits: SkillLimits) -> None:
        start = first.state.ee_pose
        self.target = self.pose.resolve(start)
        key = "position_m" if self.pose.position_m is not None else "offset_m"
        limits.check_position(key, self.target[:3, 3])
        if self.max_speed > limits.max_linear_speed_m_per_s:
            raise SkillSpecError(
                "max_speed_m_per_s",
                f"{self.max_speed:g} above the daemon's {limits.max_linear_speed_m_per_s:g} m/s",
            )
        if self.max_angular_speed > limits.max_angular_speed_rad_per_s:
            raise SkillSpecError(
                "max_angular_speed_rad_per_s",
                f"{self.max_angular_speed:g} above the daemon's "
                f"{limits.max_angular_speed_rad_per_s:g} rad/s",
            )
        self.start_position = start[:3, 3].copy()
        self.start_rotation = start[:3, :3].copy()
        self.delta = self.target[:3, 3] - self.start_position
        self.rotvec = rotation_error(self.target[:3, :3], self.start_rotation)
        distance = float(np.linalg.norm(self.delta))
        angle = float(np.linalg.norm(self.rotvec))
        self.duration = max(
            _MINJERK_PEAK * distance / self.max_speed,
            _MINJERK_PEAK * angle / self.max_angular_speed,
            0.05,
        )
        self.reference = start.copy()
        self.twist = np.zeros(6)
        self.squared_error_sum = 0.0
        self.max_error = 0.0
        self.ticks = 0

    def step(self, tick: SkillInput) -> SkillOutput:
        s, ds = min_jerk(tick.time_s / self.duration)
        ref = self.reference
        ref[:3, 3] = self.start_position + s * self.delta
        ref[:3, :3] = so3_exp(s * self.rotvec) @ self.start_rotation
        rate = ds / self.duration
        self.twist[:3] = rate * self.delta
        self.twist[3:] = rate * self.rotvec
        ee = tick.state.ee_pose
        error = float(np.linalg.norm(ee[:3, 3] - ref[:3, 3]))
        self.squared_error_sum += error * error
        self.max_error = max(self.max_error, error)
        self.ticks += 1
        command = Pose(ref, self.twist, None, self.gains)
        if error > self.max_tracking_error:
            return SkillOutput(
                command,
                SkillStatus.FAILED,
                message=f"blocked: {error * 1e3:.1f} mm behind the reference "
                f"(limit {self.max_tracking_error * 1e3:.0f} mm)",
                result=self._result(tick, ee),
            )
        if tick.time_s < self.duration:
            return SkillOutput(command)
        position_error = float(np.linalg.norm(ee[:3, 3] - self.target[:3, 3]))
        rotation_err = float(np.linalg.norm(rotation_error(self.target[:3, :3], ee[:3, :3])))
        speed = float(np.linalg.norm(tick.ee_twist[:3]))
        if (
            position_error <= self.position_tolerance
            and rotation_err <= self.rotation_tolerance
            and speed <= SETTLED_SPEED_M_PER_S
        ):
            return SkillOutput(command, SkillStatus.DONE, result=self._result(tick, ee))
        if tick.time_s > self.duration + self.settle_time:
            return SkillOutput(
                command,
                SkillStatus.FAILED,
                message=f"did not settle: {position_error * 1e3:.1f} mm, {rotation_err:.3f} rad "
                "from the target",
                result=self._result(tick, ee),
            )
        return SkillOutput(command)

    def _result(self, tick: SkillInput, ee: NDArray[np.float64]) -> dict[str, Any]:
        rms = math.sqrt(self.squared_error_sum / max(self.ticks, 1))
        return {
            "position_m": ee[:3, 3].tolist(),
            "target_position_m": self.target[:3, 3].tolist(),
            "final_position_error_m": float(np.linalg.norm(ee[:3, 3] - self.target[:3, 3])),
            "final_rotation_error_rad": float(
                np.linalg.norm(rotation_error(self.target[:3, :3], ee[:3, :3]))
            ),
            "tracking_error_m": {"rms": rms, "max": self.max_error},
            "profile_s": self.duration,
            "elapsed_s": tick.time_s,
        }

    def describe(self) -> dict[str, Any]:
        out: dict[str, Any] = {"type": self.type_name}
        if hasattr(self, "target"):
            out["target_position_m"] = self.target[:3, 3].tolist()
            out["profile_s"] = self.duration
        return out
