"""Velocity impedance: follow a commanded twist with a spring-damper to a moving reference.

The reference pose advances with the commanded twist; it may lead the end effector by at
most ``max_lead_m`` / ``max_lead_rad``, so a blocked motion presses with a bounded force
(stiffness × lead) instead of winding up.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from controller.laws.cartesian_impedance import CartesianImpedance, ImpedanceGains
from controller.laws.model_terms import ModelTerms
from controller.laws.pose_error import rotation_error
from drivers.arm import ArmState
from drivers.spatial import so3_exp


class VelocityImpedance:
    """Args:
    gains: Impedance of the spring to the reference.
    max_lead_m, max_lead_rad: How far the reference may run ahead of the end effector.
    """

    def __init__(
        self,
        gains: ImpedanceGains | None = None,
        max_lead_m: float = 0.01,
        max_lead_rad: float = 0.1,
    ) -> None:
        self.impedance = CartesianImpedance(gains)
        self.max_lead_m = max_lead_m
        self.max_lead_rad = max_lead_rad
        self.reference: NDArray[np.float64] | None = None

    def reset(self, pose: NDArray[np.float64]) -> None:
        """Start the reference at ``pose`` (4, 4)."""
        self.reference = pose.copy()

    def torques(
        self, state: ArmState, terms: ModelTerms, twist: NDArray[np.float64], dt_s: float
    ) -> NDArray[np.float64]:
        """Joint torques (7,) [Nm] following ``twist`` (6,) [m/s, rad/s] over a tick of ``dt_s``."""
        if self.reference is None:
            self.reset(state.ee_pose)
        ref = self.reference
        assert ref is not None
        ref[:3, 3] += twist[:3] * dt_s
        ref[:3, :3] = so3_exp(twist[3:] * dt_s) @ ref[:3, :3]
        lead = ref[:3, 3] - state.ee_pose[:3, 3]
        distance = float(np.linalg.norm(lead))
        if distance > self.max_lead_m:
            ref[:3, 3] = state.ee_pose[:3, 3] + lead * (self.max_lead_m / distance)
        rot_lead = rotation_error(ref[:3, :3], state.ee_pose[:3, :3])
        angle = float(np.linalg.norm(rot_lead))
        if angle > self.max_lead_rad:
            ref[:3, :3] = so3_exp(rot_lead * (self.max_lead_rad / angle)) @ state.ee_pose[:3, :3]
        return self.impedance.torques(state, terms, ref, target_twist=twist)
