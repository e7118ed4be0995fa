"""Parts of drawers and cabinets: a carcass opening, a drawer on runners, a bar handle, a
lever handle with a latch tongue, a hinged door.

Every part is built in a compartment frame: the origin at the centre of the opening in the
carcass's front face, x out of the cabinet toward the robot (the pull direction), z up.
Handles are grasped from above-front (45° down onto -x), the fingers closing across the
bar: the hand's long side then runs clear of the cabinet's face.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydantic import with_config

from drivers.schema import FORBID, Finite, limits
from drivers.spec_error import SpecError
from sim.mechanisms.base import Rgba
from sim.mechanisms.contact import BIT_HAND, KNOB_CONTACT, STOP_LIMIT, add_wall_pair
from sim.mechanisms.geometry import FRONT_GRASP_PITCH_RAD, front_approach, grasp_quat_wxyz

#: Face-frame rail width and depth around an opening, and the drawer panel's overlap [m].
RAIL_WIDTH_M = 0.03
RAIL_DEPTH_M = 0.018
OVERLAY_M = 0.012


@with_config(FORBID)
@dataclass(frozen=True)
class DrawerParams:
    """A drawer on runners: its opening, travel and resistance."""

    width_m: Annotated[Finite, limits(0.12, 0.6, "m", "opening width")] = 0.3
    height_m: Annotated[Finite, limits(0.06, 0.3, "m", "opening height")] = 0.12
    depth_m: Annotated[Finite, limits(0.1, 0.5, "m")] = 0.28
    travel_m: Annotated[Finite, limits(0.05, 0.4, "m", "runner length")] = 0.2
    open_distance_m: Annotated[Finite, limits(0.02, 0.3, "m", "pulled this far counts as open")] = (
        0.08
    )
    panel_thickness_m: Annotated[Finite, limits(0.008, 0.04, "m")] = 0.018
    mass_kg: Annotated[Finite, limits(0.2, 10.0, "kg")] = 1.5
    slide_damping_n_s_per_m: Annotated[Finite, limits(0.0, 200.0, "N s/m")] = 8.0
    slide_friction_n: Annotated[
        Finite, limits(0.0, 30.0, "N", "runner friction (frictionloss)")
    ] = 3.0

    def __post_init__(self) -> None:
        if self.open_distance_m > self.travel_m - 0.01:
            raise SpecError(
                "open_distance_m",
                f"{self.open_distance_m:g} is beyond the runners' travel "
                f"({self.travel_m:g} less 10 mm)",
            )


@with_config(FORBID)
@dataclass(frozen=True)
class BarHandleParams:
    """A fixed bar on two posts."""

    length_m: Annotated[Finite, limits(0.06, 0.3, "m")] = 0.12
    diameter_m: Annotated[Finite, limits(0.008, 0.04, "m")] = 0.014
    standoff_m: Annotated[Finite, limits(0.035, 0.08, "m", "bar axis in front of the panel")] = (
        0.045
    )
    offset_m: Annotated[Finite, limits(-0.2, 0.2, "m", "across the panel from its centre")] = 0.0


@with_config(FORBID)
@dataclass(frozen=True)
class LeverParams:
    """A door-handle lever on a drawer: it must turn down past ``unlatch_angle_deg`` before
    its latch tongue clears the carcass's top rail and the drawer slides."""

    lever_length_m: Annotated[Finite, limits(0.05, 0.15, "m", "hub axis to grasp point")] = 0.09
    lever_diameter_m: Annotated[Finite, limits(0.01, 0.04, "m")] = 0.018
    standoff_m: Annotated[Finite, limits(0.035, 0.08, "m", "lever axis in front of the panel")] = (
        0.045
    )
    hub_offset_m: Annotated[
        Finite, limits(-0.2, 0.2, "m", "hub across the panel from its centre")
    ] = -0.05
    unlatch_angle_deg: Annotated[Finite, limits(10.0, 70.0, "deg")] = 30.0
    max_angle_deg: Annotated[Finite, limits(20.0, 90.0, "deg", "the handle's own stop")] = 60.0
    tongue_length_m: Annotated[Finite, limits(0.02, 0.1, "m", "hub axis to tongue tip")] = 0.05
    tongue_diameter_m: Annotated[Finite, limits(0.004, 0.02, "m")] = 0.008
    latch_gap_m: Annotated[Finite, limits(0.0003, 0.005, "m", "tongue to rail when closed")] = 0.001
    friction: Annotated[Finite, limits(0.0, 1.5, "", "tongue on rail")] = 0.4
    return_spring_nm_per_rad: Annotated[Finite, limits(0.0, 10.0, "Nm/rad")] = 0.8
    spring_preload_deg: Annotated[
        Finite, limits(0.0, 45.0, "deg", "holds the lever up at rest")
    ] = 12.0
    damping_nm_s_per_rad: Annotated[Finite, limits(0.0, 2.0, "Nm s/rad")] = 0.02
    friction_nm: Annotated[Finite, limits(0.0, 2.0, "Nm", "hub friction (frictionloss)")] = 0.02

    @property
    def unlatch_rad(self) -> float:
        return float(np.deg2rad(self.unlatch_angle_deg))

    @property
    def tongue_overlap_m(self) -> float:
        """How far the tongue reaches behind the rail when the handle is at rest [m]."""
        rho = self.tongue_diameter_m / 2
        return (self.tongue_length_m - rho) * (1.0 - float(np.cos(self.unlatch_rad)))

    def __post_init__(self) -> None:
        if self.max_angle_deg < self.unlatch_angle_deg + 8.0:
            raise SpecError(
                "max_angle_deg",
                f"{self.max_angle_deg:g} stops the handle before it unlatches "
                f"(unlatch_angle_deg {self.unlatch_angle_deg:g} + 8°)",
            )
        if self.tongue_overlap_m < 0.003:
            raise SpecError(
                "tongue_length_m",
                f"{self.tongue_length_m:g} reaches only "
                f"{1e3 * self.tongue_overlap_m:.1f} mm behind the rail at rest; it needs 3 mm "
                "(longer tongue or larger unlatch_angle_deg)",
            )


