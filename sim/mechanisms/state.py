"""A mechanism bound to a compiled model: its ground truth, and its forward kinematics.

Only experiments, oracles and the scripted teacher read this; policies never do.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.mechanisms.base import Mechanism
from sim.mechanisms.grasp import GRASP_EQUALITY, fingers_touching


def _pose(pos: NDArray[np.float64], mat: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.eye(4)
    out[:3, :3] = mat.reshape(3, 3)
    out[:3, 3] = pos
    return out


class MechanismState:
    """Joint addresses, the grasp body and site of ``mechanism`` in ``model``."""

    def __init__(self, model: mujoco.MjModel, mechanism: Mechanism) -> None:
        self.model = model
        self.mechanism = mechanism
        self.qpos_adr = {
            j: int(model.joint(mechanism.full(j)).qposadr[0]) for j in mechanism.joints
        }
        self.dof_adr = {j: int(model.joint(mechanism.full(j)).dofadr[0]) for j in mechanism.joints}
        self.grasp_body = int(model.body(mechanism.full(mechanism.grasp_body)).id)
        self.grasp_site = int(model.site(mechanism.full(mechanism.grasp_site)).id)
        self.grasp_equality = int(model.equality(GRASP_EQUALITY).id)
        self._scratch = mujoco.MjData(model)

    def q(self, data: mujoco.MjData) -> dict[str, float]:
        """Joint positions [m or rad] by short name."""
        return {j: float(data.qpos[a]) for j, a in self.qpos_adr.items()}

    def dq(self, data: mujoco.MjData) -> dict[str, float]:
        """Joint velocities [m/s or rad/s] by short name."""
        return {j: float(data.qvel[a]) for j, a in self.dof_adr.items()}

    def grasp_frame(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """The grasp site's pose (4, 4) in the base frame: where the end effector holds."""
        return _pose(data.site_xpos[self.grasp_site], data.site_xmat[self.grasp_site])

    def truth(self, data: mujoco.MjData) -> dict[str, object]:
        """Ground truth as plain data: joints, ``is_open``, the grasp frame, the grasp weld,
        and how many fingers touch the grasped body."""
        q = self.q(data)
        return {
            "mechanism": self.mechanism.name,
            "type": self.mechanism.type_name,
            "joints": q,
            "is_open": self.mechanism.is_open(q),
            "grasp_frame": self.grasp_frame(data).tolist(),
            "grasped": bool(data.eq_active[self.grasp_equality]),
            "fingers_on_knob": len(fingers_touching(self.model, data, self.grasp_body)),
        }

    # -- kinematics at any joint state (a scratch copy; the live data is untouched) ----------
    def _at(self, q: Mapping[str, float]) -> mujoco.MjData:
        scratch = self._scratch
        for j, value in q.items():
            scratch.qpos[self.qpos_adr[j]] = value
        mujoco.mj_kinematics(self.model, scratch)
        return scratch

    def site_pose_at(self, q: Mapping[str, float]) -> NDArray[np.float64]:
        """The grasp site's pose (4, 4) with the mechanism at ``q`` (missing joints: closed)."""
        d = self._at(q)
        return _pose(d.site_xpos[self.grasp_site], d.site_xmat[self.grasp_site])

    def body_pose_at(self, q: Mapping[str, float]) -> NDArray[np.float64]:
        """The grasp body's pose (4, 4) with the mechanism at ``q``."""
        d = self._at(q)
        return _pose(d.xpos[self.grasp_body], d.xmat[self.grasp_body])

    def grasp_jacobian(
        self, q: Mapping[str, float], eps: float = 1e-6
    ) -> dict[str, NDArray[np.float64]]:
        """d(grasp site position)/d(joint) (3,) per joint at ``q``, by central differences."""
        out = {}
        for j in self.mechanism.joints:
            hi, lo = dict(q), dict(q)
            hi[j] = q[j] + eps
            lo[j] = q[j] - eps
            out[j] = (self.site_pose_at(hi)[:3, 3] - self.site_pose_at(lo)[:3, 3]) / (2 * eps)
        return out
