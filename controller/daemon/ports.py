"""What the control loop exchanges with the rest of the daemon, as plain Python types.

The loop (``controller.daemon.loop``) reads decoded commands from a ``CommandSource`` and
writes state, wrench, skill progress and events to outputs named here. Nothing in this
module, nor in the loop, imports zenoh, protobuf or MCAP: decoding the wire and encoding
messages is the I/O side's work, so that the loop can run in a process that never loads
them (docs/architecture.md, "Processes"). In one process the daemon wires the zenoh-backed
implementations (``commands.StreamedCommands``, ``publishers``, ``events.EventPublisher``,
``recorder.Recordings``); the tests wire lists.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from controller.daemon.skills.registry import SkillPlan
    from drivers.arm import ArmState
    from drivers.force_torque import WrenchSample


class Kind(IntEnum):
    """An event's kind: the numbers of ``tether.v1.Event.Kind`` (tether.proto; a test holds
    the two to each other)."""

    KIND_UNSPECIFIED = 0
    SKILL_STARTED = 1
    TRANSITION = 2
    CONTACT = 3
    SKILL_DONE = 4
    SKILL_FAILED = 5
    SAFETY_STOP = 6
    REJECTED = 7
    MODE_CHANGED = 8
    WATCHDOG = 9
    INFO = 10


@dataclass(frozen=True, slots=True)
class TwistTarget:
    """A checked twist command.

    Attributes:
        client: Who streams it.
        seq: The client's sequence number (>= 1).
        twist: (6,) [m/s, rad/s] in the base frame.
        deadline_s: How long it stays good after its stamp [s].
        stamp_ns: Time of sending on the daemon's wall clock [ns].
    """

    client: str
    seq: int
    twist: NDArray[np.float64]
    deadline_s: float
    stamp_ns: int


@dataclass(frozen=True, slots=True)
class Refusal:
    """Why a streamed command did not decode: ``field`` names the culprit."""

    field: str
    reason: str


@dataclass(frozen=True, slots=True)
class ReceivedTwist:
    """One ``cmd/twist`` sample, decoded where it arrived.

    Attributes:
        target: The checked command, or None if it was refused (``refusal`` says why).
        sender: The last part of the key it came on: with mutual TLS, the certificate's
            name (``cmd/twist/<name>``; docs/security.md).
        payload: The bytes as received, for the recordings.
    """

    target: TwistTarget | None
    refusal: Refusal | None
    sender: str
    payload: bytes


@dataclass(frozen=True, slots=True)
class ReceivedStop:
    """One ``cmd/stop`` sample: its reason, or the refusal of a garbled one (which still
    stops: stopping is the safe reading)."""

    reason: str
    refusal: Refusal | None
    payload: bytes


class CommandSource(Protocol):
    """The streamed commands, one at a time, without waiting (None: nothing more now)."""

    def next_stop(self) -> ReceivedStop | None: ...

    def next_twist(self) -> ReceivedTwist | None: ...


class StateOutput(Protocol):
    def new_world(self) -> int:
        """The devices' state changed under the loop (``ControlLoop.resync``): mark it in
        the stream, and return the mark, after which every state shows the new world (in
        one process the ``seq`` of the last state published, 0 before the first)."""
        ...

    def maybe_publish(
        self,
        state: ArmState,
        ee_twist: NDArray[np.float64],
        wrench_base: NDArray[np.float64],
        gripper_width_m: float,
        mode: str,
        active_skill: str,
        errors: tuple[str, ...],
    ) -> None: ...


class WrenchOutput(Protocol):
    def maybe_publish(self, sample: WrenchSample) -> None: ...


class SkillOutput(Protocol):
    def maybe_publish(self, time_s: float, plan: SkillPlan | None) -> None: ...


class EventOutput(Protocol):
    def publish(
        self,
        kind: int,
        source: str,
        message: str,
        details: Mapping[str, Any] | None = None,
        time_s: float | None = None,
    ) -> None: ...

    def reject(
        self, source: str, field: str, reason: str, extra: Mapping[str, Any] | None = None
    ) -> None: ...


class CommandLog(Protocol):
    """Where accepted commands are recorded (the daemon's recordings)."""

    @property
    def active(self) -> bool: ...

    def offer(self, key: str, data: bytes, log_time_ns: int) -> None: ...


class RejectBudget:
    """Rejection events per source: a burst of ``BURST``, refilled at ``RATE_PER_S``. A
    client flooding garbage must not flood the event stream (nor the loop): past the budget
    rejections are counted, and the next one that goes out says how many were suppressed.
    Any thread may call it."""

    BURST = 20
    RATE_PER_S = 10.0

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._buckets: dict[str, tuple[float, float]] = {}
        self._suppressed: dict[str, int] = {}

    def rejection(
        self, source: str, field: str, reason: str, extra: Mapping[str, Any] | None = None
    ) -> tuple[str, dict[str, Any]] | None:
        """The (message, details) of a REJECTED event, or None past the budget."""
        now = time.monotonic()
        with self._lock:
            tokens, last = self._buckets.get(source, (float(self.BURST), now))
            tokens = min(float(self.BURST), tokens + (now - last) * self.RATE_PER_S)
            if tokens < 1.0:
                self._buckets[source] = (tokens, now)
                self._suppressed[source] = self._suppressed.get(source, 0) + 1
                return None
            self._buckets[source] = (tokens - 1.0, now)
            suppressed = self._suppressed.pop(source, 0)
        details: dict[str, Any] = {"field": field, "reason": reason, **(extra or {})}
        if suppressed:
            details["suppressed_since_last"] = suppressed
        where = f"{field}: " if field else ""
        return f"rejected: {where}{reason}", details