@with_config(FORBID)
@dataclass(frozen=True)
class DoorParams:
    """A hinged door over an opening, its hinge on the robot's right."""

    width_m: Annotated[Finite, limits(0.12, 0.6, "m")] = 0.3
    height_m: Annotated[Finite, limits(0.06, 0.4, "m")] = 0.14
    open_angle_deg: Annotated[
        Finite, limits(10.0, 80.0, "deg", "swung this far counts as open")
    ] = 35.0
    max_angle_deg: Annotated[Finite, limits(30.0, 120.0, "deg")] = 100.0
    mass_kg: Annotated[Finite, limits(0.2, 10.0, "kg")] = 1.2
    damping_nm_s_per_rad: Annotated[Finite, limits(0.0, 20.0, "Nm s/rad")] = 0.3
    friction_nm: Annotated[Finite, limits(0.0, 10.0, "Nm", "hinge friction (frictionloss)")] = 0.3

    def __post_init__(self) -> None:
        if self.max_angle_deg < self.open_angle_deg + 10.0:
            raise SpecError(
                "max_angle_deg", f"{self.max_angle_deg:g} must exceed open_angle_deg + 10°"
            )


def _box(
    body: mujoco.MjsBody, lo: tuple[float, ...], hi: tuple[float, ...], **geom: object
) -> mujoco.MjsGeom:
    """An axis-aligned box between corners ``lo`` and ``hi`` of ``body``'s frame."""
    return body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[(b - a) / 2 for a, b in zip(lo, hi, strict=True)],
        pos=[(a + b) / 2 for a, b in zip(lo, hi, strict=True)],
        **geom,
    )


