"""Chain lock (augmentation paper Fig. 9).

A track plate on a door frame with a slit; the chain's knob slides along the slit and,
only at the slit's far end, pulls out through a wider hole. Behind the plate the knob
carries a T-head wider than the slit: pulling presses the head against the back of the
plate's rails, so the knob comes out only where the rails end.

Frame: x along the slit toward its end (the robot's left at yaw 0), z out of the plate
toward the robot, y down. Joints: ``slide`` [m] along the slit, ``pull`` [m] out of it.
The knob is grasped from above-front, the fingers closing across it along the slit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, ClassVar

import mujoco
import numpy as np
from pydantic import with_config

from drivers.schema import FORBID, Finite, limits
from drivers.spec_error import SpecError
from sim.mechanisms.base import Appearance, Grasp, Mechanism, PathSegment, Pose
from sim.mechanisms.contact import BIT_HAND, KNOB_CONTACT, STOP_LIMIT, add_wall_pair
from sim.mechanisms.geometry import FRONT_GRASP_PITCH_RAD, grasp_quat_wxyz
from sim.rig.transforms import quat_wxyz_from_matrix

#: Slit frame in the mount frame (x forward, y left): x along +y, y down, z toward the robot.
_SLIT_AXES = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
#: Clearance between the T-head and the plate when the knob is home [m].
_HEAD_GAP_M = 0.001


@with_config(FORBID)
@dataclass(frozen=True)
class ChainLockParams:
    """A chain lock's spec (lengths in m)."""

    height_m: Annotated[Finite, limits(0.12, 0.5, "m", "slit above the mount")] = 0.28
    slit_length_m: Annotated[Finite, limits(0.03, 0.15, "m", "knob travel to the hole")] = 0.07
    slit_width_m: Annotated[Finite, limits(0.004, 0.02, "m")] = 0.008
    plate_thickness_m: Annotated[Finite, limits(0.0015, 0.01, "m")] = 0.003
    head_diameter_m: Annotated[Finite, limits(0.003, 0.015, "m", "T-head bar behind the plate")] = (
        0.006
    )
    head_span_m: Annotated[
        Finite, limits(0.008, 0.05, "m", "T-head bar length, across the slit")
    ] = 0.02
    knob_diameter_m: Annotated[Finite, limits(0.01, 0.05, "m")] = 0.02
    knob_standoff_m: Annotated[
        Finite, limits(0.025, 0.08, "m", "grasp point in front of the plate")
    ] = 0.035
    pull_travel_m: Annotated[Finite, limits(0.03, 0.2, "m", "slack of the chain")] = 0.08
    friction: Annotated[Finite, limits(0.0, 1.5, "", "head on rails")] = 0.3
    knob_mass_kg: Annotated[Finite, limits(0.01, 1.0, "kg")] = 0.08
    slide_friction_n: Annotated[Finite, limits(0.0, 20.0, "N")] = 0.5
    slide_damping_n_s_per_m: Annotated[Finite, limits(0.0, 100.0, "N s/m")] = 2.0
    pull_damping_n_s_per_m: Annotated[Finite, limits(0.0, 100.0, "N s/m")] = 2.0
    pose: Pose = field(default_factory=Pose)
    grasp: Grasp = field(default_factory=Grasp)
    appearance: Appearance = field(default_factory=Appearance)

    @property
    def head_radius_m(self) -> float:
        return self.head_diameter_m / 2

    @property
    def out_distance_m(self) -> float:
        """Pull at which the head has left the plate's front face [m]."""
        return self.plate_thickness_m + _HEAD_GAP_M + self.head_diameter_m + 0.003

    def __post_init__(self) -> None:
        if self.head_span_m < self.slit_width_m + 0.004:
            raise SpecError(
                "head_span_m",
                f"{self.head_span_m:g} does not reach 2 mm behind each rail of the "
                f"{self.slit_width_m:g} m slit; the knob would pull straight out",
            )
        if self.pull_travel_m < self.out_distance_m + 0.02:
            raise SpecError(
                "pull_travel_m",
                f"{self.pull_travel_m:g} is too short to pull the head out "
                f"(needs {self.out_distance_m + 0.02:g})",
            )
        if self.slit_length_m < self.head_diameter_m + 0.02:
            raise SpecError("slit_length_m", f"{self.slit_length_m:g} is shorter than 20 mm + head")


