"""``track_trajectory``: follow timed Cartesian poses under the Cartesian impedance, with an
optional feed-forward wrench (the DMP and geometric baselines of RA-L Sec. VII).

The trajectory is given relative to where it was planned (``positions`` are absolute base-
frame positions; the skill refuses to start more than ``max_start_offset_m`` away from the
first one). DONE once the last pose has been held for ``hold_s``. Tracking is never judged
here: a baseline succeeds or fails by what the mechanism does.

Params (``TrackTrajectoryParams``): the gain keys of ``skills.params`` and::

    times_s, positions, quaternions   the trajectory (rows of 3 and 4 numbers, xyzw)
    wrenches                          optional rows of 6 [N, Nm] to exert, base frame
    hold_s                            hold the end this long (default 1.0)
    max_start_offset_m                default 0.02
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np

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
from controller.trajectory import TrajectoryDoc
from drivers.schema import Finite, limits, validate


class TrackTrajectoryParams(TrajectoryDoc, p.GainParams):
    hold_s: Annotated[Finite, limits(0.0, 600.0, "s", "hold the end this long")] = 1.0
    max_start_offset_m: Annotated[Finite, limits(0.0, 0.5, "m")] = 0.02


class TrackTrajectory(Skill):
    type_name = "track_trajectory"

    def __init__(self, params: TrackTrajectoryParams) -> None:
        self.trajectory = params.trajectory()
        self.hold_s = params.hold_s
        self.max_start_offset = params.max_start_offset_m
        self.gains = params.gains()

    @classmethod
    def from_params(cls, params: Mapping[str, Any], build: SkillBuilder) -> Skill:
        return cls(validate(TrackTrajectoryParams, params, SkillSpecError))

    def start(self, first: SkillInput, limits: SkillLimits) -> None:
        offset = float(np.linalg.norm(first.state.ee_pose[:3, 3] - self.trajectory.positions[0]))
        if offset > self.max_start_offset:
            raise SkillSpecError(
                "positions",
                f"starts {offset * 1e3:.0f} mm away (limit {self.max_start_offset:.3f} m)",
            )
        for i in (0, len(self.trajectory.positions) // 2, len(self.trajectory.positions) - 1):
            limits.check_position("positions", self.trajectory.positions[i])
        self.max_error = 0.0

    def step(self, tick: SkillInput) -> SkillOutput:
        t = tick.time_s
        traj = self.trajectory
        twist = np.concatenate([traj.velocity(t), np.zeros(3)])
        wrench = None if traj.wrenches is None else traj.wrenches[traj.index(t)]
        command = Pose(traj.pose(t), twist, wrench, self.gains)
        error = float(np.linalg.norm(tick.state.ee_pose[:3, 3] - traj.positions[traj.index(t)]))
        self.max_error = max(self.max_error, error)
        if t >= traj.duration_s + self.hold_s:
            result = {
                "max_tracking_error_m": self.max_error,
                "duration_s": traj.duration_s,
                "elapsed_s": t,
            }
            return SkillOutput(command, SkillStatus.DONE, result=result)
        return SkillOutput(command)

    def describe(self) -> dict[str, Any]:
        return {"type": self.type_name, "duration_s": self.trajectory.duration_s}
