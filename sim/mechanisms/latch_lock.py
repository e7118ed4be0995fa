"""Latch lock (RA-L Fig. 1, 2, 5; augmentation paper Fig. 2, 7).

A bolt slides along its axis and turns about it. A knob on the bolt is what the hand
grasps; a pin on the bolt runs in a track cut into the housing, and the track alone decides
what the knob can do. Unrolled (slide s across, turn θ up), the pin's track is:

    θ_top ┌──┐                  riser top, continuing above the slot: a lift that is not
          │  │ ceiling            pushed sideways passes the slot by
    θ_slot│  ├──────────────┐     the slot: a channel a few mm wider than the pin, whose
          │  │   end stop   │     ceiling runs on over the open notch
    θ=0 ──┘  └──────────────┘──  corridor (s from 0 to the stop) | riser | slot | open
          ^ closed                                    lowered here = open ^

1. slide left (+s) along the corridor; its ceiling is the lip that blocks a lift anywhere
   but at the end stop (the RA-L Sec. VII-D failure of the geometric baseline);
2. lift (+θ) up the riser while pushing left: the pin drops into the slot only if pushed
   sideways when it passes the slot's height (augmentation paper Fig. 7);
3. slide left through the slot;
4. lower (−θ) into the open position, where the end-stop block keeps it from sliding back.

Frame: x along the bolt toward "left" (open), z up, y toward the robot. At θ = 0 the knob and
the pin point toward the robot (+y); lifting turns them up, and tilts the hand back, which
leaves the Panda's wrist (joint 6) room for the full lift. Every angle is the angle of the
pin's centre line.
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
from sim.appearance.textures import Finish, Pattern, add_material
from sim.mechanisms.base import Appearance, Grasp, Mechanism, PathSegment, Pose
from sim.mechanisms.contact import BIT_HAND, KNOB_CONTACT, STOP_LIMIT, add_wall_pair
from sim.mechanisms.geometry import add_turned_box, frame_quat_wxyz
from sim.rig.transforms import quat_wxyz_from_axis_angle

#: How far the housing's solid reaches past the pin tip and its thickness at the ends [m].
_REACH_M = 0.004
_END_WALL_M = 0.006
#: Room the fingers need beside the knob along the bolt, and what is left free [m].
_FINGER_ROOM_M = 0.024
_MARGIN_M = 0.004
#: MuJoCo's light response of a geom without a material.
_DEFAULT_SPECULAR = _DEFAULT_SHININESS = 0.5


@with_config(FORBID)
@dataclass(frozen=True)
class LatchLockAppearance(Appearance):
    """The colours, and the backbone's finish and visual sizes: the base plate, the posts that
    carry the housing. Nothing collides with the plate or the posts, so their sizes change
    what the camera sees and nothing of what the lock does (the track's walls are the
    constraint). The finish tints ``body_texture`` with ``body_rgba``."""

    body_texture: Pattern = "plain"
    body_specular: Annotated[Finite, limits(0.0, 1.0)] = _DEFAULT_SPECULAR
    body_shininess: Annotated[Finite, limits(0.0, 1.0)] = _DEFAULT_SHININESS
    plate_width_m: Annotated[Finite, limits(0.06, 0.2, "m", "across the bolt")] = 0.09
    plate_thickness_m: Annotated[Finite, limits(0.003, 0.02, "m")] = 0.008
    plate_margin_m: Annotated[Finite, limits(0.01, 0.08, "m", "past the keeper")] = 0.04
    post_width_m: Annotated[Finite, limits(0.01, 0.04, "m", "across the bolt")] = 0.02

    @property
    def finish(self) -> Finish | None:
        """The backbone's material, or None where it keeps MuJoCo's plain look."""
        plain = (
            self.body_texture == "plain"
            and self.body_specular == _DEFAULT_SPECULAR
            and self.body_shininess == _DEFAULT_SHININESS
        )
        if plain:
            return None
        # Shades from 0.55 to 1 of the body colour: the pattern shows, the colour still rules.
        return Finish(
            self.body_texture,
            (0.55, 0.55, 0.55),
            specular=self.body_specular,
            shininess=self.body_shininess,
            repeat=12.0,
        )


@with_config(FORBID)
@dataclass(frozen=True)
class LatchLockParams:
    """A latch lock's spec. Lengths in m, angles in degrees (converted internally)."""

    bolt_radius_m: Annotated[Finite, limits(0.004, 0.02, "m")] = 0.008
    pin_diameter_m: Annotated[Finite, limits(0.002, 0.015, "m")] = 0.006
    pin_length_m: Annotated[Finite, limits(0.004, 0.03, "m", "radial, beyond the bolt surface")] = (
        0.012
    )
    knob_radius_m: Annotated[Finite, limits(0.03, 0.12, "m", "bolt axis to grasp point")] = 0.065
    knob_diameter_m: Annotated[Finite, limits(0.008, 0.06, "m", "what the fingers hold")] = 0.016
    axis_height_m: Annotated[Finite, limits(0.03, 0.15, "m", "bolt axis above the mount")] = 0.05
    travel_to_stop_m: Annotated[
        Finite, limits(0.01, 0.1, "m", "closed position to the end stop")
    ] = 0.03
    corridor_clearance_m: Annotated[
        Finite, limits(0.0005, 0.01, "m", "play under the ceiling lip")
    ] = 0.002
    riser_clearance_m: Annotated[
        Finite, limits(0.0005, 0.01, "m", "play of the pin in the riser")
    ] = 0.002
    slot_angle_deg: Annotated[Finite, limits(15.0, 70.0, "deg", "lift at which the slot opens")] = (
        40.0
    )
    slot_width_m: Annotated[Finite, limits(0.0, 0.03, "m", "gap between the slot's faces")] = 0.009
    slot_length_m: Annotated[Finite, limits(0.003, 0.05, "m")] = 0.012
    lift_overshoot_deg: Annotated[Finite, limits(5.0, 40.0, "deg", "riser above the slot")] = 15.0
    open_clearance_m: Annotated[Finite, limits(0.002, 0.03, "m", "pin play where it lowers")] = (
        0.006
    )
    friction: Annotated[Finite, limits(0.0, 1.5, "", "pin on housing, sliding")] = 0.3
    bolt_mass_kg: Annotated[Finite, limits(0.02, 2.0, "kg", "bolt, pin and knob")] = 0.25
    slide_damping_n_s_per_m: Annotated[Finite, limits(0.0, 200.0, "N s/m")] = 3.0
    slide_friction_n: Annotated[
        Finite, limits(0.0, 20.0, "N", "bearing friction (frictionloss)")
    ] = 0.5
    turn_damping_nm_s_per_rad: Annotated[Finite, limits(0.0, 5.0, "Nm s/rad")] = 0.02
    turn_friction_nm: Annotated[Finite, limits(0.0, 2.0, "Nm")] = 0.01
    pose: Pose = field(default_factory=Pose)
    grasp: Grasp = field(default_factory=Grasp)
    appearance: LatchLockAppearance = field(default_factory=LatchLockAppearance)

    @property
    def pin_radius_m(self) -> float:
        return self.pin_diameter_m / 2

    @property
    def tip_radius_m(self) -> float:
        """Distance of the pin's tip from the bolt axis [m]."""
        return self.bolt_radius_m + self.pin_length_m

    @property
    def slot_angle_rad(self) -> float:
        return float(np.deg2rad(self.slot_angle_deg))

    @property
    def top_angle_rad(self) -> float:
        return float(np.deg2rad(self.slot_angle_deg + self.lift_overshoot_deg))

    @property
    def corridor_play_rad(self) -> float:
        """How far the pin turns up before its tip meets the ceiling lip [rad] (the tip's
        round end, centred a pin radius short of the tip, is what touches)."""
        return float(np.arcsin(self.corridor_clearance_m / (self.tip_radius_m - self.pin_radius_m)))

    @property
    def slot_play_rad(self) -> float:
        """Half the angular window in which the whole pin fits the slot [rad]."""
        half_gap = self.slot_width_m / 2 - self.pin_radius_m
        return float(np.arcsin(max(half_gap, 0.0) / (self.tip_radius_m - self.pin_radius_m)))

    @property
    def slot_end_m(self) -> float:
        """Slide at which the pin has left the slot [m]."""
        return self.travel_to_stop_m + self.slot_length_m + self.pin_diameter_m

    @property
    def travel_m(self) -> float:
        """Full slide from closed to the open end [m]."""
        return self.slot_end_m + self.open_clearance_m

    def __post_init__(self) -> None:
        pin = self.pin_diameter_m
        if self.slot_width_m <= pin:
            raise SpecError(
                "slot_width_m", f"{self.slot_width_m:g} is narrower than the pin ({pin:g})"
            )
        if self.slot_width_m - pin < 0.0005:
            raise SpecError(
                "slot_width_m",
                f"{self.slot_width_m:g} leaves {1e3 * (self.slot_width_m - pin):.2f}"
                f" mm beside the {pin:g} m pin; the pin needs at least 0.5 mm",
            )
        if self.travel_to_stop_m < self.riser_clearance_m + pin + 0.003:
            raise SpecError(
                "travel_to_stop_m",
                f"{self.travel_to_stop_m:g} leaves no ceiling lip before "
                f"the riser (needs > riser_clearance_m + pin + 3 mm)",
            )
        slot_bottom = self.slot_angle_rad - self.slot_play_rad
        if slot_bottom <= self.corridor_play_rad + np.deg2rad(5.0):
            raise SpecError(
                "slot_angle_deg",
                f"{self.slot_angle_deg:g} puts the slot within 5° of the "
                "corridor; the end stop would not hold the pin",
            )
        if self.top_angle_rad > np.deg2rad(80.0):
            raise SpecError(
                "lift_overshoot_deg", "slot_angle_deg + lift_overshoot_deg must stay <= 80°"
            )
        if self.knob_radius_m < self.tip_radius_m + self.knob_diameter_m:
            raise SpecError(
                "knob_radius_m",
                f"{self.knob_radius_m:g} puts the grasp inside the housing "
                f"(pin tip at {self.tip_radius_m:g} m)",
            )
        if self.axis_height_m < self.knob_diameter_m / 2 + 0.02:
            raise SpecError(
                "axis_height_m",
                f"{self.axis_height_m:g} leaves no room for the fingers under the knob",
            )
        plate_top = self.appearance.plate_thickness_m
        if plate_top > self.axis_height_m - self.knob_diameter_m / 2 - 0.02:
            raise SpecError(
                "appearance.plate_thickness_m",
                f"{plate_top:g} leaves no room for the fingers under the knob",
            )