class ChainLock(Mechanism):
    """A chain lock built from ``ChainLockParams``."""

    type_name: ClassVar[str] = "chain_lock"

    def __init__(self, name: str, params: ChainLockParams, prefix: str = "chain_lock/") -> None:
        super().__init__(name, prefix)
        self.params = params

    @property
    def joints(self) -> tuple[str, ...]:
        return ("slide", "pull")

    @property
    def grasp_body(self) -> str:
        return "knob"

    @property
    def grasp_geom(self) -> str:
        return "knob"

    @property
    def knob_width_m(self) -> float:
        return self.params.knob_diameter_m

    def is_open(self, q: Mapping[str, float]) -> bool:
        return q["pull"] >= self.params.out_distance_m

    def opening_path(self) -> tuple[PathSegment, ...]:
        p = self.params
        return (
            PathSegment(
                "slide",
                {"slide": p.slit_length_m + 0.002, "pull": 0.0},
                {"slide": 0.002},
                press={"pull": 1.0},
                stops=("slide",),
            ),
            PathSegment(
                "pull", {"pull": p.out_distance_m + 0.012}, {"pull": 0.005}, press={"slide": 1.0}
            ),
        )

    def attach(self, spec: mujoco.MjSpec) -> None:
        p = self.params
        mount = spec.worldbody.add_body(
            name=self.full("mount"),
            pos=list(p.pose.transform()[:3, 3]),
            quat=p.pose.quat_wxyz(),
            mocap=True,  # a person may move it mid-trial (sim.mechanisms.placement)
        )
        frame = {"pos": [0.0, 0.0, p.height_m], "quat": quat_wxyz_from_matrix(_SLIT_AXES)}
        plate = mount.add_body(name=self.full("plate"), **frame)
        rails = self._add_plate(plate, mount)
        knob = mount.add_body(name=self.full("knob"), **frame)
        self._add_knob(knob)
        for rail in rails:
            add_wall_pair(spec, self.full("head"), rail, p.friction)

    def _add_plate(self, plate: mujoco.MjsBody, mount: mujoco.MjsBody) -> list[str]:
        p = self.params
        rho = p.head_radius_m
        x0 = -rho - 0.015
        x_rail_end = p.slit_length_m - rho - 0.001  # the hole begins here
        rail_h = p.head_span_m / 2 - p.slit_width_m / 2 + 0.006
        wall = {"contype": 0, "conaffinity": BIT_HAND, "rgba": p.appearance.body_rgba, "group": 1}
        names = []
        for side, sign in (("upper", -1.0), ("lower", 1.0)):
            inner, outer = p.slit_width_m / 2, p.slit_width_m / 2 + rail_h
            y_lo, y_hi = sorted((sign * inner, sign * outer))
            name = self.full(f"{side}_rail")
            plate.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[(x_rail_end - x0) / 2, (y_hi - y_lo) / 2, p.plate_thickness_m / 2],
                pos=[(x_rail_end + x0) / 2, (y_hi + y_lo) / 2, -p.plate_thickness_m / 2],
                **wall,
            )
            names.append(name)
        # The ring around the hole and the end of the plate, and the door frame behind it.
        look = {"contype": 0, "conaffinity": BIT_HAND, "rgba": p.appearance.body_rgba, "group": 1}
        hole_end = p.slit_length_m + rho + 0.012
        outer = p.slit_width_m / 2 + rail_h
        for sign in (-1.0, 1.0):
            plate.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[(hole_end - x_rail_end) / 2, 0.003, p.plate_thickness_m / 2],
                pos=[(hole_end + x_rail_end) / 2, sign * (outer + 0.003), -p.plate_thickness_m / 2],
                **look,
            )
        plate.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.005, outer + 0.006, p.plate_thickness_m / 2],
            pos=[hole_end + 0.005, 0.0, -p.plate_thickness_m / 2],
            **look,
        )
        behind = p.plate_thickness_m + _HEAD_GAP_M + p.head_diameter_m + 0.004
        board_half = [0.02, p.slit_length_m / 2 + 0.06, (p.height_m + 0.05) / 2]
        mount.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=board_half,
            pos=[behind + board_half[0], p.slit_length_m / 2, (p.height_m + 0.05) / 2],
            contype=0,
            conaffinity=BIT_HAND,
            rgba=(0.72, 0.62, 0.48, 1.0),
            group=1,
        )
        return names

    def _add_knob(self, knob: mujoco.MjsBody) -> None:
        p = self.params
        knob.add_joint(
            name=self.full("slide"),
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[1.0, 0.0, 0.0],
            range=[0.0, p.slit_length_m],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            **STOP_LIMIT,
            damping=p.slide_damping_n_s_per_m,
            frictionloss=p.slide_friction_n,
            armature=0.3,  # stiff contact for the light knob (see latch_lock)
        )
        knob.add_joint(
            name=self.full("pull"),
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, 0.0, 1.0],
            range=[0.0, p.pull_travel_m],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            **STOP_LIMIT,
            damping=p.pull_damping_n_s_per_m,
            armature=0.3,  # stiff contact for the light knob (see latch_lock)
        )
        rho = p.head_radius_m
        z_head = -p.plate_thickness_m - _HEAD_GAP_M - rho
        half_span = p.head_span_m / 2 - rho
        look = {"contype": 0, "conaffinity": 0, "group": 1}
        knob.add_geom(
            name=self.full("head"),
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0.0, -half_span, z_head, 0.0, half_span, z_head],
            size=[rho, 0, 0],
            rgba=p.appearance.moving_rgba,
            mass=0.2 * p.knob_mass_kg,
            **look,
        )
        knob.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[0.0, 0.0, z_head, 0.0, 0.0, 0.012],
            size=[p.slit_width_m * 0.35, 0, 0],
            rgba=p.appearance.moving_rgba,
            mass=0.1 * p.knob_mass_kg,
            **look,
        )
        knob.add_geom(
            name=self.full("knob"),
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0.0, 0.0, 0.012, 0.0, 0.0, p.knob_standoff_m + 0.01],
            size=[p.knob_diameter_m / 2, 0, 0],
            rgba=p.appearance.knob_rgba,
            mass=0.7 * p.knob_mass_kg,
            group=1,
            **KNOB_CONTACT,
        )
        # Approach toward the plate from above-front, fingers closing along the slit.
        pitch = FRONT_GRASP_PITCH_RAD
        knob.add_site(
            name=self.full("grasp"),
            pos=[0.0, 0.0, p.knob_standoff_m],
            quat=grasp_quat_wxyz(
                np.array([0.0, np.sin(pitch), -np.cos(pitch)]), np.array([-1.0, 0.0, 0.0])
            ),
            size=[0.004, 0, 0],
        )
        # A few chain links hanging off the knob (visual).
        for i in range(4):
            knob.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0.0, 0.01 + 0.012 * i, 0.006, 0.0, 0.018 + 0.012 * i, 0.006],
                size=[0.002, 0, 0],
                rgba=(0.65, 0.65, 0.6, 1.0),
                contype=0,
                conaffinity=0,
                group=1,
            )
