"""What every mechanism type provides, and the parameter sections they share.

A mechanism adds its bodies, joints, contact pairs and the grasp weld to the rig's MjSpec.
Ground truth (joint state, ``is_open``, the grasp frame) is read from the model by joint
name, for experiments, oracles and the scripted teacher only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, ClassVar

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydantic import with_config

from drivers.schema import FORBID, Finite, limits
from sim.rig.transforms import quat_wxyz_from_axis_angle


@with_config(FORBID)
@dataclass(frozen=True)
class Pose:
    """Where the mechanism stands on the table (base frame; the table top is z = 0)."""

    x_m: Annotated[Finite, limits(0.25, 0.85, "m", "forward from the robot base")] = 0.5
    y_m: Annotated[Finite, limits(-0.45, 0.45, "m", "to the robot's left")] = 0.0
    z_m: Annotated[Finite, limits(0.0, 0.4, "m", "height of the mounting surface")] = 0.0
    yaw_deg: Annotated[Finite, limits(-90.0, 90.0, "deg", "rotation about the vertical")] = 0.0

    def transform(self) -> NDArray[np.float64]:
        """The mounting frame (4, 4) in the base frame."""
        out = np.eye(4)
        c, s = np.cos(np.deg2rad(self.yaw_deg)), np.sin(np.deg2rad(self.yaw_deg))
        out[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
        out[:3, 3] = (self.x_m, self.y_m, self.z_m)
        return out

    def quat_wxyz(self) -> NDArray[np.float64]:
        """The mounting frame's rotation as MuJoCo's quaternion (w, x, y, z)."""
        return quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), np.deg2rad(self.yaw_deg))


@with_config(FORBID)
@dataclass(frozen=True)
class Grasp:
    """Where the hand holds the grasped part, from its nominal grasp: moved along the part's
    axis (a knob's, a bar's, a lever's) and turned about it. A trial's grasp varies by a
    few millimetres and degrees, as a person's or a grasp planner's does; the scene puts the
    hand there (``sim.mechanisms.grasp.place_grasp_site``), and nothing tells the policy."""

    along_m: Annotated[Finite, limits(-0.01, 0.01, "m", "along the held part's axis")] = 0.0
    about_deg: Annotated[Finite, limits(-20.0, 20.0, "deg", "turned about that axis")] = 0.0


_Channel = Annotated[Finite, limits(0.0, 1.0)]
Rgba = tuple[_Channel, _Channel, _Channel, _Channel]


@with_config(FORBID)
@dataclass(frozen=True)
class Appearance:
    """Colours (RGBA, 0–1) of the fixed parts, the moving parts and the grasped knob."""

    body_rgba: Rgba = (0.55, 0.57, 0.6, 1.0)
    moving_rgba: Rgba = (0.78, 0.78, 0.8, 1.0)
    knob_rgba: Rgba = (0.1, 0.1, 0.12, 1.0)


@dataclass(frozen=True)
class PathSegment:
    """One stretch of the way a mechanism opens, in its joint space.

    Attributes:
        name: What a person would call it ("slide", "lift").
        goal: Joint name -> target [m or rad]; joints left out keep the previous goal.
            A goal may lie a little inside a stop: the stop, not the goal, ends the motion.
        tolerance: Joint name -> how close counts as arrived [m or rad].
        press: Joint-space direction (joint name -> weight) a forceful demonstrator pushes
            along while moving: against the constraint that guides this stretch.
        press_world: A base-frame direction (3,) to push along instead, for one-DoF
            stretches whose constraint has no joint-space direction (a drawer's runners).
        stops: Joints whose goal lies in a stop, which a person leans into.
    """

    name: str
    goal: Mapping[str, float]
    tolerance: Mapping[str, float]
    press: Mapping[str, float] = field(default_factory=dict)
    press_world: tuple[float, float, float] | None = None
    stops: tuple[str, ...] = ()


class Mechanism(ABC):
    """A mechanism instance built from its parameters.

    Joint names are short (``slide``); in the model each is prefixed with ``prefix``.
    """

    type_name: ClassVar[str]

    def __init__(self, name: str, prefix: str) -> None:
        self.name = name
        self.prefix = prefix

    def full(self, short: str) -> str:
        """The model name of one of this mechanism's elements."""
        return f"{self.prefix}{short}"

    @property
    @abstractmethod
    def joints(self) -> tuple[str, ...]:
        """Short names of the joints whose state is the ground truth."""

    @property
    @abstractmethod
    def grasp_body(self) -> str:
        """Short name of the body the hand grasps (and welds to)."""

    @property
    def grasp_site(self) -> str:
        """Short name of the site that is the end-effector frame at the grasp."""
        return "grasp"

    @property
    @abstractmethod
    def grasp_geom(self) -> str:
        """Short name of the capsule the fingers close on; its axis is the held part's axis
        (``Grasp`` moves the hand along it and turns the hand about it)."""

    @property
    @abstractmethod
    def knob_width_m(self) -> float:
        """Width of the grasped part between the finger pads [m]."""

    @abstractmethod
    def attach(self, spec: mujoco.MjSpec) -> None:
        """Add the mechanism's bodies, joints, pairs and visuals to ``spec``."""

    @abstractmethod
    def is_open(self, q: Mapping[str, float]) -> bool:
        """Whether joint state ``q`` (short name -> value) is open."""

    @abstractmethod
    def opening_path(self) -> tuple[PathSegment, ...]:
        """The segments that open it from its closed state."""

    def opening_pushes(self) -> tuple[NDArray[np.float64], ...]:
        """Base-frame directions in which one steady push opens it (single-DoF mechanisms);
        empty where opening takes a sequence of motions."""
        return ()
