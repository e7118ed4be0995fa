"""A latch lock rebuilt with another knob, where the demonstrated grasp still is.

A detector trained on one lock's images learns where that lock's grasp lies, from all it
sees: the knob's end, but also the bolt and the housing, a lever's length away. Another lock
puts its grasp at another distance from its bolt (latch_lock_2's lever is 80 mm, lock 1's
65 mm), and such a detector then boxes the grasp where lock 1's would be. Drawing the lever's
length and the knob's thickness for each look (the ``knob`` part) leaves the knob's end, where
every lock is grasped, the one cue that holds.

The grasp must stay where the demonstration grasped, since the images are labelled from that
grasp alone: the lock is rebuilt with the drawn knob, and then moved on the table by as much
as its grasp site moved. Nothing else of the lock changes; the scene keeps its name.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.appearance.look import KnobShape
from sim.mechanisms import MechanismSpec
from sim.rig import RigConfig
from sim.scenes import Scene, build_scene, rig_with_mechanism

#: The lever's length and the knob's thickness drawn for a look [m]: about latch locks 1-3's
#: (65, 80 and 58 mm; 16, 20 and 14 mm), a little beyond, inside every lock's own checks.
RADIUS_RANGE_M = (0.052, 0.088)
DIAMETER_RANGE_M = (0.013, 0.021)
#: Farthest a reshaped lock moves on the table [m] (distractors keep this much further off).
MAX_SHIFT_M = (RADIUS_RANGE_M[1] - RADIUS_RANGE_M[0]) + DIAMETER_RANGE_M[1]


def require_knob(scene: Scene) -> MechanismSpec:
    """``scene``'s mechanism spec if it has a knob whose shape a look can draw; raises
    ValueError naming the scene if not."""
    spec = scene.mechanism_spec
    if spec is None or not hasattr(spec.params, "knob_radius_m"):
        raise ValueError(f"knob: scene {scene.name!r} has no latch lock knob to reshape")
    return spec


def with_knob(scene: Scene, knob: KnobShape) -> Scene:
    """``scene`` (its own look) with ``knob`` on its lock, moved so its grasp stays put.
    Raises ValueError naming a scene without a knob, or a knob its lock's checks refuse."""
    spec = require_knob(scene)
    try:
        params = dataclasses.replace(
            spec.params, knob_radius_m=knob.radius_m, knob_diameter_m=knob.diameter_m
        )
    except ValueError as exc:
        raise ValueError(f"knob: {knob} does not fit {scene.name}: {exc}") from None
    shift = _grasp_position(dataclasses.replace(spec, params=params), scene.rig)
    shift -= _grasp_position(spec, scene.rig)
    if abs(shift[2]) > 1e-6:  # the knob points level at the closed lock; say so if not
        raise ValueError(f"knob: {scene.name}'s grasp would move {shift[2]:g} m up")
    pose = params.pose
    moved = dataclasses.replace(
        params,
        pose=dataclasses.replace(pose, x_m=pose.x_m - shift[0], y_m=pose.y_m - shift[1]),
    )
    return build_scene(scene.name, dataclasses.replace(spec, params=moved), scene.rig)


def _grasp_position(spec: MechanismSpec, rig: RigConfig) -> NDArray[np.float64]:
    """Where ``spec``'s grasp site is in the base frame, the lock closed [m]."""
    mj_spec, mechanism = rig_with_mechanism(spec, rig)
    model = mj_spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return np.array(data.site_xpos[model.site(mechanism.full(mechanism.grasp_site)).id])
