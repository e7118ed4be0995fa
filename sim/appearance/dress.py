"""A scene rebuilt wearing a look: its own spec copied, the look added through MjSpec.

Only what the camera sees changes: materials and colours of the table, the floor and the
mechanism's parts, visual-only walls and sky, the lights, plus the distractors, which are
bodies of their own with free joints and contacts. The mechanism's joints, walls, pairs and
masses are its own spec's, untouched, unless the look draws its knob (``sim.appearance.knob``:
the lock rebuilt with that knob, its grasp where it was). Without a look the scene as loaded
comes back.
"""

from __future__ import annotations

import dataclasses
import hashlib

import mujoco
import numpy as np

from sim.appearance.knob import with_knob
from sim.appearance.look import Background, Distractor, Lighting, Look, MechanismLook, Rgb
from sim.appearance.textures import add_material
from sim.rig.names import RigNames
from sim.rig.transforms import quat_wxyz_from_axis_angle
from sim.scenes import Scene

#: Name prefix of the distractors' bodies, joints and geoms.
DISTRACTOR_PREFIX = "distractor_"
#: A colour of 1 lets a material's texture show its own colours (MuJoCo multiplies them).
_WHITE = (1.0, 1.0, 1.0, 1.0)
_VISUAL = {"contype": 0, "conaffinity": 0, "group": 2}
#: Floor height and the walls' height [m] (sim.rig.scene puts the floor 0.75 m down).
_FLOOR_Z_M = -0.75
_WALL_HEIGHT_M = 3.0


def dress(scene: Scene, look: Look | None) -> Scene:
    """``scene`` wearing ``look`` (None: its own look). Raises ValueError naming a knob its
    lock cannot take."""
    own = scene.own or scene
    if look is None:
        return own
    shaped = own if look.knob is None else with_knob(own, look.knob)
    spec = shaped.spec.copy()
    if look.table is not None and look.table_rgb is not None:
        table = spec.geom(RigNames.TABLE)
        table.material = add_material(spec, "look/table", look.table)
        table.rgba = _WHITE
    if look.background is not None:
        _dress_background(spec, look.background)
    if look.lighting is not None:
        _dress_lighting(spec, look.lighting)
    recolour = look.mechanism is not None or look.handle_rgb is not None
    if recolour and shaped.mechanism is not None:
        _dress_mechanism(spec, shaped, look.mechanism, look.handle_rgb)
    _add_distractors(spec, look.distractors)
    return dataclasses.replace(shaped, spec=spec, look=look, own=own)


def _dress_background(spec: mujoco.MjSpec, bg: Background) -> None:
    floor = spec.geom("floor")
    floor.material = add_material(spec, "look/floor", bg.floor)
    floor.rgba = _WHITE
    walls = add_material(spec, "look/walls", bg.walls)
    d, half_h = bg.wall_distance_m, _WALL_HEIGHT_M / 2
    z = _FLOOR_Z_M + half_h
    for i, (pos, size) in enumerate(
        (
            ([d, 0.0, z], [0.01, d, half_h]),
            ([-d, 0.0, z], [0.01, d, half_h]),
            ([0.0, d, z], [d, 0.01, half_h]),
            ([0.0, -d, z], [d, 0.01, half_h]),
        )
    ):
        spec.worldbody.add_geom(
            name=f"look/wall{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=pos,
            size=size,
            material=walls,
            rgba=_WHITE,
            **_VISUAL,
        )
    spec.add_texture(
        name="look/sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=list(bg.sky_top_rgb),
        rgb2=list(bg.sky_bottom_rgb),
        width=64,
        height=64,
    )


def _dress_lighting(spec: mujoco.MjSpec, lighting: Lighting) -> None:
    for light in list(spec.lights):
        spec.delete(light)
    for i, light in enumerate(lighting.lights):
        spec.worldbody.add_light(
            name=f"look/light{i}",
            pos=list(light.pos_m),
            dir=list(light.dir),
            diffuse=list(light.diffuse),
            specular=list(light.specular),
            type=(
                mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
                if light.directional
                else mujoco.mjtLightType.mjLIGHT_SPOT
            ),
            cutoff=60.0,  # degrees: a wide spot, so it lights the whole work area
            castshadow=False,  # as the rig's lights: shadows cost the CPU renderer dearly
        )
    head = spec.visual.headlight
    head.ambient = list(lighting.ambient)
    head.diffuse = list(lighting.headlight_diffuse)


def _dress_mechanism(
    spec: mujoco.MjSpec, scene: Scene, look: MechanismLook | None, handle_rgb: Rgb | None
) -> None:
    """Recolour the mechanism's parts by the role its own appearance gives their colour:
    fixed parts (body) and moving parts by ``look``; knobs and handles ``handle_rgb`` if
    drawn, else brightened or darkened by ``look``; others (a pin) keep theirs."""
    mechanism, params = scene.mechanism, scene.mechanism_spec
    assert mechanism is not None and params is not None
    own = params.params.appearance
    body_material = (
        None if look is None else add_material(spec, "look/mechanism_body", look.body_finish)
    )
    for body in spec.bodies:
        if not body.name.startswith(mechanism.prefix):
            continue
        for geom in body.geoms:
            rgba = np.asarray(geom.rgba, dtype=np.float64)
            if look is not None and np.allclose(rgba, own.body_rgba, atol=1e-6):
                geom.rgba = [*look.body_rgb, rgba[3]]
                geom.material = body_material
            elif look is not None and np.allclose(rgba, own.moving_rgba, atol=1e-6):
                geom.rgba = [*look.moving_rgb, rgba[3]]
            elif np.allclose(rgba, own.knob_rgba, atol=1e-6):
                if handle_rgb is not None:
                    geom.rgba = [*handle_rgb, rgba[3]]
                elif look is not None:
                    geom.rgba = [*np.clip(rgba[:3] * look.knob_gain, 0.0, 1.0), rgba[3]]


def _add_distractors(spec: mujoco.MjSpec, distractors: tuple[Distractor, ...]) -> None:
    """Free bodies resting on the table, colliding with the world, the arm and the hand.
    Their names carry a digest of the set, so a reload wearing the same look carries their
    state over (``SimWorld.load_scene``), and another set starts afresh."""
    token = hashlib.sha1(repr(distractors).encode()).hexdigest()[:8]
    shapes = {
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
        "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    }
    for i, d in enumerate(distractors):
        name = f"{DISTRACTOR_PREFIX}{token}_{i}"
        yaw = quat_wxyz_from_axis_angle((0.0, 0.0, 1.0), d.yaw_rad)
        if d.shape == "capsule":  # lying down: its axis (local z) turned horizontal
            lie = quat_wxyz_from_axis_angle((1.0, 0.0, 0.0), np.pi / 2)
            quat = np.zeros(4)
            mujoco.mju_mulQuat(quat, yaw, lie)
        else:
            quat = yaw
        body = spec.worldbody.add_body(name=name, pos=[*d.xy_m, d.rest_height_m], quat=list(quat))
        body.add_freejoint(name=name)
        body.add_geom(
            name=name,
            type=shapes[d.shape],
            size=list(d.size_m),
            rgba=list(d.rgba),
            density=d.density_kg_per_m3,
            friction=[d.friction, 0.005, 0.0001],
            # Touches the table, the floor, each other, the arm and the hand, and the
            # mechanism's housing (whose walls take the hand's bit), as a real object would.
            contype=RigNames.BIT_WORLD | RigNames.BIT_HAND,
            conaffinity=RigNames.BIT_WORLD,
            group=1,
        )
