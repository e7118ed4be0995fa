"""Cabinet with three compartments (RA-L Fig. 8 and Sec. VII-E).

From the bottom: a drawer with a bar handle (prismatic), a drawer opened with a door
handle (a latching lever, then prismatic: see drawer_handle), and a door with a bar handle
(revolute). The whole cabinet is always built; ``target`` picks the compartment a scene
starts grasping and judges open. The scenes ``cabinet_drawer``, ``cabinet_handle_drawer``
and ``cabinet_door`` are this spec with ``target`` set.

Joints (short names): ``drawer/slide``, ``handle_drawer/slide``, ``handle_drawer/handle``,
``door/hinge``.
"""

from __future__ import annotations

import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, ClassVar, Literal

import mujoco
import numpy as np
from numpy.typing import NDArray
from pydantic import Field, with_config

from drivers.schema import FORBID, Finite, limits
from sim.mechanisms.base import Appearance, Grasp, Mechanism, PathSegment, Pose
from sim.mechanisms.drawer_handle import TOWARD_ROBOT_WXYZ, add_plinth, lever_drawer_path
from sim.mechanisms.drawer_parts import (
    RAIL_WIDTH_M,
    BarHandleParams,
    DoorParams,
    DrawerParams,
    LeverParams,
    add_bar_handle,
    add_door,
    add_drawer,
    add_lever,
    add_opening,
)

Compartment = Literal["drawer", "handle_drawer", "door"]
COMPARTMENTS: tuple[Compartment, ...] = typing.get_args(Compartment)


@with_config(FORBID)
@dataclass(frozen=True)
class CabinetParams:
    """The cabinet's compartments, bottom to top, and which one a scene opens."""

    target: Annotated[Compartment, Field(description="the compartment a scene opens")] = (
        "handle_drawer"
    )
    plinth_m: Annotated[Finite, limits(0.0, 0.3, "m", "mount to the lowest rail")] = 0.1
    drawer: DrawerParams = field(default_factory=DrawerParams)
    drawer_handle: BarHandleParams = field(default_factory=BarHandleParams)
    handle_drawer: DrawerParams = field(default_factory=DrawerParams)
    lever: LeverParams = field(default_factory=LeverParams)
    door: DoorParams = field(default_factory=DoorParams)
    door_handle: BarHandleParams = field(default_factory=BarHandleParams)
    pose: Pose = field(default_factory=Pose)
    grasp: Grasp = field(default_factory=Grasp)  # on the target compartment's handle
    appearance: Appearance = field(default_factory=Appearance)

    def centres_m(self) -> dict[str, float]:
        """Height of each opening's centre above the mount [m]."""
        heights = {
            "drawer": self.drawer.height_m,
            "handle_drawer": self.handle_drawer.height_m,
            "door": self.door.height_m,
        }
        out: dict[str, float] = {}
        z = self.plinth_m + RAIL_WIDTH_M
        for name in COMPARTMENTS:
            out[name] = z + heights[name] / 2
            z += heights[name] + RAIL_WIDTH_M
        return out


