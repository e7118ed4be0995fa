"""The daemon's gripper worker answers every command, whatever the gripper raises."""

from __future__ import annotations

import threading
from typing import Any

from controller.daemon.gripper import GripperCommand, GripperService
from drivers.errors import DeviceConnectionError
from drivers.gripper import GripperState
from drivers.mock.gripper import MockGripper


class ListOutput:
    wanted = True

    def __init__(self) -> None:
        self.messages: list[bytes] = []

    def put(self, data: bytes, wall_ns: int) -> None:
        self.messages.append(data)


class FlakyGripper(MockGripper):
    """Fails its next command, and its state reads while ``unreadable``."""

    def __init__(self) -> None:
        super().__init__()
        self.fail_next = False
        self.unreadable = False

    def _move(self, width_m: float, speed_m_per_s: float, timeout_s: float) -> bool:
        if self.fail_next:
            self.fail_next = False
            raise DeviceConnectionError("the hand went away")
        return super()._move(width_m, speed_m_per_s, timeout_s)

    def _read_state(self) -> GripperState:
        if self.unreadable:
            raise DeviceConnectionError("no state")
        return super()._read_state()


def run(service: GripperService, command: GripperCommand) -> tuple[bool, dict[str, Any], str]:
    finished = threading.Event()
    outcome: list[tuple[bool, dict[str, Any], str]] = []

    def done(ok: bool, state: dict[str, Any], error: str) -> None:
        outcome.append((ok, state, error))
        finished.set()

    service.submit(command, done)
    assert finished.wait(5.0), "the worker never answered"
    return outcome[0]


def test_a_failing_command_with_an_unreadable_state_is_still_answered() -> None:
    gripper = FlakyGripper().connect()
    service = GripperService(gripper, lambda state: None, rate_hz=200.0)
    try:
        gripper.fail_next, gripper.unreadable = True, True
        ok, state, error = run(service, GripperCommand("move", width_m=0.04))
        assert not ok and state == {} and "the hand went away" in error
        gripper.unreadable = False
        ok, state, error = run(service, GripperCommand("move", width_m=0.03))
        assert ok and error == "" and abs(state["width_m"] - 0.03) < 1e-9
    finally:
        service.close()
