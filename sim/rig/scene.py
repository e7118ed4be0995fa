"""Compose the rig into a scene: world options, table, arm, wrist, lights.

Mechanisms (sim/mechanisms) attach to the spec this returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from sim.rig.hand import CameraMount, add_gripper_drive, add_wrist
from sim.rig.names import RigNames
from sim.rig.panda import add_arm_motors, add_brakes, add_panda
from sim.rig.transforms import frame_from_z_x, quat_wxyz_from_matrix

#: The scene camera: in front of the table and to the robot's right, looking at where the
#: mechanisms stand [m].
SCENE_CAMERA_AT_M = (1.15, -0.6, 0.5)
SCENE_CAMERA_LOOKS_AT_M = (0.5, 0.0, 0.05)
SCENE_CAMERA_FOVY_DEG = 45.0

#: Table top at z = 0 (the robot base stands on it), extending in front of the robot.
TABLE_HALF_SIZE_M = (0.55, 0.75, 0.02)
TABLE_CENTER_X_M = 0.45


@dataclass(frozen=True)
class RigConfig:
    """What varies between rigs. Defaults are the papers' Panda + Mini40 + D435i."""

    timestep_s: float = 0.001
    camera: CameraMount = field(default_factory=CameraMount)
    table_friction: float = 0.8


def build_rig_spec(config: RigConfig | None = None) -> mujoco.MjSpec:
    """A fresh MjSpec with the rig. Contact options follow sim/README's measured set:
    elliptic cones with impratio 20 for tight, chatter-free pin-in-slot contact."""
    config = config or RigConfig()
    spec = mujoco.MjSpec()
    spec.modelname = "tether_rig"
    spec.compiler.degree = False  # every angle here is in radians
    opt = spec.option
    opt.timestep = config.timestep_s
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = 20.0
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    spec.visual.map.znear = 0.01
    spec.stat.extent = 1.5

    world = spec.worldbody
    world.add_light(pos=[0.5, 0, 2.0], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7], castshadow=False)
    world.add_light(
        pos=[1.5, -1.0, 1.5], dir=[-1, 0.7, -1], diffuse=[0.3, 0.3, 0.3], castshadow=False
    )
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[3, 3, 0.1],
        pos=[0, 0, -0.75],
        rgba=(0.35, 0.35, 0.38, 1),
        contype=RigNames.BIT_WORLD,
        conaffinity=RigNames.BIT_ARM | RigNames.BIT_HAND,
    )
    world.add_geom(
        name=RigNames.TABLE,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(TABLE_HALF_SIZE_M),
        pos=[TABLE_CENTER_X_M, 0, -TABLE_HALF_SIZE_M[2]],
        rgba=(0.55, 0.42, 0.3, 1),
        friction=[config.table_friction, 0.005, 0.0001],
        contype=RigNames.BIT_WORLD,
        conaffinity=RigNames.BIT_WORLD | RigNames.BIT_ARM | RigNames.BIT_HAND,
    )
    _add_scene_camera(world)
    link7 = add_panda(world)
    add_wrist(link7, config.camera)
    add_arm_motors(spec)
    add_brakes(spec)
    add_gripper_drive(spec)
    return spec


def _add_scene_camera(world: mujoco.MjsBody) -> None:
    at, target = np.array(SCENE_CAMERA_AT_M), np.array(SCENE_CAMERA_LOOKS_AT_M)
    look = (target - at) / np.linalg.norm(target - at)
    # MuJoCo cameras look along -z with +y up: z back along the view, x to its right.
    rotation = frame_from_z_x(-look, np.cross(look, [0.0, 0.0, 1.0]))
    world.add_camera(
        name=RigNames.SCENE_CAMERA,
        pos=list(at),
        quat=quat_wxyz_from_matrix(rotation),
        fovy=SCENE_CAMERA_FOVY_DEG,
    )
