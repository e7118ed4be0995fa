"""The arm interface (Franka Panda class): state, model, commands and the 1 kHz control cycle.

Frames: ``base`` is the robot base (Panda ``link0``); ``ee`` is the tool centre point, fixed to
the flange by ``Arm.flange_to_ee``. Twists and Jacobian rows are [linear (3); angular (3)] in
the base frame. Units are SI: m, rad, s, N, Nm.

The control cycle mirrors libfranka's ``ActiveControl``: ``start_control(mode)``, then
``read_once()`` (blocks until the next tick) and ``write_once(command)`` once per tick, then
``stop_control()``. Torque commands exclude gravity: the arm compensates its own weight, as
the Panda does.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from drivers.device import Device
from drivers.errors import InvalidCommandError
from drivers.panda.limits import PANDA_LIMITS, PandaLimits
from drivers.validation import bounded_vector

DOF = 7


class ControlMode(StrEnum):
    """What ``write_once`` accepts while control is active."""

    TORQUE = "torque"
    JOINT_VELOCITY = "joint_velocity"
    CARTESIAN_VELOCITY = "cartesian_velocity"


@dataclass(frozen=True, slots=True)
class ArmState:
    """The arm at one instant.

    Attributes:
        time_s: Device clock [s] (sim time in sim, robot time on the Panda).
        q: Joint positions (7,) [rad].
        dq: Joint velocities (7,) [rad/s].
        tau_j: Measured link-side joint torques (7,) [Nm], gravity included.
        tau_j_d: Last commanded torques (7,) [Nm], gravity excluded.
        tau_ext: Estimated external joint torques (7,) [Nm] (libfranka ``tau_ext_hat_filtered``).
        ee_pose: End-effector pose (4, 4) in the base frame (libfranka ``O_T_EE``).
        errors: Names of active reflex errors; empty when the arm is healthy.
    """

    time_s: float
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    tau_j: NDArray[np.float64]
    tau_j_d: NDArray[np.float64]
    tau_ext: NDArray[np.float64]
    ee_pose: NDArray[np.float64]
    errors: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class TorqueCommand:
    """Joint torques (7,) [Nm] on top of the arm's own gravity compensation."""

    tau_nm: NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class JointVelocityCommand:
    """Joint velocities (7,) [rad/s], tracked by the arm's internal controller."""

    dq_rad_per_s: NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class CartesianVelocityCommand:
    """End-effector twist (6,) [m/s, rad/s] in the base frame."""

    twist: NDArray[np.float64]


ArmCommand = TorqueCommand | JointVelocityCommand | CartesianVelocityCommand

_MODE_OF: dict[type, ControlMode] = {
    TorqueCommand: ControlMode.TORQUE,
    JointVelocityCommand: ControlMode.JOINT_VELOCITY,
    CartesianVelocityCommand: ControlMode.CARTESIAN_VELOCITY,
}


def validate_arm_command(command: object, limits: PandaLimits = PANDA_LIMITS) -> ArmCommand:
    """Return ``command`` checked (shape, finiteness, limits), or raise InvalidCommandError
    naming the field. Array fields come back as float64 vectors."""
    if isinstance(command, TorqueCommand):
        tau = bounded_vector("tau_nm", command.tau_nm, DOF, limits.tau_max_nm, "Nm")
        return command if tau is command.tau_nm else TorqueCommand(tau)
    if isinstance(command, JointVelocityCommand):
        dq = bounded_vector(
            "dq_rad_per_s", command.dq_rad_per_s, DOF, limits.dq_max_rad_per_s, "rad/s"
        )
        return command if dq is command.dq_rad_per_s else JointVelocityCommand(dq)
    if isinstance(command, CartesianVelocityCommand):
        twist = bounded_vector("twist", command.twist, 6, limits.twist_max, "m/s or rad/s")
        return command if twist is command.twist else CartesianVelocityCommand(twist)
    raise InvalidCommandError("command", f"unknown command type {type(command).__name__}")