class Cabinet(Mechanism):
    """The three-compartment cabinet; grasp, path and ``is_open`` follow ``target``."""

    type_name: ClassVar[str] = "cabinet"

    def __init__(self, name: str, params: CabinetParams, prefix: str = "cabinet/") -> None:
        super().__init__(name, prefix)
        self.params = params
        self.target = params.target

    @property
    def joints(self) -> tuple[str, ...]:
        return ("drawer/slide", "handle_drawer/slide", "handle_drawer/handle", "door/hinge")

    @property
    def grasp_body(self) -> str:
        return {
            "drawer": "drawer/drawer",
            "handle_drawer": "handle_drawer/lever",
            "door": "door/leaf",
        }[self.target]

    @property
    def grasp_site(self) -> str:
        return f"{self.target}/grasp"

    @property
    def grasp_geom(self) -> str:
        return f"{self.target}/" + ("lever_grip" if self.target == "handle_drawer" else "handle")

    @property
    def knob_width_m(self) -> float:
        p = self.params
        return {
            "drawer": p.drawer_handle.diameter_m,
            "handle_drawer": p.lever.lever_diameter_m,
            "door": p.door_handle.diameter_m,
        }[self.target]

    def compartment_open(self, q: Mapping[str, float]) -> dict[str, bool]:
        p = self.params
        return {
            "drawer": q["drawer/slide"] >= p.drawer.open_distance_m,
            "handle_drawer": q["handle_drawer/slide"] >= p.handle_drawer.open_distance_m,
            "door": q["door/hinge"] >= np.deg2rad(p.door.open_angle_deg),
        }

    def is_open(self, q: Mapping[str, float]) -> bool:
        return bool(self.compartment_open(q)[self.target])

    def opening_path(self) -> tuple[PathSegment, ...]:
        p = self.params
        down = (0.0, 0.0, -1.0)
        if self.target == "drawer":
            goal = p.drawer.open_distance_m + 0.02
            return (
                PathSegment(
                    "pull", {"drawer/slide": goal}, {"drawer/slide": 0.01}, press_world=down
                ),
            )
        if self.target == "door":
            goal = float(np.deg2rad(p.door.open_angle_deg + 10.0))
            return (
                PathSegment(
                    "swing", {"door/hinge": goal}, {"door/hinge": np.deg2rad(5.0)}, press_world=down
                ),
            )
        return tuple(
            PathSegment(
                s.name,
                {f"handle_drawer/{j}": v for j, v in s.goal.items()},
                {f"handle_drawer/{j}": v for j, v in s.tolerance.items()},
                {f"handle_drawer/{j}": v for j, v in s.press.items()},
            )
            for s in lever_drawer_path(p.handle_drawer, p.lever)
        )

    def opening_pushes(self) -> tuple[NDArray[np.float64], ...]:
        if self.target == "handle_drawer":
            return ()
        yaw = np.deg2rad(self.params.pose.yaw_deg)
        return (np.array([-np.cos(yaw), -np.sin(yaw), 0.0]),)  # toward the robot

    def attach(self, spec: mujoco.MjSpec) -> None:
        p = self.params
        rgba = p.appearance
        mount = spec.worldbody.add_body(
            name=self.full("mount"),
            pos=list(p.pose.transform()[:3, 3]),
            quat=p.pose.quat_wxyz(),
            mocap=True,  # a person may move it mid-trial (sim.mechanisms.placement)
        )
        centres = p.centres_m()
        frames = {
            name: {"pos": [0.0, 0.0, z], "quat": TOWARD_ROBOT_WXYZ} for name, z in centres.items()
        }
        tops = {}
        for name, size in (
            ("drawer", p.drawer),
            ("handle_drawer", p.handle_drawer),
            ("door", p.door),
        ):
            carcass = mount.add_body(name=self.full(f"{name}/carcass"), **frames[name])
            depth = max(p.drawer.depth_m, p.handle_drawer.depth_m)
            tops[name] = add_opening(
                carcass, self.full(f"{name}/"), size.width_m, size.height_m, depth, rgba.body_rgba
            )
            if name == "drawer":
                add_plinth(
                    carcass, size.width_m, depth, centres[name], size.height_m, rgba.body_rgba
                )
        drawer = add_drawer(
            mount, self.full("drawer/"), p.drawer, frames["drawer"], rgba.moving_rgba
        )
        add_bar_handle(
            drawer,
            self.full("drawer/"),
            p.drawer_handle,
            p.drawer.panel_thickness_m,
            (0.0, 1.0, 0.0),
            (p.drawer_handle.offset_m, 0.0),
            rgba.knob_rgba,
        )
        lever_drawer = add_drawer(
            mount,
            self.full("handle_drawer/"),
            p.handle_drawer,
            frames["handle_drawer"],
            rgba.moving_rgba,
        )
        add_lever(
            spec,
            lever_drawer,
            self.full("handle_drawer/"),
            p.lever,
            p.handle_drawer.height_m,
            p.handle_drawer.panel_thickness_m,
            tops["handle_drawer"],
            rgba.knob_rgba,
        )
        add_door(
            mount,
            self.full("door/"),
            p.door,
            frames["door"],
            p.door_handle,
            rgba.moving_rgba,
            rgba.knob_rgba,
        )
