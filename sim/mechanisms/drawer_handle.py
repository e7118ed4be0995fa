"""Drawer with a revolute handle (augmentation paper Fig. 8).

A drawer in a carcass, with a door-handle lever on its panel. The lever's hub carries a
latch tongue that reaches up behind the carcass's top rail: pulling presses the tongue
against the rail's back face, so the drawer does not move until the lever is pushed down
past ``unlatch_angle_deg``, when the tongue drops clear of the rail's lower edge. A spring
returns the lever. Instances differ in that angle (the paper's two drawers).

Joints: ``slide`` [m] (positive = out), ``handle`` [rad] (positive = pushed down).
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
from sim.mechanisms.drawer_parts import (
    RAIL_WIDTH_M,
    DrawerParams,
    LeverParams,
    add_drawer,
    add_lever,
    add_opening,
)
from sim.rig.transforms import quat_wxyz_from_axis_angle

#: The compartment frame looks back at the robot: x (pull) is the mount's -x (MuJoCo's
#: quaternion, w first).
TOWARD_ROBOT_WXYZ = quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), np.pi)


@with_config(FORBID)
@dataclass(frozen=True)
class DrawerHandleParams:
    """A drawer with a lever handle. ``plinth_m`` raises the carcass off its mount."""

    plinth_m: Annotated[Finite, limits(0.0, 0.4, "m", "mount to the carcass's lower rail")] = 0.12
    drawer: DrawerParams = field(default_factory=DrawerParams)
    lever: LeverParams = field(default_factory=LeverParams)
    pose: Pose = field(default_factory=Pose)
    grasp: Grasp = field(default_factory=Grasp)
    appearance: Appearance = field(default_factory=Appearance)

    def __post_init__(self) -> None:
        reach = self.lever.hub_offset_m + self.lever.lever_length_m
        if abs(self.lever.hub_offset_m) > self.drawer.width_m / 2 - 0.02:
            raise SpecError(
                "lever.hub_offset_m",
                f"{self.lever.hub_offset_m:g} puts the hub off the {self.drawer.width_m:g} m panel",
            )
        if abs(reach) > self.drawer.width_m / 2 + 0.1:
            raise SpecError("lever.lever_length_m", f"the lever reaches {reach:g} m off centre")


class DrawerHandle(Mechanism):
    """A drawer with a latching lever handle."""

    type_name: ClassVar[str] = "drawer_handle"

    def __init__(
        self, name: str, params: DrawerHandleParams, prefix: str = "drawer_handle/"
    ) -> None:
        super().__init__(name, prefix)
        self.params = params

    @property
    def joints(self) -> tuple[str, ...]:
        return ("slide", "handle")

    @property
    def grasp_body(self) -> str:
        return "lever"

    @property
    def grasp_geom(self) -> str:
        return "lever_grip"

    @property
    def knob_width_m(self) -> float:
        return self.params.lever.lever_diameter_m

    def is_open(self, q: Mapping[str, float]) -> bool:
        return q["slide"] >= self.params.drawer.open_distance_m

    def opening_path(self) -> tuple[PathSegment, ...]:
        return lever_drawer_path(self.params.drawer, self.params.lever)

    def attach(self, spec: mujoco.MjSpec) -> None:
        p = self.params
        mount = spec.worldbody.add_body(
            name=self.full("mount"),
            pos=list(p.pose.transform()[:3, 3]),
            quat=p.pose.quat_wxyz(),
            mocap=True,  # a person may move it mid-trial (sim.mechanisms.placement)
        )
        center_z = p.plinth_m + RAIL_WIDTH_M + p.drawer.height_m / 2
        frame = {"pos": [0.0, 0.0, center_z], "quat": TOWARD_ROBOT_WXYZ}
        carcass = mount.add_body(name=self.full("carcass"), **frame)
        rgba = p.appearance
        top = add_opening(
            carcass,
            self.prefix,
            p.drawer.width_m,
            p.drawer.height_m,
            p.drawer.depth_m,
            rgba.body_rgba,
        )
        add_plinth(
            carcass, p.drawer.width_m, p.drawer.depth_m, center_z, p.drawer.height_m, rgba.body_rgba
        )
        drawer = add_drawer(mount, self.prefix, p.drawer, frame, rgba.moving_rgba)
        add_lever(
            spec,
            drawer,
            self.prefix,
            p.lever,
            p.drawer.height_m,
            p.drawer.panel_thickness_m,
            top,
            rgba.knob_rgba,
        )


def lever_drawer_path(drawer: DrawerParams, lever: LeverParams) -> tuple[PathSegment, ...]:
    """Push the lever down past its unlatch angle (pulling a little: the augmented force),
    then pull the drawer open holding the lever down."""
    turned = float(np.deg2rad(min(lever.unlatch_angle_deg + 12.0, lever.max_angle_deg - 2.0)))
    return (
        PathSegment(
            "turn", {"handle": turned, "slide": 0.0}, {"handle": np.deg2rad(6.0)}, {"slide": 1.0}
        ),
        PathSegment(
            "pull",
            {"slide": drawer.open_distance_m + 0.02, "handle": turned},  # keep it turned
            {"slide": 0.01},
            {"handle": 1.0},
        ),
    )


def add_plinth(
    carcass: mujoco.MjsBody,
    width_m: float,
    depth_m: float,
    center_z_m: float,
    height_m: float,
    rgba: tuple[float, float, float, float],
) -> None:
    """The carcass's base down to its mount and its top (compartment frame; visual)."""
    w = width_m / 2 + RAIL_WIDTH_M
    bottom = -center_z_m
    low = -height_m / 2 - RAIL_WIDTH_M
    look = {"contype": 0, "conaffinity": 0, "rgba": rgba, "group": 1}
    if low - bottom > 0.002:
        carcass.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(depth_m + 0.04) / 2, w, (low - bottom) / 2],
            pos=[-(depth_m + 0.04) / 2, 0.0, (low + bottom) / 2],
            **look,
        )
    top = height_m / 2 + RAIL_WIDTH_M
    carcass.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[(depth_m + 0.04) / 2, w, 0.005],
        pos=[-(depth_m + 0.04) / 2, 0.0, top - 0.005],
        **look,
    )
