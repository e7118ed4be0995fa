"""Scenes by name: the rig alone (``empty``) or the rig with a mechanism.

``load_scene`` accepts ``empty``, a named mechanism instance (``latch_lock_1``,
``cabinet_door``, see ``scene_names()``) or the path of a mechanism spec file
(sim/mechanisms). A mechanism scene starts with the hand at the knob's grasp (moved along
the knob and turned about it by the spec's ``[grasp]``): the arm at the IK solution for
it, and ``prepare`` closing the fingers and welding the grasp.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.mechanisms import Mechanism, MechanismSpec, MechanismState, load_spec, named_instances
from sim.mechanisms.grasp import GraspSetup, add_grasp_weld, place_grasp_site
from sim.reach import limit_margin, solve_ik
from sim.rig import RigConfig, build_rig_spec

if TYPE_CHECKING:
    from sim.appearance.look import Look

#: The Panda's "ready" pose [rad]: elbow up, hand pointing down in front of the robot.
READY_Q = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
#: The hand pitched 45° forward (TCP near (0.54, 0, 0.3) m): the IK seed for front grasps.
FORWARD_Q = np.array([0.0, -0.2, 0.0, -2.7, 0.0, 3.3, np.pi / 4])


#: Sets a freshly reset MjData up (e.g. the knob already in the hand) before the first step.
PrepareFn = Callable[[mujoco.MjModel, mujoco.MjData], None]
#: Reads the mechanism's ground truth (joint positions, ``is_open``) from the live data.
GroundTruthFn = Callable[[mujoco.MjModel, mujoco.MjData], dict[str, object]]


@dataclass
class Scene:
    """A scene before compilation: its spec, where the arm starts, and its mechanism hooks.

    ``mechanism`` and ``mechanism_spec`` are for experiments, oracles and the teacher.
    ``look`` is the randomized look it wears (``sim.appearance``) and ``own`` the scene as
    loaded, in its own look and shape, to go back to; both None while it wears its own.
    """

    name: str
    spec: mujoco.MjSpec
    rig: RigConfig = field(default_factory=RigConfig)
    initial_q: NDArray[np.float64] = field(default_factory=READY_Q.copy)
    prepare: PrepareFn | None = None
    ground_truth: GroundTruthFn | None = None
    mechanism: Mechanism | None = None
    mechanism_spec: MechanismSpec | None = None
    look: Look | None = None
    own: Scene | None = None


def scene_names() -> list[str]:
    """Every named scene."""
    return ["empty", *named_instances()]


class _GroundTruth:
    """``ground_truth(model, data)``, with the model's lookups cached per model."""

    def __init__(self, mechanism: Mechanism) -> None:
        self.mechanism = mechanism
        self._state: MechanismState | None = None

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, object]:
        if self._state is None or self._state.model is not model:
            self._state = MechanismState(model, self.mechanism)
        return self._state.truth(data)


def load_scene(scene: str | Path = "empty", rig: RigConfig | None = None) -> Scene:
    """Build the named scene (or the mechanism spec file at ``scene``). Raises ValueError
    naming an unknown scene, a bad spec parameter, or a grasp out of the arm's reach."""
    name = str(scene)
    rig = rig or RigConfig()
    if name == "empty":
        return Scene(name, build_rig_spec(rig), rig)
    return build_scene(name, load_spec(scene), rig)


def build_scene(name: str, mechanism_spec: MechanismSpec, rig: RigConfig) -> Scene:
    """The scene ``name`` of the rig with ``mechanism_spec``'s mechanism (see ``load_scene``)."""
    spec, mechanism = rig_with_mechanism(mechanism_spec, rig)
    add_grasp_weld(spec, mechanism)
    initial_q = _grasp_posture(spec, mechanism)
    return Scene(
        name,
        spec,
        rig,
        initial_q,
        prepare=GraspSetup(mechanism).prepare,
        ground_truth=_GroundTruth(mechanism),
        mechanism=mechanism,
        mechanism_spec=mechanism_spec,
    )


def rig_with_mechanism(
    mechanism_spec: MechanismSpec, rig: RigConfig
) -> tuple[mujoco.MjSpec, Mechanism]:
    """The rig's spec with ``mechanism_spec``'s mechanism attached and its grasp site placed,
    and the mechanism."""
    mechanism = mechanism_spec.build()
    spec = build_rig_spec(rig)
    mechanism.attach(spec)
    place_grasp_site(spec, mechanism, mechanism_spec.params.grasp)
    return spec, mechanism


def _grasp_posture(spec: mujoco.MjSpec, mechanism: Mechanism) -> NDArray[np.float64]:
    """Arm joint positions that put the end effector on the closed mechanism's grasp site."""
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    site = model.site(mechanism.full(mechanism.grasp_site)).id
    target = np.eye(4)
    target[:3, :3] = data.site_xmat[site].reshape(3, 3)
    target[:3, 3] = data.site_xpos[site]
    # Of the postures that reach the grasp, the one farthest from any joint limit: the trial
    # moves from there.
    solutions, failure = natural_postures(model, target)
    if not solutions:
        raise ValueError(f"{mechanism.name}: {failure}")
    return max(solutions, key=limit_margin)


def natural_postures(
    model: mujoco.MjModel, target: NDArray[np.float64]
) -> tuple[list[NDArray[np.float64]], str]:
    """The arm's postures (7,) that put the end effector at ``target`` (4, 4), solved from
    the natural seeds (hand down or forward, the base turned toward the target, the wrist
    turned either way), and why the last seed that failed did."""
    base_yaw = float(np.arctan2(target[1, 3], target[0, 3]))
    solutions, failure = [], ""
    for posture in (READY_Q, FORWARD_Q):
        for wrist_turn in (0.0, np.pi / 2, -np.pi / 2):
            seed = posture.copy()
            seed[0] = base_yaw
            seed[6] += wrist_turn
            try:
                solutions.append(solve_ik(model, target, seed))
            except ValueError as exc:
                failure = str(exc)
    return solutions, failure
