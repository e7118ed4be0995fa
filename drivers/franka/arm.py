"""The Panda over libfranka's FCI (``pylibfranka``) behind the ``Arm`` interface.

Each ``read_once`` is one ``ActiveControl.readOnce``: it blocks until the robot's next 1 kHz
state packet. Each ``write_once`` is one ``writeOnce``, after our own rate limiting (torque
rate 1000 Nm/s; velocity jerk and acceleration, see ``rate_limit``) so that the command sent,
which ``write_once`` returns, is one the robot accepts. ``stop_control`` ramps the command to
zero before it ends the motion, so stopping never causes a discontinuity reflex.

A reflex (libfranka ``ControlException``) becomes a ControlError with libfranka's error names;
the arm then refuses control until ``recover()`` (libfranka ``automatic_error_recovery``). A
lost connection (libfranka ``NetworkException``: the robot or its server went away) becomes
a DeviceConnectionError, and every later call raises it until ``close()`` and ``connect()``.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from drivers.arm import (
    DOF,
    Arm,
    ArmCommand,
    ArmModel,
    ArmState,
    CartesianVelocityCommand,
    ControlMode,
    JointVelocityCommand,
    TorqueCommand,
)
from drivers.config import ConfigError, Host, Transform
from drivers.errors import ControlError, DeviceConnectionError, DriverError
from drivers.franka._libfranka import (
    arm_state,
    column_major,
    error_names,
    libfranka,
    matrix4,
    names_in_message,
    translate,
)
from drivers.franka.loop import TICK_S, LoopReport, LoopStats, RealtimeSection, SchedulerSnapshot
from drivers.franka.model import FrankaModel
from drivers.franka.rate_limit import CARTESIAN_LIMITS, JOINT_LIMITS, VelocityRateLimiter
from drivers.schema import Finite, Flag, Integer, array_of, limits, validated

#: The Panda's address on its FCI network (Franka's default).
DEFAULT_ROBOT_IP = "172.16.0.2"
#: Robot ticks to wait for the errors to clear after automatic error recovery.
_RECOVERY_SETTLE_TICKS = 100


class FrankaArm(Arm):
    """Args:
    robot_ip: Address of the robot's FCI interface (the arm's base, not the Desk/Control PC).
    realtime: ``"enforce"`` (a real robot: libfranka refuses to run without real-time
        scheduling) or ``"ignore"`` (a simulator such as franky-sim on a normal kernel).
    velocity_controller: The robot's internal controller for velocity commands:
        ``"joint_impedance"`` (libfranka's default) or ``"cartesian_impedance"``.
    flange_to_ee: End-effector frame (4, 4) in flange coordinates. None keeps the one set in
        Desk (for the Franka Hand: 0.1034 m along z, rotated −45° about z).
    load_mass_kg, load_com_m, load_inertia_kg_m2: A load beyond Desk's end effector (e.g. the
        F/T sensor and its adapter): mass [kg], centre of mass (3,) in the flange frame [m],
        inertia (3, 3) about it [kg·m²]. Not sent when the mass is 0.
    collision_torque_nm: Joint torque thresholds (7,) [Nm] for the collision reflex, or None to
        keep the robot's. Used as libfranka's lower and upper thresholds.
    collision_force_n: Cartesian thresholds (6,) [N, Nm], or None to keep the robot's.
    stop_ramp_s: Longest time ``stop_control`` spends ramping the command to zero [s].
    tune_process: Disable the garbage collector and shorten the GIL switch interval while
        control runs (see ``drivers.franka.loop.RealtimeSection``).
    rt_priority: SCHED_FIFO priority of the thread running the control loop, while it runs
        (libfranka's own choice is the maximum, 99). Required with ``"enforce"``; with
        ``"ignore"`` used where the system allows it, like libfranka does.
    """

    backend = "franka"

    @validated(ConfigError)
    def __init__(
        self,
        robot_ip: Host = DEFAULT_ROBOT_IP,
        realtime: Literal["enforce", "ignore"] = "enforce",
        velocity_controller: Literal["joint_impedance", "cartesian_impedance"] = "joint_impedance",
        flange_to_ee: Transform | None = None,
        load_mass_kg: Annotated[Finite, limits(0.0, 3.0, "kg")] = 0.0,
        load_com_m: Annotated[ArrayLike, array_of((3,))] = (0.0, 0.0, 0.0),
        load_inertia_kg_m2: Annotated[ArrayLike, array_of((3, 3))] | None = None,
        collision_torque_nm: Annotated[ArrayLike, array_of((DOF,))] | None = None,
        collision_force_n: Annotated[ArrayLike, array_of((6,))] | None = None,
        stop_ramp_s: Annotated[Finite, limits(0.0, 10.0, "s")] = 1.0,
        tune_process: Flag = True,
        rt_priority: Annotated[Integer, limits(1, 99)] = 99,
    ) -> None:
        super().__init__()
        self._robot_ip = robot_ip
        self._realtime = realtime
        self._velocity_controller = velocity_controller
        self._ee_request = None if flange_to_ee is None else np.asarray(flange_to_ee)
        self._load_mass = load_mass_kg
        self._load_com = np.asarray(load_com_m)
        self._load_inertia = (
            np.zeros((3, 3)) if load_inertia_kg_m2 is None else np.asarray(load_inertia_kg_m2)
        )
        self._collision_torque = (
            None if collision_torque_nm is None else np.asarray(collision_torque_nm)
        )
        self._collision_force = None if collision_force_n is None else np.asarray(collision_force_n)
        if (self._collision_torque is None) != (self._collision_force is None):
            missing = (
                "collision_force_n" if self._collision_force is None else "collision_torque_nm"
            )
            raise ConfigError(missing, "collision thresholds come as a pair: give both or neither")
        self._stop_ramp_ticks = int(stop_ramp_s / TICK_S)
        priority = rt_priority
        self._realtime_section = RealtimeSection(
            tune_interpreter=tune_process,
            fifo_priority=priority,
            fifo_required=self._realtime == "enforce",
        )

        self._robot: Any = None
        self._ctl: Any = None
        self._mode = ControlMode.TORQUE
        self._model: FrankaModel | None = None
        self._flange_to_ee = np.eye(4)
        self._latest: ArmState | None = None
        self._latest_raw: Any = None
        self._errors: tuple[str, ...] = ()
        self._lost: str | None = None
        self._stats = LoopStats()
        self._tau_last = np.zeros(DOF)
        self._joint_limiter = VelocityRateLimiter(JOINT_LIMITS)
        self._twist_limiter = VelocityRateLimiter(CARTESIAN_LIMITS)

    # -- properties -------------------------------------------------------------------------
    @property
    def model(self) -> ArmModel:
        self._require_connected()
        assert self._model is not None
        return self._model

    @property
    def flange_to_ee(self) -> NDArray[np.float64]:
        return self._flange_to_ee.copy()

    @property
    def robot_ip(self) -> str:
        return self._robot_ip

    def loop_report(self) -> LoopReport:
        """Loop rate and command success rate of the current (or last) control session."""
        return self._stats.report()

    # -- lifecycle --------------------------------------------------------------------------
    def _connect(self) -> None:
        lf = libfranka()
        mode = (
            lf.RealtimeConfig.kEnforce if self._realtime == "enforce" else lf.RealtimeConfig.kIgnore
        )
        self._lost = None
        # The Robot lives in self._robot only: libfranka has no close(), the connection ends
        # when the object is freed, and a local kept alive by a traceback would hold it open.
        scheduler = SchedulerSnapshot.take()
        try:
            self._robot = lf.Robot(self._robot_ip, mode)
        except lf.RealtimeException as exc:
            raise translate(exc, f"connecting to the Panda at {self._robot_ip}") from None
        except Exception as exc:
            raise DeviceConnectionError(
                f"cannot reach the Panda's FCI at {self._robot_ip}: {exc} (is the robot on, FCI "
                "activated in Desk, the joints unlocked, and this PC on the robot's network?)"
            ) from None
        finally:
            # libfranka raised this thread to SCHED_FIFO 99; the control session sets its own.
            scheduler.restore()
        try:
            self._configure()
            state = self._robot.read_once()
            scratch = self._robot.read_once()
            model = self._robot.load_model()
        except Exception as exc:
            self._robot = None
            raise translate(exc, f"setting up the Panda at {self._robot_ip}") from None
        self._flange_to_ee = matrix4(state.F_T_EE)
        self._latest_raw = state
        self._latest = arm_state(state)
        self._errors = self._latest.errors
        self._model = FrankaModel(model, self._raw_for, scratch)
        self._model.set_load_from(state)

    def _configure(self) -> None:
        if self._collision_torque is not None and self._collision_force is not None:
            torque, force = self._collision_torque.tolist(), self._collision_force.tolist()
            self._robot.set_collision_behavior(torque, torque, force, force)
        if self._ee_request is not None:
            f_t_ne = matrix4(self._robot.read_once().F_T_NE)
            self._robot.set_EE(column_major(np.linalg.inv(f_t_ne) @ self._ee_request))
        if self._load_mass > 0.0:
            self._robot.set_load(
                self._load_mass, self._load_com.tolist(), column_major_3(self._load_inertia)
            )

    def _close(self) -> None:
        self._ctl = None
        self._robot = None  # libfranka closes the connection when the Robot is destroyed
        self._model = None

    # -- state ------------------------------------------------------------------------------
    def _raw_for(self, state: ArmState) -> Any | None:
        return self._latest_raw if state is self._latest else None

    def _read_state(self) -> ArmState:
        self._check_link()
        if self._ctl is not None and self._latest is not None:
            return self._latest  # libfranka forbids read_once while a control session runs
        try:
            raw = self._robot.read_once()
        except Exception as exc:
            raise self._failed(exc, "reading the robot state") from None
        self._latest_raw = raw
        self._latest = arm_state(raw)
        return self._latest

    # -- control ----------------------------------------------------------------------------
    def _start_control(self, mode: ControlMode) -> None:
        self._check_link()
        state = self._read_state()
        if state.errors or self._errors:
            raise ControlError(
                state.errors or self._errors, "the arm is in a reflex; call recover() first"
            )
        lf = libfranka()
        controller = (
            lf.ControllerMode.JointImpedance
            if self._velocity_controller == "joint_impedance"
            else lf.ControllerMode.CartesianImpedance
        )
        self._realtime_section.__enter__()  # before the robot moves: it may refuse
        try:
            if mode is ControlMode.TORQUE:
                self._ctl = self._robot.start_torque_control()
            elif mode is ControlMode.JOINT_VELOCITY:
                self._ctl = self._robot.start_joint_velocity_control(controller)
            else:
                self._ctl = self._robot.start_cartesian_velocity_control(controller)
        except Exception as exc:
            self._realtime_section.__exit__(None, None, None)
            raise self._failed(exc, f"starting {mode.value} control") from None
        self._mode = mode
        self._tau_last[:] = 0.0
        self._joint_limiter.reset()
        self._twist_limiter.reset()
        self._stats.reset()

    def _read_once(self) -> ArmState:
        self._active_ctl()
        try:
            # No local reference to the ActiveControl: on a failure _failed() drops the last
            # one, which ends libfranka's session and frees the robot for read_once().
            raw, elapsed = self._ctl.readOnce()
        except Exception as exc:
            raise self._failed(exc, "reading the control tick") from None
        self._stats.tick(elapsed.to_sec(), raw.control_command_success_rate)
        state = arm_state(raw)
        self._latest_raw = raw
        self._latest = state
        if state.errors:  # the robot reports a reflex before libfranka raises on the next write
            self._abandon_session(state.errors)
            raise ControlError(state.errors, "reflex: the robot stopped the motion")
        return state

    def _write_once(self, command: ArmCommand) -> ArmCommand:
        self._active_ctl()
        lf = libfranka()
        applied: ArmCommand
        if isinstance(command, TorqueCommand):
            tau = self._limit_torque(command.tau_nm)
            wire: Any = lf.Torques(tau.tolist())
            applied = TorqueCommand(tau)
        elif isinstance(command, JointVelocityCommand):
            dq = self._joint_limiter.step(command.dq_rad_per_s)
            wire = lf.JointVelocities(dq.tolist())
            applied = JointVelocityCommand(dq)
        else:
            assert isinstance(command, CartesianVelocityCommand)
            twist = self._twist_limiter.step(command.twist)
            wire = lf.CartesianVelocities(twist.tolist())
            applied = CartesianVelocityCommand(twist)
        try:
            self._ctl.writeOnce(wire)
        except Exception as exc:
            raise self._failed(exc, "writing the control command") from None
        if isinstance(applied, TorqueCommand):
            self._tau_last = applied.tau_nm
        return applied

    def _limit_torque(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        """Clip the change from the last command to 1000 Nm/s (libfranka's kMaxTorqueRate).
        (np.clip costs ~20 µs on a 7-vector; this ~2 µs.)"""
        step = self.limits.dtau_max_nm_per_s * TICK_S
        last = self._tau_last
        return np.minimum(np.maximum(tau, last - step), last + step)

    def _stop_control(self) -> None:
        """Ramp the command to zero, then finish the motion. Never raises: errors on the way
        are kept (``read_state().errors``, or the lost link) for the next call to report."""
        try:
            if self._ctl is not None:
                self._finish()
        except DriverError:
            pass
        finally:
            self._ctl = None
            self._realtime_section.__exit__(None, None, None)

    def _finish(self) -> None:
        lf = libfranka()
        for _ in range(self._stop_ramp_ticks):
            if self._at_rest():
                break
            self._ramp_tick()
        zero7 = [0.0] * DOF
        last: Any
        if self._mode is ControlMode.TORQUE:
            last = lf.Torques(zero7)
        elif self._mode is ControlMode.JOINT_VELOCITY:
            last = lf.JointVelocities(zero7)
        else:
            last = lf.CartesianVelocities([0.0] * 6)
        last.motion_finished = True
        try:
            self._ctl.readOnce()
            self._ctl.writeOnce(last)
        except Exception as exc:
            self._note_failure(exc, "finishing the motion")

    def _at_rest(self) -> bool:
        if self._mode is ControlMode.TORQUE:
            return bool(np.abs(self._tau_last).max() < 1e-9)
        limiter = (
            self._joint_limiter if self._mode is ControlMode.JOINT_VELOCITY else self._twist_limiter
        )
        return limiter.at_rest()

    def _ramp_tick(self) -> None:
        lf = libfranka()
        try:
            self._ctl.readOnce()
            if self._mode is ControlMode.TORQUE:
                self._tau_last = self._limit_torque(np.zeros(DOF))
                self._ctl.writeOnce(lf.Torques(self._tau_last.tolist()))
            elif self._mode is ControlMode.JOINT_VELOCITY:
                dq = self._joint_limiter.step(np.zeros(DOF))
                self._ctl.writeOnce(lf.JointVelocities(dq.tolist()))
            else:
                twist = self._twist_limiter.step(np.zeros(6))
                self._ctl.writeOnce(lf.CartesianVelocities(twist.tolist()))
        except Exception as exc:
            self._note_failure(exc, "ramping the command down")
            raise DriverError("stop ramp interrupted") from None

    def _recover(self) -> None:
        self._check_link()
        try:
            self._robot.automatic_error_recovery()
            # A state packet already on its way may predate the recovery: read until the
            # errors clear, for up to _RECOVERY_SETTLE_TICKS robot ticks.
            for _ in range(_RECOVERY_SETTLE_TICKS):
                raw = self._robot.read_once()
                if not raw.current_errors:
                    break
        except Exception as exc:
            raise self._failed(exc, "automatic error recovery") from None
        self._latest_raw = raw
        self._latest = arm_state(raw)
        self._errors = self._latest.errors
        if self._errors:
            raise ControlError(self._errors, "still present after automatic error recovery")

    # -- failures ---------------------------------------------------------------------------
    def _active_ctl(self) -> Any:
        self._check_link()
        if self._errors:
            raise ControlError(self._errors, "the arm is in a reflex; call recover()")
        if self._ctl is None:
            raise ControlError(
                ("control_session_ended",), "the control session ended; start_control() again"
            )
        return self._ctl

    def _check_link(self) -> None:
        if self._lost is not None:
            raise DeviceConnectionError(
                f"connection to the Panda at {self._robot_ip} was lost ({self._lost}); "
                "close() and connect() again"
            )

    def _failed(self, exc: BaseException, doing: str) -> BaseException:
        """Translate, and record what the failure means for the session."""
        self._note_failure(exc, doing)
        error = translate(exc, doing)
        if isinstance(error, ControlError) and self._errors:
            return ControlError(self._errors, f"{doing}: {exc}")  # the robot's own names
        return error

    def _note_failure(self, exc: BaseException, doing: str) -> None:
        error = translate(exc, doing)
        if isinstance(error, DeviceConnectionError):
            self._lost = str(exc)
            self._abandon_session(self._errors)
        elif isinstance(error, ControlError):
            self._abandon_session(())  # first: the robot answers read_once only after this
            self._abandon_session(self._reflex_names(exc))

    def _reflex_names(self, exc: BaseException) -> tuple[str, ...]:
        """libfranka names of a reflex: from the robot's last motion errors, else the text."""
        try:
            raw = self._robot.read_once()
            names = error_names(raw.last_motion_errors) or error_names(raw.current_errors)
        except Exception:  # the names are a courtesy; the exception text still has them
            names = ()
        return names or names_in_message(str(exc)) or ("control_exception",)

    def _abandon_session(self, errors: tuple[str, ...]) -> None:
        self._errors = errors
        self._ctl = None
        self._realtime_section.__exit__(None, None, None)


def column_major_3(matrix: NDArray[np.float64]) -> list[float]:
    """A (3, 3) matrix as 9 numbers, column-major (libfranka's inertia layout)."""
    return [float(x) for x in np.asarray(matrix).reshape(-1, order="F")]
