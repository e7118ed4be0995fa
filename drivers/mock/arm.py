"""A mock Panda: the DH kinematics with decoupled, damped unit-inertia joints.

Torque commands accelerate each joint independently (gravity is compensated as on the
Panda); velocity commands are tracked exactly, rate-limited to the Panda's accelerations.
Time advances 1 ms per ``read_once`` with no waiting. It trips the same reflexes as the
real robot and the sim.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from drivers.arm import (
    Arm,
    ArmCommand,
    ArmModel,
    ArmState,
    CartesianVelocityCommand,
    ControlMode,
    JointVelocityCommand,
    TorqueCommand,
)
from drivers.errors import ControlError
from drivers.panda.kinematics import HAND_TCP_OFFSET_M, joint_frames, pose_jacobian
from drivers.panda.reflex import rate_limit_torque, reflex_errors

READY_Q = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
INERTIA_KG_M2 = np.array([0.5, 0.5, 0.4, 0.4, 0.1, 0.1, 0.05])
DAMPING_NM_S = np.array([1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
DT_S = 0.001


def _hand_tcp() -> NDArray[np.float64]:
    out = np.eye(4)
    c, s = np.cos(-np.pi / 4), np.sin(-np.pi / 4)
    out[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    out[2, 3] = HAND_TCP_OFFSET_M
    return out


class MockArmModel(ArmModel):
    def __init__(self, flange_to_ee: NDArray[np.float64]) -> None:
        self._flange_to_ee = flange_to_ee

    def ee_jacobian(self, state: ArmState) -> NDArray[np.float64]:
        return pose_jacobian(state.q, self._flange_to_ee)[1]

    def coriolis(self, state: ArmState) -> NDArray[np.float64]:
        return np.zeros(7)

    def gravity(self, state: ArmState) -> NDArray[np.float64]:
        return np.zeros(7)

    def mass(self, state: ArmState) -> NDArray[np.float64]:
        return np.diag(INERTIA_KG_M2)


class MockArm(Arm):
    """Args: initial_q: Joint positions (7,) [rad] at connect (the Panda's ready pose)."""

    paced_by_caller = True  # read_once integrates one tick at once, whenever it is called

    def __init__(self, initial_q: NDArray[np.float64] | None = None) -> None:
        super().__init__()
        self._q0 = READY_Q.copy() if initial_q is None else np.asarray(initial_q, dtype=float)
        self._flange_to_ee = _hand_tcp()
        self._model = MockArmModel(self._flange_to_ee)

    @property
    def model(self) -> ArmModel:
        return self._model

    @property
    def flange_to_ee(self) -> NDArray[np.float64]:
        return self._flange_to_ee.copy()

    def _connect(self) -> None:
        self._time = 0.0
        self._q = self._q0.copy()
        self._dq = np.zeros(7)
        self._tau_d = np.zeros(7)
        self._dq_d = np.zeros(7)
        self._mode: ControlMode | None = None
        self._errors: tuple[str, ...] = ()

    def _close(self) -> None:
        pass

    def _read_state(self) -> ArmState:
        pose = joint_frames(self._q)[-1] @ self._flange_to_ee
        return ArmState(
            self._time,
            self._q.copy(),
            self._dq.copy(),
            self._tau_d.copy(),
            self._tau_d.copy(),
            np.zeros(7),
            pose,
            self._errors,
        )

    def _start_control(self, mode: ControlMode) -> None:
        if self._errors:
            raise ControlError(self._errors, "call recover() first")
        self._mode = mode
        self._tau_d[:] = 0.0
        self._dq_d[:] = 0.0

    def _read_once(self) -> ArmState:
        if self._errors:
            raise ControlError(self._errors, "the arm is in a reflex; call recover()")
        if self._mode is ControlMode.TORQUE:
            self._dq += DT_S * (self._tau_d - DAMPING_NM_S * self._dq) / INERTIA_KG_M2
        else:
            self._dq = self._dq_d.copy()
        self._q += DT_S * self._dq
        self._time += DT_S
        errors = reflex_errors(self._q, self._dq, self.limits)
        if errors:
            self._errors = errors
            self._dq[:] = 0.0
            raise ControlError(errors, "reflex: the arm stopped")
        return self._read_state()

    def _write_once(self, command: ArmCommand) -> ArmCommand:
        if isinstance(command, TorqueCommand):
            self._tau_d = rate_limit_torque(command.tau_nm, self._tau_d, DT_S, self.limits)
            return TorqueCommand(self._tau_d.copy())
        if isinstance(command, CartesianVelocityCommand):
            jac = self._model.ee_jacobian(self._read_state())
            target = jac.T @ np.linalg.solve(jac @ jac.T + 1e-3 * np.eye(6), command.twist)
        else:
            assert isinstance(command, JointVelocityCommand)
            target = command.dq_rad_per_s
        step = self.limits.ddq_max_rad_per_s2 * DT_S
        self._dq_d = np.clip(target, self._dq_d - step, self._dq_d + step)
        return (
            command
            if isinstance(command, CartesianVelocityCommand)
            else JointVelocityCommand(self._dq_d.copy())
        )

    def _stop_control(self) -> None:
        self._mode = None
        self._dq[:] = 0.0
        self._tau_d[:] = 0.0

    def _recover(self) -> None:
        self._errors = ()
