"""The known grasp every trial starts from: fingers closed on the knob, then a weld.

A trial that starts with the hand free (a grasp demonstration, visual augmentation, the
servo) has no weld: whatever the fingers then hold, they hold by friction. So the knob's
contact with the pads is set with the start: frictionless (``KNOB_CONTACT``, condim 1) under
the weld, the pads' own friction (condim 4, ``PAD_FRICTION``) when free.

A finger grasp alone slips 0.6–0.9 mm under 30 N (docs/architecture.md) and lets the knob spin
between the pads while the bolt turns, so the grasp is made rigid with a weld equality
between the hand and the grasped body. It is activated only once both finger pads touch the
knob, at the relative pose they hold it in. With the hand welded to a turning knob the
end-effector orientation follows the knob: a controller must not hold orientation stiffly
(docs/architecture.md, Grasps: an orientation hold fights the lift).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim.mechanisms.base import Grasp, Mechanism
from sim.mechanisms.contact import KNOB_CONDIM
from sim.rig.hand import PAD_FRICTION
from sim.rig.names import RigNames
from sim.rig.transforms import quat_wxyz_from_axis_angle

GRASP_EQUALITY = "grasp"
#: Weld time constant: stiff enough that the knob sits within ~0.1 mm of the hand under
#: 50 N, soft enough to stay stable beside the 5 ms wall contacts.
GRASP_SOLREF = (0.005, 1.0)
GRASP_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
#: Each pad starts this far inside the knob's surface, so both touch at reset [m].
SQUEEZE_M = 0.0002
#: The end effector counts as at the grasp within this distance of the grasp site [m].
AT_GRASP_M = 0.002


def add_grasp_weld(spec: mujoco.MjSpec, mechanism: Mechanism) -> None:
    """An inactive weld from the hand to the mechanism's grasped body."""
    spec.add_equality(
        name=GRASP_EQUALITY,
        type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1=RigNames.HAND,
        name2=mechanism.full(mechanism.grasp_body),
        active=False,
        solref=list(GRASP_SOLREF),
        solimp=list(GRASP_SOLIMP),
        data=[0.0] * 12,
    )


def place_grasp_site(spec: mujoco.MjSpec, mechanism: Mechanism, grasp: Grasp) -> None:
    """Move the mechanism's grasp site (the end-effector frame at the grasp) by ``grasp``:
    along the held capsule's axis (positive toward the capsule's end nearer the nominal
    grasp: outward on a knob or a lever) and turned about that axis, which runs through the
    site (right-handed about that direction). The hand starts there, so the grasp on the
    part itself differs (a longer or shorter lever on a knob, the hand tilted about it); the
    part is a capsule, so the pads still close on it. Raises ValueError if the site is not
    on the capsule's body."""
    if grasp.along_m == 0.0 and grasp.about_deg == 0.0:
        return
    model = spec.compile()
    site = model.site(mechanism.full(mechanism.grasp_site))
    geom = model.geom(mechanism.full(mechanism.grasp_geom))
    if int(site.bodyid[0]) != int(geom.bodyid[0]):
        raise ValueError(f"{mechanism.name}: the grasp site is not on the body of the held part")
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, geom.quat)
    axis = rot.reshape(3, 3)[:, 2]  # a capsule's axis is its z (body frame)
    if float(axis @ (site.pos - geom.pos)) < 0.0:
        axis = -axis  # positive along: toward the capsule's end nearer the grasp (outward)
    turn_wxyz = quat_wxyz_from_axis_angle(
        (float(axis[0]), float(axis[1]), float(axis[2])), float(np.deg2rad(grasp.about_deg))
    )
    quat_wxyz = np.zeros(4)
    mujoco.mju_mulQuat(quat_wxyz, turn_wxyz, site.quat)  # turned about the axis (body frame)
    target = spec.site(mechanism.full(mechanism.grasp_site))
    target.pos = site.pos + grasp.along_m * axis
    target.quat = quat_wxyz


def _pad_inner_offset(model: mujoco.MjModel, finger: int) -> float:
    """How far a pad's gripping face sits from its finger joint's zero [m]: the finger geom
    nearest the hand's centre line is the pad."""
    start, count = model.body_geomadr[finger], model.body_geomnum[finger]
    offsets = [
        abs(model.geom_pos[g][1]) - model.geom_size[g][1] for g in range(start, start + count)
    ]
    return float(min(offsets))