def add_opening(
    carcass: mujoco.MjsBody,
    prefix: str,
    width_m: float,
    height_m: float,
    depth_m: float,
    rgba: Rgba,
) -> str:
    """Face-frame rails around an opening and the compartment's shell behind it. The
    fingers collide with all of it. Returns the top rail's geom name (a latch's catch)."""
    hand = {"contype": 0, "conaffinity": BIT_HAND, "rgba": rgba, "group": 1}
    w, h, r, d = width_m / 2, height_m / 2, RAIL_WIDTH_M, RAIL_DEPTH_M
    top = f"{prefix}top_rail"
    _box(carcass, (-d, -w - r, h), (0.0, w + r, h + r), name=top, **hand)
    _box(carcass, (-d, -w - r, -h - r), (0.0, w + r, -h), **hand)
    _box(carcass, (-d, -w - r, -h), (0.0, -w, h), **hand)
    _box(carcass, (-d, w, -h), (0.0, w + r, h), **hand)
    shell = {"contype": 0, "conaffinity": 0, "rgba": rgba, "group": 1}
    back = -d - depth_m - 0.02
    _box(carcass, (back, -w - r, -h - r), (back + 0.01, w + r, h + r), **shell)
    _box(carcass, (back, -w - r, -h - r), (-d, -w, h + r), **shell)
    _box(carcass, (back, w, -h - r), (-d, w + r, h + r), **shell)
    return top


def add_drawer(
    parent: mujoco.MjsBody,
    prefix: str,
    params: DrawerParams,
    frame: dict[str, object],
    panel_rgba: Rgba,
) -> mujoco.MjsBody:
    """A drawer (panel and box) on a slide joint ``{prefix}slide`` pulled along +x."""
    p = params
    drawer = parent.add_body(name=f"{prefix}drawer", **frame)
    drawer.add_joint(
        name=f"{prefix}slide",
        type=mujoco.mjtJoint.mjJNT_SLIDE,
        axis=[1.0, 0.0, 0.0],
        range=[0.0, p.travel_m],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        **STOP_LIMIT,
        damping=p.slide_damping_n_s_per_m,
        frictionloss=p.slide_friction_n,
        armature=0.1,
    )
    w, h, t = p.width_m / 2 + OVERLAY_M, p.height_m / 2 + OVERLAY_M, p.panel_thickness_m
    look = {"contype": 0, "conaffinity": BIT_HAND, "rgba": panel_rgba, "group": 1}
    _box(drawer, (0.0, -w, -h), (t, w, h), mass=0.4 * p.mass_kg, **look)
    inner = {"contype": 0, "conaffinity": 0, "rgba": panel_rgba, "group": 1}
    wi, hi, depth = p.width_m / 2 - 0.01, p.height_m / 2 - 0.02, p.depth_m
    _box(
        drawer,
        (-depth, -wi, -hi),
        (-RAIL_DEPTH_M - 0.004, wi, -hi + 0.01),
        mass=0.3 * p.mass_kg,
        **inner,
    )
    _box(drawer, (-depth, -wi, -hi), (-depth + 0.01, wi, hi * 0.3), mass=0.1 * p.mass_kg, **inner)
    _box(
        drawer,
        (-depth, -wi, -hi),
        (-RAIL_DEPTH_M - 0.004, -wi + 0.01, hi * 0.3),
        mass=0.1 * p.mass_kg,
        **inner,
    )
    _box(
        drawer,
        (-depth, wi - 0.01, -hi),
        (-RAIL_DEPTH_M - 0.004, wi, hi * 0.3),
        mass=0.1 * p.mass_kg,
        **inner,
    )
    return drawer


