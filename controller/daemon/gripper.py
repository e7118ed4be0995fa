"""The gripper, off the loop thread: commands in a worker, state from a poller.

Gripper commands block until the fingers stop (libfranka's do too), so one worker thread runs
them, one at a time; a ``stop`` is sent at once from the caller's thread (it ends a running
move). The poller reads the gripper state at ``rate_hz``, hands it on (the ``gripper`` topic,
``publishers.GripperStatePublisher``, or the loop process' ring) and keeps the latest width
for the ``state`` message, which the loop reads without waiting. Nothing here imports the
wire: the service runs in the loop process too.
"""

from __future__ import annotations

import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from controller.daemon.lease import CommandLease
from drivers.errors import DriverError
from drivers.gripper import Gripper, GripperState

log = logging.getLogger(__name__)
GripperCallback = Callable[[bool, dict[str, Any], str], None]
#: How long a command may run past its own timeout before its request gives up [s].
COMMAND_MARGIN_S = 5.0


class GripperError(ValueError):
    """A gripper command was refused or failed; ``field`` names the culprit."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


@dataclass(frozen=True)
class GripperCommand:
    """One of ``homing``, ``move`` (width, speed), ``grasp`` (width, speed, force, epsilons)."""

    action: str
    width_m: float = 0.0
    speed_m_per_s: float = 0.05
    force_n: float = 20.0
    epsilon_inner_m: float = 0.005
    epsilon_outer_m: float = 0.005
    timeout_s: float = 10.0


class GripperService:
    """Args:
    gripper: A connected gripper.
    on_state: Called with each state the poller reads (from its thread).
    rate_hz: State polling rate [Hz].
    """

    def __init__(
        self,
        gripper: Gripper,
        on_state: Callable[[GripperState], None],
        rate_hz: float = 50.0,
    ) -> None:
        self.gripper = gripper
        self._on_state = on_state
        self._period = 1.0 / rate_hz
        self.width_m = math.nan
        self.poll_failures = 0  # reads that raised (a DriverError: the link is down)
        self._jobs: queue.Queue[tuple[GripperCommand, GripperCallback] | None] = queue.Queue(4)
        self._stop = threading.Event()
        self._worker = threading.Thread(target=self._work, name="gripper-worker", daemon=True)
        self._poller = threading.Thread(target=self._poll, name="gripper-state", daemon=True)
        self._worker.start()
        self._poller.start()

    def submit(self, command: GripperCommand, done: GripperCallback) -> None:
        """Queue a command; ``done(ok, state, error)`` is called from the worker when it ends.
        Raises queue.Full when four are already waiting."""
        self._jobs.put_nowait((command, done))

    def stop_motion(self) -> None:
        self.gripper.stop()

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            command, done = job
            try:
                ok, error = self._run(command), ""
            except Exception as exc:  # the worker must survive whatever a backend raises
                ok, error = False, f"{type(exc).__name__}: {exc}"
            done(ok, self._state_or_nothing(), error)

    def _run(self, c: GripperCommand) -> bool:
        g = self.gripper
        if c.action == "homing":
            return g.homing(c.timeout_s)
        if c.action == "move":
            return g.move(c.width_m, c.speed_m_per_s, c.timeout_s)
        if c.action == "grasp":
            return g.grasp(
                c.width_m,
                c.speed_m_per_s,
                c.force_n,
                c.epsilon_inner_m,
                c.epsilon_outer_m,
                c.timeout_s,
            )
        raise ValueError(f"unknown gripper action {c.action!r}")

    def _state_or_nothing(self) -> dict[str, Any]:
        """The state to report with a command's outcome, or {} when it cannot be read (the
        outcome still goes out: a waiting request must never be left hanging)."""
        try:
            return self.state_dict()
        except Exception:  # whatever the reason, the command's own outcome says what matters
            return {}

    def state_dict(self) -> dict[str, Any]:
        s = self.gripper.read_state()
        return {
            "width_m": s.width_m,
            "max_width_m": s.max_width_m,
            "is_grasped": s.is_grasped,
            "is_moving": s.is_moving,
        }

    def _poll(self) -> None:
        next_time = time.perf_counter()
        while not self._stop.is_set():
            next_time += self._period
            try:
                s = self.gripper.read_state()
                self.width_m = s.width_m
                self._on_state(s)
            except Exception as exc:  # the poller must outlive a bad read, or the stream stops
                self.poll_failures += 1
                if self.poll_failures == 1 or self.poll_failures % 1000 == 0:
                    log.warning(
                        "gripper state read failed (%d so far): %r", self.poll_failures, exc
                    )
            delay = next_time - time.perf_counter()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_time = time.perf_counter()

    def close(self) -> None:
        self._stop.set()
        try:
            self.gripper.stop()
        except DriverError:
            pass
        try:
            self._jobs.put_nowait(None)
        except queue.Full:
            pass
        self._worker.join(2.0)
        self._poller.join(2.0)


def run_command(
    service: GripperService, lease: CommandLease, client: str, command: GripperCommand
) -> tuple[bool, dict[str, Any]]:
    """Run ``command`` for ``client`` and wait for it: (ok, the state after). The lease is
    checked first and held for the command's run. Raises GripperError (busy, timed out,
    failed) or LeaseHeldError."""
    finished = threading.Event()
    outcome: dict[str, Any] = {}
    lease.command(client)
    until = time.monotonic() + command.timeout_s + COMMAND_MARGIN_S
    lease.hold_while(client, lambda: not finished.is_set() and time.monotonic() < until)

    def done(ok: bool, state: dict[str, Any], error: str) -> None:
        outcome.update(ok=ok, state=state, error=error)
        finished.set()

    try:
        service.submit(command, done)
    except queue.Full:
        finished.set()
        raise GripperError("action", "the gripper is busy: four commands are waiting") from None
    if not finished.wait(command.timeout_s + COMMAND_MARGIN_S):
        raise GripperError(
            "timeout_s",
            f"the gripper did not finish within {command.timeout_s + COMMAND_MARGIN_S:g} s",
        )
    if outcome["error"]:
        raise GripperError("action", outcome["error"])
    return bool(outcome["ok"]), outcome["state"]