def _open_fingers(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Both fingers at their widest, the gripper's servo holding them there."""
    actuator = model.actuator(RigNames.GRIPPER_ACTUATOR).id
    widest_m = float(model.actuator_ctrlrange[actuator][1])
    for joint in RigNames.FINGER_JOINTS:
        data.qpos[model.joint(joint).qposadr[0]] = widest_m / 2
    data.ctrl[actuator] = widest_m


def set_knob_friction(model: mujoco.MjModel, mechanism: Mechanism, physical: bool) -> None:
    """The grasped knob's contact with the pads: with friction (``physical``, a grasp that
    holds by itself) or frictionless beside the weld (see the module). The knob's contact
    priority makes its condim and friction the pair's."""
    geom = model.geom(mechanism.full(mechanism.grasp_geom)).id
    if physical:
        model.geom_condim[geom] = 4
        model.geom_friction[geom] = PAD_FRICTION
    else:
        model.geom_condim[geom] = KNOB_CONDIM


def fingers_touching(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> set[int]:
    """The finger bodies (ids) in contact with ``body`` now."""
    return bodies_touching(model, data, {model.body(f).id for f in RigNames.FINGERS}, {body})


def bodies_touching(
    model: mujoco.MjModel, data: mujoco.MjData, ours: set[int], theirs: set[int]
) -> set[int]:
    """The bodies of ``ours`` (ids) in contact with one of ``theirs`` now."""
    touching: set[int] = set()
    for contact in data.contact[: data.ncon]:
        a, b = int(model.geom_bodyid[contact.geom1]), int(model.geom_bodyid[contact.geom2])
        touching |= {x for x, y in ((a, b), (b, a)) if x in ours and y in theirs}
    return touching


class GraspSetup:
    """``prepare(model, data)`` for a scene: close the fingers on the knob, then weld."""

    def __init__(self, mechanism: Mechanism) -> None:
        self.mechanism = mechanism

    def prepare(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Grasp if the arm was reset to the grasp posture; a reset to any other posture
        starts with the hand free and open (and the weld off)."""
        mujoco.mj_kinematics(model, data)
        ee = data.site_xpos[model.site(RigNames.EE_SITE).id]
        site = data.site_xpos[model.site(self.mechanism.full(self.mechanism.grasp_site)).id]
        if np.linalg.norm(ee - site) > AT_GRASP_M:
            data.eq_active[model.equality(GRASP_EQUALITY).id] = False
            set_knob_friction(model, self.mechanism, physical=True)
            _open_fingers(model, data)
            return
        set_knob_friction(model, self.mechanism, physical=False)
        fingers = [model.body(f).id for f in RigNames.FINGERS]
        width = self.mechanism.knob_width_m
        for joint, finger in zip(RigNames.FINGER_JOINTS, fingers, strict=True):
            opening = width / 2 - _pad_inner_offset(model, finger) - SQUEEZE_M
            data.qpos[model.joint(joint).qposadr[0]] = max(opening, 0.0)
        mujoco.mj_forward(model, data)
        knob = model.body(self.mechanism.full(self.mechanism.grasp_body)).id
        touching = fingers_touching(model, data, knob)
        if touching != set(fingers):
            raise RuntimeError(
                f"{self.mechanism.name}: the fingers did not close on the knob "
                f"({len(touching)} of 2 touch); the grasp pose is off"
            )
        self._weld(model, data, knob)

    @staticmethod
    def _weld(model: mujoco.MjModel, data: mujoco.MjData, knob: int) -> None:
        """Activate the weld at the hand-to-knob pose the fingers hold now."""
        eq = model.equality(GRASP_EQUALITY).id
        hand = model.body(RigNames.HAND).id
        rot_hand = data.xmat[hand].reshape(3, 3)
        relpos = rot_hand.T @ (data.xpos[knob] - data.xpos[hand])
        # MuJoCo's quaternions (w, x, y, z) in and out, by MuJoCo's own functions.
        hand_inv_wxyz = np.zeros(4)
        mujoco.mju_negQuat(hand_inv_wxyz, data.xquat[hand])
        relquat_wxyz = np.zeros(4)
        mujoco.mju_mulQuat(relquat_wxyz, hand_inv_wxyz, data.xquat[knob])
        model.eq_data[eq, :3] = 0.0  # anchor at the knob body's origin
        model.eq_data[eq, 3:6] = relpos
        model.eq_data[eq, 6:10] = relquat_wxyz
        model.eq_data[eq, 10] = 1.0  # torquescale
        data.eq_active[eq] = True
