"""A ControlLoop without zenoh, for tests: commands go in through fake subscriptions, and
published state and events are collected in lists."""

from __future__ import annotations

import itertools
import time
from collections import deque
from dataclasses import dataclass, field

import zenoh

from controller.daemon.commands import StreamedCommands
from controller.daemon.events import EventPublisher
from controller.daemon.loop import ControlLoop
from controller.daemon.modes import Mode
from controller.daemon.publishers import StatePublisher, WrenchPublisher
from controller.daemon.recorder import Recordings
from controller.daemon.safety import SafetyConfig, SafetyMonitor
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import encoding_of
from controller.streams import Event, RobotState
from drivers.arm import Arm
from drivers.force_torque import ForceTorqueSensor

_worlds = itertools.count()


class _Payload:
    def __init__(self, data: bytes) -> None:
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class _Sample:
    def __init__(self, data: bytes, encoding: zenoh.Encoding | None) -> None:
        self.payload = _Payload(data)
        self.encoding = encoding


class FakeSubscription:
    """``try_recv`` hands out what the test ``push``ed, with the encoding of ``message``
    unless the test names another."""

    def __init__(self, message: type) -> None:
        self.queue: deque[_Sample] = deque()
        self._encoding = encoding_of(message)

    def push(self, data: bytes, encoding: zenoh.Encoding | str | None = "default") -> None:
        chosen = self._encoding if isinstance(encoding, str) else encoding
        self.queue.append(_Sample(data, chosen))

    def try_recv(self) -> _Sample | None:
        return self.queue.popleft() if self.queue else None


@dataclass
class Collected:
    """Serialized messages a publisher produced."""

    messages: list[bytes] = field(default_factory=list)
    wanted: bool = True

    def put(self, data: bytes, wall_ns: int) -> None:
        self.messages.append(data)


@dataclass
class WallClock:
    """The wall clock the loop judges command stamps by: it stands still unless a test
    moves it, so a command's age is exactly what the test makes it."""

    now_ns: int = field(default_factory=time.time_ns)

    def __call__(self) -> int:
        return self.now_ns


@dataclass
class Harness:
    loop: ControlLoop
    twists: FakeSubscription
    stops: FakeSubscription
    states: Collected
    event_log: Collected
    wall: WallClock

    def step(self, ticks: int = 1) -> None:
        for _ in range(ticks):
            self.loop.step()

    def step_until(self, predicate, max_ticks: int = 20_000) -> int:  # type: ignore[no-untyped-def]
        for i in range(max_ticks):
            if predicate():
                return i
            self.loop.step()
        raise AssertionError("condition not reached")

    @property
    def mode(self) -> Mode:
        return self.loop.mode

    def events(self, kind: str | None = None) -> list[Event]:
        decoded = [Event.decode(data) for data in self.event_log.messages]
        return [e for e in decoded if kind is None or e.kind == kind]

    def last_state(self) -> RobotState:
        return RobotState.decode(self.states.messages[-1])

    def twist(
        self,
        twist: list[float],
        seq: int,
        deadline_ms: float = 100.0,
        client: str = "test",
        sent_ns: int | None = None,
    ) -> None:
        """Push a twist of ``client``, stamped now (or at wall time ``sent_ns``)."""
        msg = pb.TwistCommand(seq=seq, twist=twist, deadline_ms=deadline_ms, client=client)
        msg.stamp.FromNanoseconds(self.wall.now_ns if sent_ns is None else sent_ns)
        self.twists.push(msg.SerializeToString())


def make_loop(
    arm: Arm,
    force_torque: ForceTorqueSensor | None = None,
    safety: SafetyConfig | None = None,
) -> Harness:
    """A started loop (holding) around connected devices."""
    states, event_log, wall = Collected(), Collected(), WallClock()
    twists, stops = FakeSubscription(pb.TwistCommand), FakeSubscription(pb.StopCommand)
    loop: ControlLoop
    monitor = SafetyMonitor(safety)
    limits = monitor.config
    events = EventPublisher(event_log.put, lambda: loop.now_s)
    loop = ControlLoop(
        arm,
        force_torque,
        lambda: 0.04,
        monitor,
        events,
        StatePublisher(states),
        WrenchPublisher(Collected()) if force_torque is not None else None,
        Recordings(),
        StreamedCommands(
            twists, stops, limits.max_linear_speed_m_per_s, limits.max_angular_speed_rad_per_s, 0.1
        ),
        ("tether/test/cmd/twist", "tether/test/cmd/stop"),
        paced=False,
        default_deadline_s=0.1,
        wall_clock_ns=wall,
    )
    loop.start()
    loop.step()
    return Harness(loop, twists, stops, states, event_log, wall)


def world_name() -> str:
    return f"test-loop-{next(_worlds)}"
