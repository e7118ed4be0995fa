"""Typed views of the daemon's topics for clients: decoded records and pull-mode streams.

A stream owns one zenoh subscriber and a thread blocked in its ``recv`` (outside the
interpreter lock). It keeps the newest messages in a bounded buffer, raw, with their arrival
time, and decodes them only when asked, so subscribing to the 1 kHz state costs little.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np
import zenoh
from google.protobuf.message import Message
from numpy.typing import NDArray

from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import array3, pose_from_msg
from controller.protocol.wire import encoding_of

T = TypeVar("T")


@dataclass(frozen=True)
class RobotState:
    """One ``state`` message, decoded. Arrays are numpy; frames and units as on the wire.

    Attributes:
        seq: The daemon's counter (gaps mean dropped messages).
        time_s: Device clock [s].
        stamp_ns: Daemon wall clock at publication [ns].
        received_ns: This process's wall clock at arrival [ns].
        q, dq, tau_j, tau_ext: (7,) [rad, rad/s, Nm, Nm].
        ee_pose: (4, 4) in the base frame.
        ee_twist: (6,) [m/s, rad/s] in the base frame.
        force_base, torque_base: F/T (3,) [N], [Nm] in the base frame, bias removed.
        gripper_width_m: NaN without a gripper.
        mode: idle | teach | hold | twist | skill | stopped.
        active_skill: The running skill's id, "" if none.
        errors: Active reflex and safety conditions.
    """

    seq: int
    time_s: float
    stamp_ns: int
    received_ns: int
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    tau_j: NDArray[np.float64]
    tau_ext: NDArray[np.float64]
    ee_pose: NDArray[np.float64]
    ee_twist: NDArray[np.float64]
    force_base: NDArray[np.float64]
    torque_base: NDArray[np.float64]
    gripper_width_m: float
    mode: str
    active_skill: str
    errors: tuple[str, ...]

    @property
    def position_m(self) -> NDArray[np.float64]:
        return self.ee_pose[:3, 3]

    @classmethod
    def decode(cls, data: bytes, received_ns: int = 0) -> RobotState:
        m = pb.ArmState.FromString(data)
        return cls(
            seq=m.header.seq,
            time_s=m.header.time_s,
            stamp_ns=m.header.stamp.ToNanoseconds(),
            received_ns=received_ns,
            q=np.array(m.q),
            dq=np.array(m.dq),
            tau_j=np.array(m.tau_j),
            tau_ext=np.array(m.tau_ext),
            ee_pose=pose_from_msg(m.ee_pose),
            ee_twist=np.array(m.ee_twist),
            force_base=array3(m.force_base),
            torque_base=array3(m.torque_base),
            gripper_width_m=m.gripper_width_m,
            mode=m.mode,
            active_skill=m.active_skill,
            errors=tuple(m.errors),
        )


@dataclass(frozen=True)
class Event:
    """One ``events`` message. ``kind`` is the enum's name, e.g. ``"SKILL_DONE"``."""

    seq: int
    time_s: float
    stamp_ns: int
    kind: str
    source: str
    message: str
    details: dict[str, Any]

    @classmethod
    def decode(cls, data: bytes, received_ns: int = 0) -> Event:
        m = pb.Event.FromString(data)
        try:
            details = json.loads(m.details_json) if m.details_json else {}
        except json.JSONDecodeError:
            details = {"raw": m.details_json}
        return cls(
            m.header.seq,
            m.header.time_s,
            m.header.stamp.ToNanoseconds(),
            pb.Event.Kind.Name(m.kind),
            m.source,
            m.message,
            details if isinstance(details, dict) else {"value": details},
        )


