"""The robot's geometry for the viewer, from the MuJoCo model of the rig (sim/rig: the
Panda's DH chain with primitive links, the wrist stack and the Franka Hand).

Each visible geom is logged once, statically, under its body's entity with its pose in the
body (``world/arm/<body>/geom_<i>``); a body welded to its parent sits under the parent's
entity (the hand under ``world/arm/panda_link7``). An update logs only the poses of the
bodies a joint moves (links 1-7, the fingers), in the base frame, from ``mj_kinematics`` at
the state's joint positions: few entities an update keep the stream small. The model is the
sim's, but its kinematics are Franka's DH table, so it places a real arm's links as well.

With a sim scene's model the mechanism's bodies come along (``world/mechanism/<body>``),
posed from the sim's ground-truth joints, and the fixed geometry (the table) too.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
import rerun as rr
from numpy.typing import NDArray

from sim.rig import RigNames, build_rig_spec

#: Entities of the robot's bodies, the mechanism's and the world's fixed geometry.
ARM_ENTITY = "world/arm"
MECHANISM_ENTITY = "world/mechanism"
FIXED_ENTITY = "world/fixed"
#: The body every link of the robot hangs from.
ROBOT_ROOT = "panda_link0"
#: MuJoCo's geom groups drawn by default (3+ hold collision-only geometry by convention).
VISIBLE_GROUPS = (0, 1, 2)


@dataclass(frozen=True)
class Body:
    """A body of the model and its entity.

    Attributes:
        id: Its id in the model.
        entity: Its entity path.
        moving: Whether a joint moves it against the world: its pose is logged per update.
            A body welded to its parent sits under the parent's entity with its fixed pose;
            one welded to the world, at the top with its fixed pose in the base.
    """

    id: int
    entity: str
    moving: bool


def _rgba(model: mujoco.MjModel, geom: int) -> NDArray[np.uint8]:
    material = int(model.geom_matid[geom])
    rgba = model.mat_rgba[material] if material >= 0 else model.geom_rgba[geom]
    rgba_255: NDArray[np.uint8] = np.clip(np.round(np.asarray(rgba) * 255.0), 0, 255).astype(
        np.uint8
    )
    return rgba_255


def _rotation(quat_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat_wxyz, dtype=np.float64))
    return out.reshape(3, 3)


def _box(model: mujoco.MjModel, geom: int, color: NDArray[np.uint8]) -> Any:
    return rr.Boxes3D(half_sizes=[model.geom_size[geom]], colors=[color], fill_mode="solid")


def _capsule(model: mujoco.MjModel, geom: int, color: NDArray[np.uint8]) -> Any:
    radius, half = float(model.geom_size[geom][0]), float(model.geom_size[geom][1])
    # rerun's capsule runs from its origin along +z; MuJoCo's is centred on the geom.
    return rr.Capsules3D(
        lengths=[2 * half],
        radii=[radius],
        translations=[[0, 0, -half]],
        colors=[color],
        fill_mode="solid",
    )


def _cylinder(model: mujoco.MjModel, geom: int, color: NDArray[np.uint8]) -> Any:
    radius, half = float(model.geom_size[geom][0]), float(model.geom_size[geom][1])
    return rr.Cylinders3D(lengths=[2 * half], radii=[radius], colors=[color], fill_mode="solid")


def _sphere(model: mujoco.MjModel, geom: int, color: NDArray[np.uint8]) -> Any:
    radius = float(model.geom_size[geom][0])
    return rr.Ellipsoids3D(half_sizes=[[radius] * 3], colors=[color], fill_mode="solid")


def _ellipsoid(model: mujoco.MjModel, geom: int, color: NDArray[np.uint8]) -> Any:
    half_sizes = [model.geom_size[geom]]
    return rr.Ellipsoids3D(half_sizes=half_sizes, colors=[color], fill_mode="solid")


def _mesh(model: mujoco.MjModel, geom: int, color: NDArray[np.uint8]) -> Any:
    mesh = int(model.geom_dataid[geom])
    v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
    return rr.Mesh3D(
        vertex_positions=model.mesh_vert[v0 : v0 + nv],
        triangle_indices=model.mesh_face[f0 : f0 + nf],
        albedo_factor=color,
    )


#: The geom types drawn, each as its rerun archetype in the geom's own frame [m]; planes
#: (the floor) and heightfields are not.
SHAPES: dict[int, Callable[[mujoco.MjModel, int, NDArray[np.uint8]], Any]] = {
    int(mujoco.mjtGeom.mjGEOM_BOX): _box,
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): _capsule,
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): _cylinder,
    int(mujoco.mjtGeom.mjGEOM_SPHERE): _sphere,
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): _ellipsoid,
    int(mujoco.mjtGeom.mjGEOM_MESH): _mesh,
}


def geom_shape(model: mujoco.MjModel, geom: int) -> Any | None:
    """The rerun archetype of ``geom`` in its own frame, or None for what is not drawn (a
    plane, a heightfield, a transparent geom)."""
    build = SHAPES.get(int(model.geom_type[geom]))
    color = _rgba(model, geom)
    if build is None or color[3] == 0:
        return None
    return build(model, geom, color)


class SceneGeometry:
    """The bodies of a compiled rig model and their poses.

    Args:
        model: A model built from ``sim.rig`` (``build_rig_spec``, or a sim scene's spec).
        fixed: Also draw the world body's own geometry (the table; never the floor plane).
    """

    def __init__(self, model: mujoco.MjModel, fixed: bool = False) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.fixed = fixed
        self._arm_qpos = [int(model.joint(j).qposadr[0]) for j in RigNames.ARM_JOINTS]
        self._finger_qpos = [int(model.joint(j).qposadr[0]) for j in RigNames.FINGER_JOINTS]
        robot_root = model.body(ROBOT_ROOT).id
        entities: dict[int, str] = {}
        self.arm: list[Body] = []
        self.mechanism: list[Body] = []
        for body in range(1, model.nbody):  # parents come before their children
            # A mechanism names its bodies "<mechanism>/<part>": one path part each.
            name = rr.escape_entity_path_part(
                (model.body(body).name or f"body_{body}").replace("/", ".")
            )
            arm = int(model.body_rootid[body]) == robot_root
            weld, parent = int(model.body_weldid[body]), int(model.body_parentid[body])
            if weld in (0, body):  # welded to the world, or moved by a joint of its own
                entities[body] = f"{ARM_ENTITY if arm else MECHANISM_ENTITY}/{name}"
            else:
                entities[body] = f"{entities[parent]}/{name}"
            (self.arm if arm else self.mechanism).append(Body(body, entities[body], weld == body))

    @classmethod
    def of_arm(cls) -> SceneGeometry:
        """The arm and its wrist stack alone (a real rig: nothing is known of its table)."""
        return cls(build_rig_spec().compile(), fixed=False)

    @classmethod
    def of_sim_scene(cls, scene: str) -> tuple[SceneGeometry, Any]:
        """A sim scene's model (``sim.scenes.load_scene``) and its mechanism (None in
        ``empty``). Raises ValueError naming an unknown scene."""
        from sim.scenes import load_scene

        loaded = load_scene(scene)
        return cls(loaded.spec.compile(), fixed=True), loaded.mechanism

    def _visible_geoms(self, body: int) -> Iterator[tuple[int, Any]]:
        """(geom id, its rerun archetype) of each of ``body``'s geoms that is drawn."""
        first, count = int(self.model.body_geomadr[body]), int(self.model.body_geomnum[body])
        for geom in range(first, first + count):  # no geoms: (-1, 0)
            shape = geom_shape(self.model, geom)
            if int(self.model.geom_group[geom]) in VISIBLE_GROUPS and shape is not None:
                yield geom, shape

    def log_static(self, rec: rr.RecordingStream) -> None:
        """Log every drawn geom once with its pose in its body, and the fixed poses: of the
        bodies welded to their parent, in it; of those welded to the world, in the base."""
        model, data = self.model, self.data
        mujoco.mj_kinematics(model, data)
        for body in [*self.arm, *self.mechanism]:
            if int(model.body_weldid[body.id]) == 0:
                pose = rr.Transform3D(
                    translation=data.xpos[body.id], mat3x3=data.xmat[body.id].reshape(3, 3)
                )
                rec.log(body.entity, pose, static=True)
            elif not body.moving:
                pose = rr.Transform3D(
                    translation=model.body_pos[body.id],
                    mat3x3=_rotation(model.body_quat[body.id]),
                )
                rec.log(body.entity, pose, static=True)
        bodies = [*self.arm, *self.mechanism]
        if self.fixed:
            bodies.append(Body(0, FIXED_ENTITY, False))
        for body in bodies:
            for geom, shape in self._visible_geoms(body.id):
                entity = f"{body.entity}/geom_{geom - int(model.body_geomadr[body.id])}"
                pose = rr.Transform3D(
                    translation=model.geom_pos[geom], mat3x3=_rotation(model.geom_quat[geom])
                )
                rec.log(entity, pose, shape, static=True)

    def set_arm(self, q_rad: NDArray[np.float64], gripper_width_m: float) -> None:
        """Joint positions (7,) [rad] and the hand's opening [m] (NaN: no hand, closed)."""
        self.data.qpos[self._arm_qpos] = q_rad
        width = gripper_width_m if np.isfinite(gripper_width_m) else 0.0
        self.data.qpos[self._finger_qpos] = max(width, 0.0) / 2.0

    def set_joints(self, joints: Mapping[str, float]) -> None:
        """Mechanism joints by their model names [m or rad]; unknown names are ignored."""
        for name, value in joints.items():
            try:
                joint = self.model.joint(name)
            except KeyError:
                continue
            self.data.qpos[int(joint.qposadr[0])] = value

    def log_poses(self, rec: rr.RecordingStream, bodies: list[Body]) -> None:
        """The pose in the base frame of each of ``bodies`` that a joint moves, at the joints
        set last (the others' poses are fixed, logged with the geometry)."""
        mujoco.mj_kinematics(self.model, self.data)
        for body in bodies:
            if body.moving:
                pose = rr.Transform3D(
                    translation=self.data.xpos[body.id],
                    mat3x3=self.data.xmat[body.id].reshape(3, 3),
                )
                rec.log(body.entity, pose)
