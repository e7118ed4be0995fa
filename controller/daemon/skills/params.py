"""Skill parameters shared by the built-in skills: poses and impedance gains (pydantic models
a skill's own params model inherits from, see ``hold_at_pose``).

Poses are given as ``position_m`` [x, y, z] (base frame) or ``offset_m`` (relative to the pose
at the skill's start), and optionally an orientation as ``quaternion_xyzw`` or ``rpy_rad``
(absolute) or ``rotation_offset_rad`` (a rotation vector applied at the start pose, base
frame). Without one the orientation at the start is kept.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
from numpy.typing import NDArray
from pydantic import AfterValidator, Field, model_validator

from controller.daemon.skills.base import SkillSpecError
from controller.laws import ImpedanceGains
from drivers.schema import Finite, Model, limits, validate
from drivers.spatial import matrix_from_quat_xyzw, matrix_from_rpy, so3_exp
from drivers.spec_error import SpecError


def vector(size: int, unit: str = "") -> Any:
    """Metadata of a list of ``size`` numbers [``unit``]; the numbers carry their bounds:
    ``Annotated[list[Annotated[Finite, limits(-2.0, 2.0)]], vector(3, "m")]``."""
    return Field(min_length=size, max_length=size, json_schema_extra={"unit": unit})


def _unit_quaternion(quat: list[float]) -> list[float]:
    norm = float(np.linalg.norm(quat))
    if not 0.99 < norm < 1.01:
        raise ValueError(f"norm {norm:.4f} is not 1")
    return quat


_Position = Annotated[list[Annotated[Finite, limits(-5.0, 5.0)]], vector(3, "m")]
_Offset = Annotated[list[Annotated[Finite, limits(-2.0, 2.0)]], vector(3, "m")]
_Quaternion = Annotated[
    list[Annotated[Finite, limits(-1.0 - 1e-6, 1.0 + 1e-6)]],
    vector(4),
    AfterValidator(_unit_quaternion),
]
_Rpy = Annotated[list[Annotated[Finite, limits(-2 * math.pi, 2 * math.pi)]], vector(3, "rad")]
_RotationVector = Annotated[list[Annotated[Finite, limits(-math.pi, math.pi)]], vector(3, "rad")]
_ORIENTATIONS = ("quaternion_xyzw", "rpy_rad", "rotation_offset_rad")


class PoseParams(Model):
    """A target pose: a position or an offset, and at most one orientation."""

    position_m: _Position | None = Field(None, description="target position, base frame")
    offset_m: _Offset | None = Field(None, description="from the position at the start")
    quaternion_xyzw: _Quaternion | None = Field(None, description="target orientation")
    rpy_rad: _Rpy | None = Field(None, description="target orientation, R = Rz·Ry·Rx")
    rotation_offset_rad: _RotationVector | None = Field(
        None, description="rotation vector applied to the start orientation, base frame"
    )

    @model_validator(mode="after")
    def _one_of_each(self) -> PoseParams:
        if self.position_m is not None and self.offset_m is not None:
            raise SpecError("offset_m", "give position_m or offset_m, not both")
        given = [k for k in _ORIENTATIONS if getattr(self, k) is not None]
        if len(given) > 1:
            raise SpecError(given[1], f"give one orientation, not {' and '.join(given)}")
        return self


@dataclass(frozen=True)
class PoseSpec:
    """A target pose, resolved against the pose at the skill's start by ``resolve``."""

    position_m: NDArray[np.float64] | None = None
    offset_m: NDArray[np.float64] | None = None
    rotation: NDArray[np.float64] | None = None  # (3, 3) absolute
    rotation_offset: NDArray[np.float64] | None = None  # (3, 3) applied in the base frame

    @classmethod
    def of(cls, params: PoseParams) -> PoseSpec:
        def array(value: list[float] | None) -> NDArray[np.float64] | None:
            return None if value is None else np.array(value, dtype=np.float64)

        rotation = rotation_offset = None
        if params.quaternion_xyzw is not None:
            rotation = matrix_from_quat_xyzw(params.quaternion_xyzw)
        if params.rpy_rad is not None:
            rotation = matrix_from_rpy(params.rpy_rad)
        if params.rotation_offset_rad is not None:
            rotation_offset = so3_exp(params.rotation_offset_rad)
        return cls(array(params.position_m), array(params.offset_m), rotation, rotation_offset)

    @classmethod
    def parse(cls, params: Mapping[str, Any]) -> PoseSpec:
        """From a JSON object of pose keys; SkillSpecError names a bad one."""
        return cls.of(validate(PoseParams, params, SkillSpecError))

    def resolve(self, start: NDArray[np.float64]) -> NDArray[np.float64]:
        """The target (4, 4) for a skill that starts at pose ``start`` (4, 4)."""
        target = start.copy()
        if self.position_m is not None:
            target[:3, 3] = self.position_m
        elif self.offset_m is not None:
            target[:3, 3] = start[:3, 3] + self.offset_m
        if self.rotation is not None:
            target[:3, :3] = self.rotation
        elif self.rotation_offset is not None:
            target[:3, :3] = self.rotation_offset @ start[:3, :3]
        return target


#: Upper bounds on skill-chosen gains: stiffer than this is a position controller, not a skill.
MAX_STIFFNESS_N_PER_M = 5000.0
MAX_ROT_STIFFNESS_NM_PER_RAD = 300.0


class GainParams(Model):
    """Impedance gains; None when none is given (the daemon's defaults), else the ones
    given and the defaults for the rest."""

    stiffness_n_per_m: Annotated[Finite, limits(0.0, MAX_STIFFNESS_N_PER_M, "N/m")] | None = None
    rotational_stiffness_nm_per_rad: (
        Annotated[Finite, limits(0.0, MAX_ROT_STIFFNESS_NM_PER_RAD, "Nm/rad")] | None
    ) = None
    damping_ratio: Annotated[Finite, limits(0.1, 2.0)] | None = None

    def gains(self) -> ImpedanceGains | None:
        given = (self.stiffness_n_per_m, self.rotational_stiffness_nm_per_rad, self.damping_ratio)
        if all(v is None for v in given):
            return None
        base = ImpedanceGains()
        return ImpedanceGains(
            translational_n_per_m=_given(self.stiffness_n_per_m, base.translational_n_per_m),
            rotational_nm_per_rad=_given(
                self.rotational_stiffness_nm_per_rad, base.rotational_nm_per_rad
            ),
            damping_ratio=_given(self.damping_ratio, base.damping_ratio),
        )


def _given(value: float | None, default: float) -> float:
    return default if value is None else value