class Stream(Generic[T]):
    """A subscription kept in a bounded buffer. ``next`` hands out messages in order (the
    oldest are dropped when the buffer is full); ``latest`` the newest one.

    Args:
        session: An open zenoh session.
        key: The key expression.
        decode: bytes, arrival ns -> record.
        capacity: Messages buffered (the newest).
        message: The type the key carries: samples with another encoding are dropped and
            counted in ``rejected`` (``controller.protocol.wire``).
    """

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        decode: Callable[[bytes, int], T],
        capacity: int = 1000,
        message: type[Message] | None = None,
    ) -> None:
        self.key = key
        self._decode = decode
        self._encoding = None if message is None else encoding_of(message)
        self.rejected = 0
        self._buffer: deque[tuple[bytes, int]] = deque(maxlen=capacity)
        self._newest: tuple[bytes, int] | None = None
        self._arrived = threading.Condition()
        self.received = 0
        self._subscriber = session.declare_subscriber(key, zenoh.handlers.FifoChannel(capacity))
        # Block on the handler, not the subscriber: undeclaring a subscriber that another
        # thread is blocked in fails ("Already borrowed"); closing the channel ends recv.
        self._handler = self._subscriber.handler
        self._thread = threading.Thread(target=self._pump, name=f"sub-{key}", daemon=True)
        self._closed = False
        self._thread.start()

    def _pump(self) -> None:
        while True:
            try:
                sample = self._handler.recv()
            except zenoh.ZError:
                return  # undeclared
            if self._encoding is not None and sample.encoding != self._encoding:
                self.rejected += 1
                continue
            item = (sample.payload.to_bytes(), time.time_ns())
            with self._arrived:
                self._buffer.append(item)
                self._newest = item
                self.received += 1
                self._arrived.notify_all()

    @property
    def last_arrival_ns(self) -> int:
        """This process's wall clock [ns] when the newest message arrived; 0 before one."""
        with self._arrived:
            return 0 if self._newest is None else self._newest[1]

    def next(self, timeout_s: float = 1.0) -> T:
        """The oldest buffered message, waiting up to ``timeout_s``; raises TimeoutError."""
        deadline = time.monotonic() + timeout_s
        with self._arrived:
            while not self._buffer:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self._closed:
                    raise TimeoutError(f"nothing on {self.key} within {timeout_s:g} s")
                self._arrived.wait(remaining)
            data, received = self._buffer.popleft()
        return self._decode(data, received)

    def latest(self, timeout_s: float = 1.0, newer_than_ns: int = 0) -> T:
        """The newest message that arrived after ``newer_than_ns`` (wall clock), waiting up to
        ``timeout_s``; raises TimeoutError. Leaves the buffer alone."""
        deadline = time.monotonic() + timeout_s
        with self._arrived:
            while self._newest is None or self._newest[1] <= newer_than_ns:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or self._closed:
                    raise TimeoutError(f"nothing on {self.key} within {timeout_s:g} s")
                self._arrived.wait(remaining)
            data, received = self._newest
        return self._decode(data, received)

    def fresh(self, timeout_s: float = 1.0) -> T:
        """The first message that arrives from now on."""
        return self.latest(timeout_s, newer_than_ns=time.time_ns())

    def drain(self) -> list[T]:
        """Every buffered message, oldest first (and empties the buffer)."""
        with self._arrived:
            items = list(self._buffer)
            self._buffer.clear()
        return [self._decode(data, received) for data, received in items]

    def __iter__(self) -> Iterator[T]:
        while not self._closed:
            try:
                yield self.next(timeout_s=0.5)
            except TimeoutError:
                continue

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._subscriber.undeclare()
            self._thread.join(1.0)
            with self._arrived:
                self._arrived.notify_all()

    def __enter__(self) -> Stream[T]:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def matched(publisher: zenoh.Publisher) -> bool:
    """Whether a publisher has a matching subscriber. (zenoh 1.10's stub says the property is a
    bool; at run time it is a MatchingStatus.)"""
    status: Any = publisher.matching_status
    return bool(getattr(status, "matching", status))


class TwistStreamer:
    """Streams ``cmd/twist`` targets with a sequence number, a deadline and a send stamp.

    The daemon follows each twist until the next one, and holds the robot if none arrives
    within the deadline of its stamp, so a client that stops sending (or dies) leaves the
    robot holding, and a twist held up on the way is never applied late.

    Args:
        session: An open zenoh session.
        key: ``cmd/twist`` of the robot.
        client: Who streams (the daemon refuses other clients while this stream is live).
        deadline_ms: How long each twist stays good after its stamp [ms].
        clock_offset_ns: The daemon's wall clock minus this host's [ns]: stamps are in the
            daemon's clock (``TetherClient.clock_offset_ns``).
    """

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        client: str,
        deadline_ms: float = 100.0,
        clock_offset_ns: int = 0,
    ) -> None:
        if not 0.0 < deadline_ms <= 1000.0:
            raise ValueError(f"deadline_ms: {deadline_ms} outside (0, 1000]")
        self.deadline_ms = deadline_ms
        self.client = client
        self.clock_offset_ns = clock_offset_ns
        self._publisher = session.declare_publisher(
            key,
            encoding=encoding_of(pb.TwistCommand),
            congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.REAL_TIME,
            express=True,
        )
        self.seq = int(time.time() * 1000) % (1 << 40)  # fresh per streamer, increasing
        self._lock = threading.Lock()

    def wait_matched(self, timeout_s: float = 2.0) -> bool:
        """Wait until the daemon's subscriber is known (messages sent before are lost)."""
        deadline = time.monotonic() + timeout_s
        while not matched(self._publisher):
            if time.monotonic() > deadline:
                return False
            time.sleep(0.005)
        return True

    def send(self, twist: Any, deadline_ms: float | None = None) -> int:
        """Send one twist (6,) [m/s, rad/s] in the base frame; returns its sequence number."""
        values = np.asarray(twist, dtype=np.float64).reshape(-1)
        if values.shape != (6,):
            raise ValueError(f"twist: expected 6 values, got shape {values.shape}")
        with self._lock:
            self.seq += 1
            msg = pb.TwistCommand(
                seq=self.seq,
                twist=values.tolist(),
                deadline_ms=self.deadline_ms if deadline_ms is None else deadline_ms,
                client=self.client,
            )
            msg.stamp.FromNanoseconds(time.time_ns() + self.clock_offset_ns)
            self._publisher.put(msg.SerializeToString())
            return self.seq

    def close(self) -> None:
        self._publisher.undeclare()

    def __enter__(self) -> TwistStreamer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