#: A lever turns in its panel's plane and carries the welded hand with it, so a palm corner
#: behind the panel's face plane is swept down onto the panel (a corner's distance to that
#: plane does not change as the lever turns). From above at the fronts' 45° the palm's upper
#: end sits 7.1 mm in front of the face with the nominal grasp and 1.8 mm behind it with the
#: grasp turned 5° about the lever (the trial conditions' extreme), which stopped a trial's
#: lever at 27°. At 40° it clears the face by 7.1-25.7 mm over those ±5°. A lower pitch
#: takes the wrist (joint 5) toward its limit as the lever turns: at 30° the safety layer
#: stopped the expert's demonstration on drawer_handle_1 within 0.05 rad of it.
LEVER_GRASP_PITCH_RAD = float(np.deg2rad(40.0))


def front_grasp_quat_wxyz(
    bar_axis: tuple[float, float, float], pitch_rad: float = FRONT_GRASP_PITCH_RAD
) -> NDArray[np.float64]:
    """MuJoCo's quaternion (w, x, y, z) of the end-effector frame at a bar on a front
    (compartment frame), grasped from above-front at ``pitch_rad`` below the horizontal:
    the fingers close across the bar, in the plane of the approach for a level bar."""
    approach = front_approach(pitch_rad)
    axis = np.asarray(bar_axis, dtype=np.float64)
    if abs(axis[2]) > 0.5:  # upright bar: close the fingers across it, level
        return grasp_quat_wxyz(approach, np.array([0.0, 1.0, 0.0]))
    return grasp_quat_wxyz(approach, np.cross(axis, approach))


def add_bar_handle(
    body: mujoco.MjsBody,
    prefix: str,
    params: BarHandleParams,
    face_x_m: float,
    axis: tuple[float, float, float],
    center: tuple[float, float],
    rgba: Rgba,
) -> None:
    """A bar along ``axis`` (y or z) on two posts, its centre at ``center`` (y, z) of the
    panel whose front is at ``face_x_m``; adds the grasp site ``{prefix}grasp``."""
    p = params
    x_bar = face_x_m + p.standoff_m
    half = np.asarray(axis, dtype=np.float64) * p.length_m / 2
    mid = np.array([x_bar, *center])
    body.add_geom(
        name=f"{prefix}handle",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[*(mid - half), *(mid + half)],
        size=[p.diameter_m / 2, 0, 0],
        rgba=rgba,
        mass=0.1,
        group=1,
        **KNOB_CONTACT,
    )
    for end in (-0.8, 0.8):
        foot = mid + end * half
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[face_x_m, *foot[1:], x_bar, *foot[1:]],
            size=[p.diameter_m * 0.4, 0, 0],
            rgba=rgba,
            contype=0,
            conaffinity=0,
            group=1,
        )
    body.add_site(
        name=f"{prefix}grasp", pos=list(mid), quat=front_grasp_quat_wxyz(axis), size=[0.004, 0, 0]
    )


def lever_hub_height_m(params: LeverParams, opening_height_m: float) -> float:
    """Hub height (z, compartment frame) at which the tongue just clears the top rail's lower
    edge when the handle is at ``unlatch_angle_deg``."""
    rho = params.tongue_diameter_m / 2
    reach = (params.tongue_length_m - rho) * float(np.cos(params.unlatch_rad)) + rho
    return opening_height_m / 2 - reach


