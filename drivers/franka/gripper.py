"""The Franka Hand behind the ``Gripper`` interface, over its own network protocol
(``hand_link``; why not pylibfranka's ``Gripper`` is said there).

Each command waits at most ``timeout_s`` for the hand's answer; past it, the motion is
stopped and DeviceTimeoutError raised. ``stop()`` works while a command runs in another
thread: that command then ends with a ControlError ("hand_command_aborted"). The hand's state
has no "moving" flag; ``is_moving`` here is True while one of our commands is in progress.
"""

from __future__ import annotations

import threading
from typing import Annotated

from drivers.config import ConfigError, Host
from drivers.errors import ControlError, DeviceConnectionError, DeviceTimeoutError
from drivers.franka.arm import DEFAULT_ROBOT_IP
from drivers.franka.hand_link import GRASP, MOVE, Command, HandLink, Status
from drivers.gripper import Gripper, GripperState
from drivers.schema import Finite, limits, validated

#: How long the hand may take to acknowledge a stop [s].
_STOP_GRACE_S = 2.0


class FrankaGripper(Gripper):
    """Args:
    robot_ip: Address of the robot's FCI interface (the hand is reached through the arm).
    stop_grace_s: How long the hand may take to acknowledge a stop [s].
    """

    backend = "franka"

    @validated(ConfigError)
    def __init__(
        self,
        robot_ip: Host = DEFAULT_ROBOT_IP,
        stop_grace_s: Annotated[Finite, limits(0.0, 60.0, "s")] = _STOP_GRACE_S,
    ) -> None:
        super().__init__()
        self._robot_ip = robot_ip
        self._grace = stop_grace_s
        self._link: HandLink | None = None
        self._busy = threading.Lock()
        self._moving = False

    def _connect(self) -> None:
        try:
            self._link = HandLink(self._robot_ip)
        except DeviceConnectionError as exc:
            raise DeviceConnectionError(
                f"{exc} (is FCI activated in Desk and the hand configured as the end effector?)"
            ) from None

    def _close(self) -> None:
        if self._link is not None:
            self._link.close()
            self._link = None

    def _read_state(self) -> GripperState:
        s = self._checked_link().read_state()
        return GripperState(
            time_s=s.time_s,
            width_m=s.width_m,
            max_width_m=s.max_width_m,
            is_grasped=s.is_grasped,
            is_moving=self._moving,
        )

    def _homing(self, timeout_s: float) -> bool:
        return self._run(Command.HOMING, b"", "homing", timeout_s)

    def _move(self, width_m: float, speed_m_per_s: float, timeout_s: float) -> bool:
        payload = MOVE.pack(width_m, speed_m_per_s)
        return self._run(Command.MOVE, payload, f"move to {width_m:.4f} m", timeout_s)

    def _grasp(
        self,
        width_m: float,
        speed_m_per_s: float,
        force_n: float,
        epsilon_inner_m: float,
        epsilon_outer_m: float,
        timeout_s: float,
    ) -> bool:
        payload = GRASP.pack(width_m, epsilon_inner_m, epsilon_outer_m, speed_m_per_s, force_n)
        what = f"grasp at {width_m:.4f} m with {force_n:.1f} N"
        return self._run(Command.GRASP, payload, what, timeout_s)

    def _stop(self) -> None:
        if not self._checked_link().stop(self._grace):
            raise DeviceTimeoutError(f"the hand did not acknowledge stop within {self._grace} s")

    # -- helpers ----------------------------------------------------------------------------
    def _run(self, command: Command, payload: bytes, what: str, timeout_s: float) -> bool:
        link = self._checked_link()
        if not self._busy.acquire(blocking=False):
            raise ControlError(("gripper_busy",), f"{what}: another hand command is running")
        try:
            self._moving = True
            command_id = link.send(command, payload)
            answer = link.reply(command_id, timeout_s)
            if answer is None:
                link.forget(command_id)
                stopped = link.stop(self._grace)
                raise DeviceTimeoutError(
                    f"hand {what} did not finish within {timeout_s} s; "
                    + ("stopped" if stopped else f"stop not acknowledged within {self._grace} s")
                )
            status = link.status(answer)
        finally:
            self._moving = False
            self._busy.release()
        if status is Status.FAIL:
            raise ControlError(("hand_command_failed",), f"hand {what} failed")
        if status is Status.ABORTED:
            raise ControlError(("hand_command_aborted",), f"hand {what} was stopped")
        return status is Status.SUCCESS

    def _checked_link(self) -> HandLink:
        assert self._link is not None  # the base class checks that we are connected
        if self._link.lost is not None:
            raise DeviceConnectionError(
                f"connection to the Franka Hand at {self._robot_ip} was lost "
                f"({self._link.lost}); close() and connect() again"
            )
        return self._link
