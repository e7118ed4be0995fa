"""The gripper, off the loop thread: commands in a worker, state from a poller.

Gripper commands block until the fingers stop (libfranka's do too), so one worker thread runs
them, one at a time; a ``stop`` is sent at once from the caller's thread (it ends a running
move). The poller reads the gripper state at ``rate_hz``, publishes ``gripper`` and keeps the
latest width for the ``state`` message, which the loop reads without waiting.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from controller.daemon.publishers import Output
from controller.protocol import tether_pb2 as pb
from drivers.errors import DriverError
from drivers.gripper import Gripper

GripperCallback = Callable[[bool, dict[str, Any], str], None]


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
    topic: Where the state goes.
    rate_hz: State polling rate [Hz].
    """

    def __init__(
        self,
        gripper: Gripper,
        topic: Output,
        rate_hz: float = 50.0,
        clock: Callable[[], float] = lambda: 0.0,
    ) -> None:
        self.gripper = gripper
        self._clock = clock
        self._topic = topic
        self._period = 1.0 / rate_hz
        self.width_m = math.nan
        self._jobs: queue.Queue[tuple[GripperCommand, GripperCallback] | None] = queue.Queue(4)
        self._stop = threading.Event()
        self._seq = 0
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
            except DriverError:
                s = None
            if s is not None:
                self.width_m = s.width_m
                self._seq += 1
                msg = pb.GripperState(
                    header=pb.Header(seq=self._seq, time_s=s.time_s),
                    width_m=s.width_m,
                    is_grasped=s.is_grasped,
                    is_moving=s.is_moving,
                )
                msg.header.stamp.FromNanoseconds(time.time_ns())
                self._topic.put(msg.SerializeToString(), round(self._clock() * 1e9))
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
