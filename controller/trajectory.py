"""A Cartesian trajectory as data: timed poses with an optional feed-forward wrench.

The baselines (DMPs, geometric models) hand one of these to the daemon, which tracks it
with the Cartesian impedance law. It is resampled at the loop period when built, so a tick
only indexes arrays. Its documents' quaternions are (x, y, z, w), the project's order
(``drivers/spatial.py``) and scipy's ``Rotation``'s, which converts them here, off the loop.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, model_validator
from scipy.spatial.transform import Rotation, Slerp

from drivers.schema import Finite, Model, validate
from drivers.spec_error import SpecError

_Rows3 = list[Annotated[list[Finite], Field(min_length=3, max_length=3)]]
_Rows4 = list[Annotated[list[Finite], Field(min_length=4, max_length=4)]]
_Rows6 = list[Annotated[list[Finite], Field(min_length=6, max_length=6)]]
#: The longest trajectory a document may describe [s]. It is resampled at the loop period
#: when built, so its duration is memory: 300 s at 1 kHz is ~50 MB of samples, while a finite
#: but absurd duration (1e6 s) asked for gigabytes and could take the daemon down
#: (docs/architecture.md, "Untrusted input": what a client sends never ends the loop).
MAX_DURATION_S = 300.0


@dataclass(frozen=True)
class CartesianTrajectory:
    """Attributes:
    dt_s: Sample period [s].
    positions: (N, 3) [m] in the base frame.
    rotations: (N, 3, 3) end-effector orientations in the base frame.
    wrenches: (N, 6) feed-forward [N, Nm] the robot exerts, or None.
    """

    dt_s: float
    positions: NDArray[np.float64]
    rotations: NDArray[np.float64]
    wrenches: NDArray[np.float64] | None = None

    @property
    def duration_s(self) -> float:
        return (len(self.positions) - 1) * self.dt_s

    @classmethod
    def resample(
        cls,
        times_s: NDArray[np.float64],
        positions: NDArray[np.float64],
        rotations: NDArray[np.float64],
        wrenches: NDArray[np.float64] | None = None,
        dt_s: float = 0.001,
    ) -> CartesianTrajectory:
        """Interpolate samples at ``times_s`` (N,) (linear positions and wrenches, slerp
        rotations) onto a regular grid of period ``dt_s`` starting at 0."""
        times = np.asarray(times_s, dtype=np.float64) - float(times_s[0])
        if len(times) < 2 or not (np.diff(times) > 0).all():
            raise ValueError("times_s: need at least two strictly increasing samples")
        # k·dt may overshoot the last time by a rounding error; the interpolators refuse that.
        grid = np.minimum(np.arange(0.0, times[-1] + 1e-12, dt_s), times[-1])
        pos = np.column_stack([np.interp(grid, times, positions[:, i]) for i in range(3)])
        rot = Slerp(times, Rotation.from_matrix(rotations))(grid).as_matrix()
        wr = (
            None
            if wrenches is None
            else np.column_stack([np.interp(grid, times, wrenches[:, i]) for i in range(6)])
        )
        return cls(dt_s, pos, rot, wr)

    def index(self, t_s: float) -> int:
        return min(len(self.positions) - 1, max(0, round(t_s / self.dt_s)))

    def pose(self, t_s: float) -> NDArray[np.float64]:
        """Target pose (4, 4) at ``t_s`` (held at the end)."""
        i = self.index(t_s)
        out = np.eye(4)
        out[:3, :3] = self.rotations[i]
        out[:3, 3] = self.positions[i]
        return out

    def velocity(self, t_s: float) -> NDArray[np.float64]:
        """Target linear velocity (3,) [m/s] at ``t_s`` (zero at the end)."""
        i = self.index(t_s)
        if i + 1 >= len(self.positions):
            return np.zeros(3)
        return (self.positions[i + 1] - self.positions[i]) / self.dt_s  # type: ignore[no-any-return]

    def to_json(self, every: int = 10) -> dict[str, Any]:
        """A compact description (every ``every``-th sample) for sending as a skill."""
        idx = np.arange(0, len(self.positions), every)
        if idx[-1] != len(self.positions) - 1:
            idx = np.append(idx, len(self.positions) - 1)
        doc: dict[str, Any] = {
            "times_s": (idx * self.dt_s).round(6).tolist(),
            "positions": self.positions[idx].round(6).tolist(),
            "quaternions": Rotation.from_matrix(self.rotations[idx]).as_quat().round(8).tolist(),
        }
        if self.wrenches is not None:
            doc["wrenches"] = self.wrenches[idx].round(4).tolist()
        return doc

    @classmethod
    def from_json(cls, doc: object, dt_s: float = 0.001) -> CartesianTrajectory:
        """Inverse of ``to_json``; raises SpecError (a ValueError) naming a bad field."""
        return validate(TrajectoryDoc, doc).trajectory(dt_s)


class TrajectoryDoc(Model):
    """A trajectory as JSON (``CartesianTrajectory.to_json``): one row per time."""

    times_s: Annotated[list[Finite], Field(min_length=2)]
    positions: _Rows3 = Field(description="[x, y, z] per time [m], base frame")
    quaternions: _Rows4 = Field(description="[x, y, z, w] per time, unit quaternions")
    wrenches: _Rows6 | None = Field(None, description="[N, Nm] to exert, base frame")

    @model_validator(mode="after")
    def _consistent(self) -> TrajectoryDoc:
        times = np.array(self.times_s)
        if not (np.diff(times) > 0).all():
            raise SpecError("times_s", "times must increase strictly")
        span = self.times_s[-1] - self.times_s[0]  # Python floats: inf, not a warning
        if span > MAX_DURATION_S:
            raise SpecError("times_s", f"spans {span:g} s; at most {MAX_DURATION_S:g} s")
        for key in ("positions", "quaternions", "wrenches"):
            rows = getattr(self, key)
            if rows is not None and len(rows) != len(times):
                raise SpecError(key, f"{len(rows)} rows for {len(times)} times; one per time")
        norms = np.linalg.norm(np.array(self.quaternions), axis=1)
        bad = np.flatnonzero(np.abs(norms - 1) > 1e-3)
        if len(bad):
            raise SpecError(f"quaternions[{bad[0]}]", f"norm {norms[bad[0]]:.4f} is not 1")
        return self

    def trajectory(self, dt_s: float = 0.001) -> CartesianTrajectory:
        rotations = Rotation.from_quat(np.array(self.quaternions)).as_matrix()
        wrenches = None if self.wrenches is None else np.array(self.wrenches)
        return CartesianTrajectory.resample(
            np.array(self.times_s), np.array(self.positions), rotations, wrenches, dt_s
        )