class ArmModel:
    """Dynamics and kinematics evaluated at a state, as libfranka's ``Model`` offers them."""

    @abstractmethod
    def ee_jacobian(self, state: ArmState) -> NDArray[np.float64]:
        """Geometric Jacobian (6, 7) of the end effector in the base frame."""

    @abstractmethod
    def coriolis(self, state: ArmState) -> NDArray[np.float64]:
        """Coriolis and centrifugal torques C(q, dq)·dq (7,) [Nm]."""

    @abstractmethod
    def gravity(self, state: ArmState) -> NDArray[np.float64]:
        """Gravity torques g(q) (7,) [Nm]. The arm already compensates these in torque mode."""

    @abstractmethod
    def mass(self, state: ArmState) -> NDArray[np.float64]:
        """Joint-space inertia matrix M(q) (7, 7) [kg·m²]."""


@dataclass
class _ControlSession:
    mode: ControlMode
    ticks: int = 0
    last_command: ArmCommand | None = field(default=None)


class Arm(Device):
    """A 7-DoF torque-controlled arm. Backends implement the ``_``-prefixed hooks.

    The base class owns the checks every backend shares: connection, control-mode
    bookkeeping, and command validation (shape, finiteness, limits) before anything
    reaches the hardware.
    """

    limits: PandaLimits = PANDA_LIMITS
    #: Whether ``read_once`` returns at once, so that the caller paces the ticks (a mock arm);
    #: otherwise it waits for the arm's own next tick.
    paced_by_caller: bool = False

    def __init__(self) -> None:
        super().__init__()
        self._session: _ControlSession | None = None

    @property
    def real_time(self) -> bool:
        """Whether the ticks follow the wall clock (a simulation may run as fast as it can)."""
        return True

    # -- public API -------------------------------------------------------------------------
    @property
    @abstractmethod
    def model(self) -> ArmModel:
        """The arm's dynamic model."""

    @property
    @abstractmethod
    def flange_to_ee(self) -> NDArray[np.float64]:
        """End-effector frame (4, 4) in flange coordinates (libfranka ``F_T_EE``)."""

    @property
    def control_mode(self) -> ControlMode | None:
        """The active control mode, or None when no control session is running."""
        return None if self._session is None else self._session.mode

    def read_state(self) -> ArmState:
        """The current state, without waiting for a tick. Works inside or outside control."""
        self._require_connected()
        return self._read_state()

    def start_control(self, mode: ControlMode) -> None:
        """Begin a 1 kHz control session. Raises ControlError if the arm is in a reflex."""
        self._require_connected()
        if self._session is not None:
            raise InvalidCommandError("mode", f"control already active ({self._session.mode})")
        self._start_control(ControlMode(mode))
        self._session = _ControlSession(ControlMode(mode))

    def read_once(self) -> ArmState:
        """Block until the next control tick and return the state at it."""
        session = self._active()
        state = self._read_once()
        session.ticks += 1
        return state

    def write_once(self, command: ArmCommand) -> ArmCommand:
        """Validate and send this tick's command. Returns the command actually applied
        (after the device's own rate limiting). Raises InvalidCommandError, applying nothing."""
        session = self._active()
        expected = _MODE_OF.get(type(command))
        if expected is not None and expected is not session.mode:
            raise InvalidCommandError(
                "command", f"{type(command).__name__} sent in {session.mode.value} mode"
            )
        checked = validate_arm_command(command, self.limits)
        applied = self._write_once(checked)
        session.last_command = applied
        return applied

    def stop_control(self) -> None:
        """End the control session; the arm holds still (brakes on a Panda). Idempotent."""
        if self._session is not None:
            self._session = None
            self._stop_control()

    def recover(self) -> None:
        """Clear reflex errors (libfranka ``automatic_error_recovery``)."""
        self._require_connected()
        self.stop_control()
        self._recover()

    def close(self) -> None:
        if self.is_connected:
            self.stop_control()
        super().close()

    def _active(self) -> _ControlSession:
        self._require_connected()
        if self._session is None:
            raise InvalidCommandError("mode", "no control session; call start_control() first")
        return self._session

    # -- backend hooks ----------------------------------------------------------------------
    @abstractmethod
    def _read_state(self) -> ArmState: ...

    @abstractmethod
    def _start_control(self, mode: ControlMode) -> None: ...

    @abstractmethod
    def _read_once(self) -> ArmState: ...

    @abstractmethod
    def _write_once(self, command: ArmCommand) -> ArmCommand: ...

    @abstractmethod
    def _stop_control(self) -> None: ...

    @abstractmethod
    def _recover(self) -> None: ...
