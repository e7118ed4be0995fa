"""Carry a simulation's state from one model to another build of the same scene.

Elements are matched by name: joints (positions, velocities, the solver's warm start),
actuators (controls, activations), equalities (active flags and their data, such as the
brakes' locked positions and the grasp weld's relative pose, which live in the model),
mocap bodies, and named geoms' contact dimension and friction (a reset sets the grasped
knob's in the model: frictionless under the weld, the pads' friction when the hand starts
free, ``sim.mechanisms.grasp``); the time carries over too. An element only the new model
has keeps its initial state, one only the old model had is gone.
"""

from __future__ import annotations

import mujoco

_QPOS_WIDTH = {
    mujoco.mjtJoint.mjJNT_FREE: (7, 6),
    mujoco.mjtJoint.mjJNT_BALL: (4, 3),
    mujoco.mjtJoint.mjJNT_SLIDE: (1, 1),
    mujoco.mjtJoint.mjJNT_HINGE: (1, 1),
}


def carry_state(
    old_model: mujoco.MjModel,
    old_data: mujoco.MjData,
    new_model: mujoco.MjModel,
    new_data: mujoco.MjData,
) -> None:
    """Copy ``old_data``'s state into ``new_data`` (and the equalities' data into
    ``new_model``) wherever the names match; then the caller runs ``mj_forward``."""
    new_data.time = old_data.time
    for j in range(new_model.njnt):
        old = _same(old_model, mujoco.mjtObj.mjOBJ_JOINT, new_model.joint(j).name)
        kind = new_model.jnt_type[j]
        if old < 0 or old_model.jnt_type[old] != kind:
            continue
        nq, nv = _QPOS_WIDTH[mujoco.mjtJoint(kind)]
        a, b = new_model.jnt_qposadr[j], old_model.jnt_qposadr[old]
        new_data.qpos[a : a + nq] = old_data.qpos[b : b + nq]
        a, b = new_model.jnt_dofadr[j], old_model.jnt_dofadr[old]
        new_data.qvel[a : a + nv] = old_data.qvel[b : b + nv]
        new_data.qacc_warmstart[a : a + nv] = old_data.qacc_warmstart[b : b + nv]
    for i in range(new_model.nu):
        old = _same(old_model, mujoco.mjtObj.mjOBJ_ACTUATOR, new_model.actuator(i).name)
        if old < 0:
            continue
        new_data.ctrl[i] = old_data.ctrl[old]
        a, b = new_model.actuator_actadr[i], old_model.actuator_actadr[old]
        n = new_model.actuator_actnum[i]
        if a >= 0 and b >= 0 and n == old_model.actuator_actnum[old]:
            new_data.act[a : a + n] = old_data.act[b : b + n]
    for i in range(new_model.neq):
        old = _same(old_model, mujoco.mjtObj.mjOBJ_EQUALITY, new_model.equality(i).name)
        if old >= 0:
            new_model.eq_data[i] = old_model.eq_data[old]
            new_data.eq_active[i] = old_data.eq_active[old]
    for body in range(new_model.nbody):
        mocap = new_model.body_mocapid[body]
        old = _same(old_model, mujoco.mjtObj.mjOBJ_BODY, new_model.body(body).name)
        if mocap >= 0 and old >= 0 and old_model.body_mocapid[old] >= 0:
            new_data.mocap_pos[mocap] = old_data.mocap_pos[old_model.body_mocapid[old]]
            new_data.mocap_quat[mocap] = old_data.mocap_quat[old_model.body_mocapid[old]]
    for geom in range(new_model.ngeom):
        old = _same(old_model, mujoco.mjtObj.mjOBJ_GEOM, new_model.geom(geom).name)
        if old >= 0:
            new_model.geom_condim[geom] = old_model.geom_condim[old]
            new_model.geom_friction[geom] = old_model.geom_friction[old]


def _same(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str) -> int:
    """The id of element ``name`` in ``model``; -1 when absent or unnamed."""
    return mujoco.mj_name2id(model, kind, name) if name else -1