def add_lever(
    spec: mujoco.MjSpec,
    drawer: mujoco.MjsBody,
    prefix: str,
    params: LeverParams,
    opening_height_m: float,
    face_x_m: float,
    top_rail: str,
    rgba: Rgba,
) -> None:
    """The lever handle (joint ``{prefix}handle``, positive = pushed down) with its tongue
    behind the carcass's top rail, and the grasp site ``{prefix}grasp`` on the lever."""
    p = params
    z_hub = lever_hub_height_m(p, opening_height_m)
    handle = drawer.add_body(name=f"{prefix}lever", pos=[0.0, p.hub_offset_m, z_hub])
    handle.add_joint(
        name=f"{prefix}handle",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[-1.0, 0.0, 0.0],  # positive turns the lever (along +y) down
        range=[0.0, float(np.deg2rad(p.max_angle_deg))],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        **STOP_LIMIT,
        stiffness=p.return_spring_nm_per_rad,
        springref=-float(np.deg2rad(p.spring_preload_deg)),
        damping=p.damping_nm_s_per_rad,
        frictionloss=p.friction_nm,
        armature=5e-3,  # stiff tongue contact for the light lever (see latch_lock)
    )
    x_lever = face_x_m + p.standoff_m
    look = {"contype": 0, "conaffinity": 0, "rgba": rgba, "group": 1}
    handle.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[face_x_m - 0.005, 0, 0, x_lever + p.lever_diameter_m / 2, 0, 0],
        size=[p.lever_diameter_m * 0.6, 0, 0],
        mass=0.05,
        **look,
    )
    handle.add_geom(
        name=f"{prefix}lever_grip",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[x_lever, 0, 0, x_lever, p.lever_length_m + 0.02, 0],
        size=[p.lever_diameter_m / 2, 0, 0],
        rgba=rgba,
        mass=0.1,
        group=1,
        **KNOB_CONTACT,
    )
    # The tongue: behind the top rail (which ends at x = -RAIL_DEPTH_M), pointing up.
    rho = p.tongue_diameter_m / 2
    x_tongue = -RAIL_DEPTH_M - p.latch_gap_m - rho
    handle.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[x_tongue, 0, 0, face_x_m, 0, 0],
        size=[rho * 0.8, 0, 0],
        **look,
    )
    tongue = f"{prefix}tongue"
    handle.add_geom(
        name=tongue,
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[x_tongue, 0, 0.004, x_tongue, 0, p.tongue_length_m - rho],
        size=[rho, 0, 0],
        rgba=(0.7, 0.7, 0.72, 1.0),
        contype=0,
        conaffinity=0,
        mass=0.02,
        group=1,
    )
    add_wall_pair(spec, tongue, top_rail, p.friction)
    handle.add_site(
        name=f"{prefix}grasp",
        pos=[x_lever, p.lever_length_m, 0.0],
        quat=front_grasp_quat_wxyz((0.0, 1.0, 0.0), LEVER_GRASP_PITCH_RAD),
        size=[0.004, 0, 0],
    )


def add_door(
    parent: mujoco.MjsBody,
    prefix: str,
    params: DoorParams,
    frame: dict[str, object],
    handle: BarHandleParams,
    panel_rgba: Rgba,
    knob_rgba: Rgba,
) -> None:
    """A door over the opening, hinged at its y = +width/2 edge (joint ``{prefix}hinge``,
    positive = open), with an upright bar handle near its free edge."""
    p = params
    w, h = p.width_m / 2 + OVERLAY_M, p.height_m / 2 + OVERLAY_M
    t = 0.018
    door = parent.add_body(name=f"{prefix}door", **frame)
    leaf = door.add_body(name=f"{prefix}leaf", pos=[0.0, w, 0.0])
    leaf.add_joint(
        name=f"{prefix}hinge",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 0.0, 1.0],  # positive swings the free edge (-y) out toward +x
        range=[0.0, float(np.deg2rad(p.max_angle_deg))],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        **STOP_LIMIT,
        damping=p.damping_nm_s_per_rad,
        frictionloss=p.friction_nm,
        armature=0.01,
    )
    look = {"contype": 0, "conaffinity": BIT_HAND, "rgba": panel_rgba, "group": 1}
    _box(leaf, (0.0, -2 * w, -h), (t, 0.0, h), mass=p.mass_kg, **look)
    leaf.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        fromto=[0.0, 0.0, -h, 0.0, 0.0, h],
        size=[0.006, 0, 0],
        rgba=(0.3, 0.3, 0.3, 1.0),
        contype=0,
        conaffinity=0,
        group=1,
    )
    grip_y = -2 * w + 0.05
    add_bar_handle(leaf, prefix, handle, t, (0.0, 0.0, 1.0), (grip_y, 0.0), knob_rgba)