class LatchLock(Mechanism):
    """A latch lock built from ``LatchLockParams``. Joints: ``slide`` [m], ``turn`` [rad]."""

    type_name: ClassVar[str] = "latch_lock"

    def __init__(self, name: str, params: LatchLockParams, prefix: str = "latch_lock/") -> None:
        super().__init__(name, prefix)
        self.params = params

    # -- interface ------------------------------------------------------------------------
    @property
    def joints(self) -> tuple[str, ...]:
        return ("slide", "turn")

    @property
    def grasp_body(self) -> str:
        return "bolt"

    @property
    def grasp_geom(self) -> str:
        return "knob"

    @property
    def knob_width_m(self) -> float:
        return self.params.knob_diameter_m

    def is_open(self, q: Mapping[str, float]) -> bool:
        p = self.params
        passed = q["slide"] >= p.slot_end_m - 0.0005
        lowered = q["turn"] <= 0.5 * (p.slot_angle_rad - p.slot_play_rad)
        return bool(passed and lowered)

    def opening_path(self) -> tuple[PathSegment, ...]:
        p = self.params
        into_stop = p.travel_to_stop_m + 0.002  # goal inside the stop: it ends the slide
        window = p.slot_play_rad
        return (
            PathSegment(
                "slide",
                {"slide": into_stop, "turn": 0.0},
                {"slide": 0.003},
                press={"turn": -1.0},
                stops=("slide",),
            ),
            PathSegment(
                "lift", {"turn": p.slot_angle_rad}, {"turn": 0.6 * window}, press={"slide": 1.0}
            ),
            PathSegment("slot", {"slide": p.slot_end_m + p.open_clearance_m / 2}, {"slide": 0.002}),
            PathSegment(
                "lower",
                {"slide": p.travel_m + 0.002, "turn": -0.01},
                {"slide": 0.004, "turn": 0.04},
                press={"slide": 1.0},
                stops=("turn",),
            ),
        )

    # -- building -------------------------------------------------------------------------
    def _knob_x_m(self) -> float:
        """Knob position along the bolt at s = 0: clear of the housing even when open."""
        p = self.params
        housing_right = -p.pin_radius_m - _END_WALL_M
        return housing_right - p.travel_m - _FINGER_ROOM_M - p.knob_diameter_m / 2 - _MARGIN_M

    def attach(self, spec: mujoco.MjSpec) -> None:
        p = self.params
        finish = p.appearance.finish
        self._body_material = (
            add_material(spec, self.full("body"), finish) if finish is not None else ""
        )
        mount = spec.worldbody.add_body(
            name=self.full("mount"),
            pos=list(p.pose.transform()[:3, 3]),
            quat=p.pose.quat_wxyz(),
            mocap=True,  # a person may move it mid-trial (sim.mechanisms.placement)
        )
        # The lock frame: x to the robot's left, y toward the robot, bolt axis at the origin.
        frame = {
            "pos": [0.0, 0.0, p.axis_height_m],
            "quat": quat_wxyz_from_axis_angle((0, 0, 1), np.pi / 2),
        }
        housing = mount.add_body(name=self.full("housing"), **frame)
        self._add_walls(spec, housing)
        self._add_visuals(mount, housing)
        bolt = mount.add_body(name=self.full("bolt"), **frame)
        self._add_bolt(bolt)
        pin = self.full("pin")
        for wall in self._wall_names:
            add_wall_pair(spec, pin, wall, p.friction)

    def _add_bolt(self, bolt: mujoco.MjsBody) -> None:
        p = self.params
        bolt.add_joint(
            name=self.full("slide"),
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[1.0, 0.0, 0.0],
            range=[-0.001, p.travel_m + 0.002],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            **STOP_LIMIT,
            damping=p.slide_damping_n_s_per_m,
            frictionloss=p.slide_friction_n,
            # A light bolt is soft in contact (the solver's stiffness scales with the
            # effective mass): reflected inertia keeps it stiff even when let go.
            armature=0.5,
        )
        bolt.add_joint(
            name=self.full("turn"),
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[1.0, 0.0, 0.0],  # positive turns lift the knob (+y toward +z)
            range=[-0.05, p.top_angle_rad + 0.05],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            **STOP_LIMIT,
            damping=p.turn_damping_nm_s_per_rad,
            frictionloss=p.turn_friction_nm,
            armature=5e-3,  # ~1.2 kg at a 65 mm knob
        )
        knob_x = self._knob_x_m()
        right_end = knob_x - 0.03
        left_end = p.travel_m + p.pin_radius_m + _END_WALL_M
        look = {"contype": 0, "conaffinity": 0, "group": 1}
        rho = p.pin_radius_m
        # Mass split: bolt bar, knob, pin (the knob's weight lowers the bolt onto its floor).
        bolt.add_geom(
            name=self.full("bar"),
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[right_end, 0, 0, left_end, 0, 0],
            size=[p.bolt_radius_m, 0, 0],
            rgba=p.appearance.moving_rgba,
            mass=0.6 * p.bolt_mass_kg,
            **look,
        )
        r_tip = p.tip_radius_m
        bolt.add_geom(
            name=self.full("pin"),
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, p.bolt_radius_m, 0, 0, r_tip - rho, 0],
            size=[rho, 0, 0],
            rgba=(0.75, 0.72, 0.65, 1.0),
            mass=0.05 * p.bolt_mass_kg,
            **look,
        )
        bolt.add_geom(
            name=self.full("knob"),
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[knob_x, p.bolt_radius_m, 0, knob_x, p.knob_radius_m + 0.012, 0],
            size=[p.knob_diameter_m / 2, 0, 0],
            rgba=p.appearance.knob_rgba,
            mass=0.35 * p.bolt_mass_kg,
            group=1,
            **KNOB_CONTACT,
        )
        # End-effector frame at the grasp: approach down, fingers closing along the bolt.
        bolt.add_site(
            name=self.full("grasp"),
            pos=[knob_x, p.knob_radius_m, 0.0],
            quat=frame_quat_wxyz(np.array([0.0, -1.0, 0.0]), np.array([-1.0, 0.0, 0.0])),
            size=[0.004, 0, 0],
        )

    def _add_walls(self, spec: mujoco.MjSpec, housing: mujoco.MjsBody) -> None:
        """The track: static blocks whose faces bound the pin (see the module docstring)."""
        p = self.params
        rho, r_tip = p.pin_radius_m, p.tip_radius_m
        reach = r_tip + _REACH_M
        th_s, th_top = p.slot_angle_rad, p.top_angle_rad
        x_lo = -rho - _END_WALL_M
        x_hi = p.travel_m + rho + _END_WALL_M
        x_riser = p.travel_to_stop_m - p.riser_clearance_m - rho  # ceiling lip ends here
        x_stop = p.travel_to_stop_m + rho  # end stop face
        x_slot_end = x_stop + p.slot_length_m
        top_height = r_tip * np.sin(th_top) + rho + _REACH_M
        wall = {
            "contype": 0,
            "conaffinity": BIT_HAND,
            "rgba": p.appearance.body_rgba,
            "material": self._body_material,
            "group": 1,
        }
        boxes = {
            # name: (angle, x range, tangential range, radial range)
            "floor": (0.0, (x_lo, x_hi), (-rho - 0.006, -rho), (p.bolt_radius_m, reach)),
            # 0.3 mm short of the closed pin: no standing contact at rest.
            "closed_stop": (0.0, (x_lo, -rho - 0.0003), (-rho, top_height), (0.0, reach)),
            "ceiling": (
                0.0,
                (x_lo, x_riser),
                (rho + p.corridor_clearance_m, top_height),
                (0.0, reach),
            ),
            "riser_top": (
                th_top,
                (x_riser - _MARGIN_M, x_hi),
                (rho, rho + 0.008),
                (0.0, reach),
            ),
            "end_stop": (
                th_s,
                (x_stop, x_slot_end),
                (
                    -p.slot_width_m / 2 - (r_tip * np.sin(th_s) + rho + _REACH_M),
                    -p.slot_width_m / 2,
                ),
                (0.0, reach),
            ),
            # The slot's ceiling runs on over the open position: past the slot the pin can
            # only go down into the open notch, as on a door latch, not back up the riser.
            "slot_ceiling": (
                th_s,
                (x_stop, x_hi),
                (
                    p.slot_width_m / 2,
                    p.slot_width_m / 2 + r_tip * np.sin(th_top - th_s) + rho + _REACH_M,
                ),
                (0.0, reach),
            ),
            "open_stop": (0.0, (p.travel_m + rho, x_hi), (-rho, top_height), (0.0, reach)),
        }
        self._wall_names = []
        for short, (angle, xr, tr, rr) in boxes.items():
            name = self.full(short)
            add_turned_box(housing, name, angle, xr, tr, rr, **wall)
            self._wall_names.append(name)

    def _add_visuals(self, mount: mujoco.MjsBody, housing: mujoco.MjsBody) -> None:
        """Base plate, bolt bearing and keeper: what the camera sees; nothing collides."""
        p, a = self.params, self.params.appearance
        look = {
            "contype": 0,
            "conaffinity": 0,
            "group": 1,
            "rgba": a.body_rgba,
            "material": self._body_material,
        }
        knob_x = self._knob_x_m()
        margin = a.plate_margin_m
        length = p.travel_m + 2 * (p.pin_radius_m + _END_WALL_M) - knob_x + margin
        center = (p.travel_m + p.pin_radius_m + _END_WALL_M + knob_x - margin) / 2
        # Base plate under the lock (mount frame: x forward, y left); its back edge stays
        # 25 mm behind the bolt axis, and a wider plate reaches further toward the robot.
        mount.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[a.plate_width_m / 2, length / 2, a.plate_thickness_m / 2],
            pos=[0.025 - a.plate_width_m / 2, center, a.plate_thickness_m / 2],
            **look,
        )
        # Keeper the bolt's end sits in when closed, right of the knob.
        housing.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.008, p.bolt_radius_m + 0.006, p.bolt_radius_m + 0.006],
            pos=[knob_x - 0.03, 0.0, 0.0],
            **look,
        )
        for x in (knob_x - 0.03, p.travel_m + p.pin_radius_m + _END_WALL_M):
            housing.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.006, a.post_width_m / 2, (p.axis_height_m - 0.008) / 2],
                pos=[x, 0.0, -(p.axis_height_m - 0.008) / 2 - 0.004],
                **look,
            )
