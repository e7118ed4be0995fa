"""Topics the loop publishes itself: ``state`` (decimated) and ``wrench``.

Encoding one state message costs ~10 µs (protobuf plus a plain-float quaternion) and a zenoh
put under 1 µs (zenoh's own threads do the sending), so publishing stays on the loop thread:
handing the data to another Python thread would cost as much in copies and add waits for the
interpreter lock. Puts use CongestionControl.DROP, so a slow subscriber can never block the
loop or make a queue grow; state goes out ``express`` (unbatched) for latency.
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np
import zenoh
from google.protobuf.message import Message
from numpy.typing import NDArray

from controller.daemon.recorder import Recordings
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import encoding_of
from controller.streams import matched
from drivers.arm import ArmState
from drivers.force_torque import WrenchSample
from drivers.spatial import quat_xyzw_from_matrix


def device_ns(time_s: float) -> int:
    """A device time [s] as the log time of a recording [ns]: recordings run on the device
    clock, so a fast-pace sim's plays on the sim's timeline (the headers keep the wall
    clock)."""
    return round(time_s * 1e9)


class Output(Protocol):
    """Where serialized messages go (a ``Topic``; a list in tests)."""

    @property
    def wanted(self) -> bool:
        """Whether anyone takes the messages: building one nobody reads costs ~10 µs a tick."""

    def put(self, data: bytes, log_ns: int) -> None:
        """Send ``data``; ``log_ns`` is the device clock of the message [ns] (its MCAP
        log time)."""


class Topic:
    """A zenoh publisher of ``message`` (its encoding names the type, as every payload's
    does), whose messages also go to the active recordings."""

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        message: type[Message],
        recordings: Recordings,
        express: bool = False,
    ) -> None:
        self.key = key
        self._publisher = session.declare_publisher(
            key,
            encoding=encoding_of(message),
            congestion_control=zenoh.CongestionControl.DROP,
            express=express,
        )
        self._recordings = recordings
        self.count = 0

    def put(self, data: bytes, log_ns: int) -> None:
        self._publisher.put(data)
        self.count += 1
        if self._recordings.active:
            self._recordings.offer(self.key, data, log_ns)

    @property
    def has_subscribers(self) -> bool:
        return matched(self._publisher)

    @property
    def wanted(self) -> bool:
        return self._recordings.active or matched(self._publisher)

    def undeclare(self) -> None:
        self._publisher.undeclare()


class StatePublisher:
    """``state`` once per ``decimation`` ms of device time.

    Decimating on the device clock, not on a tick counter, puts the published samples on
    the same instants in every run: a seeded sim episode records the same stamps whenever
    the daemon started (its tick count before the reset does not matter).
    """

    def __init__(self, topic: Output, decimation: int = 1) -> None:
        if decimation < 1:
            raise ValueError(f"state decimation: {decimation} must be at least 1")
        self.topic = topic
        self.decimation = decimation
        self._slot: int | None = None  # the device-clock slot last published
        self._last_ms: int | None = None  # the device clock at the last tick [ms]
        self._ticks = 0  # loop ticks since the last publication
        self._seq = 0

    @property
    def last_seq(self) -> int:
        """The ``seq`` of the last state published (0 before the first)."""
        return self._seq

    def maybe_publish(
        self,
        state: ArmState,
        ee_twist: NDArray[np.float64],
        wrench_base: NDArray[np.float64],
        gripper_width_m: float,
        mode: str,
        active_skill: str,
        errors: tuple[str, ...],
    ) -> None:
        self._ticks += 1
        time_ms = round(state.time_s * 1000.0)
        if time_ms == self._last_ms:
            # The device clock stands still (the arm on its brakes): count loop ticks.
            if self._ticks < self.decimation:
                return
        else:
            self._last_ms = time_ms
            slot = time_ms // self.decimation
            # On the slot boundary; or just after it, when the device skipped that
            # millisecond and the previous slot was published. A jump (the first sample, a
            # sim reset) waits for the next boundary.
            on_time = time_ms % self.decimation == 0
            late = self._slot is not None and slot == self._slot + 1
            if slot == self._slot or not (on_time or late):
                return
            self._slot = slot
        self._ticks = 0
        if not self.topic.wanted:
            return
        self._seq += 1
        pose = state.ee_pose
        qx, qy, qz, qw = quat_xyzw_from_matrix(pose[:3, :3])
        px, py, pz = pose[:3, 3].tolist()
        fx, fy, fz, tx, ty, tz = wrench_base.tolist()
        msg = pb.ArmState(
            header=pb.Header(seq=self._seq, time_s=state.time_s),
            q=state.q.tolist(),
            dq=state.dq.tolist(),
            tau_j=state.tau_j.tolist(),
            tau_ext=state.tau_ext.tolist(),
            ee_pose=pb.Pose(
                position=pb.Vector3(x=px, y=py, z=pz),
                orientation=pb.Quaternion(x=qx, y=qy, z=qz, w=qw),
            ),
            ee_twist=ee_twist.tolist(),
            force_base=pb.Vector3(x=fx, y=fy, z=fz),
            torque_base=pb.Vector3(x=tx, y=ty, z=tz),
            gripper_width_m=gripper_width_m,
            mode=mode,
            active_skill=active_skill,
            errors=list(state.errors) + list(errors),
        )
        # Stamped last, just before serialising: the stamp is the publication time.
        msg.header.stamp.FromNanoseconds(time.time_ns())
        self.topic.put(msg.SerializeToString(), device_ns(state.time_s))


class WrenchPublisher:
    """``wrench``: each new F/T sample (raw, sensor frame), every ``decimation``-th one."""

    def __init__(self, topic: Output, decimation: int = 1) -> None:
        if decimation < 1:
            raise ValueError(f"wrench decimation: {decimation} must be at least 1")
        self.topic = topic
        self.decimation = decimation
        self._last_sequence = -1
        self._count = 0

    def maybe_publish(self, sample: WrenchSample) -> None:
        if sample.sequence == self._last_sequence:
            return
        self._last_sequence = sample.sequence
        self._count += 1
        if self._count < self.decimation:
            return
        self._count = 0
        if not self.topic.wanted:
            return
        fx, fy, fz = sample.force_n.tolist()
        tx, ty, tz = sample.torque_nm.tolist()
        msg = pb.Wrench(
            header=pb.Header(seq=sample.sequence, time_s=sample.time_s),
            force=pb.Vector3(x=fx, y=fy, z=fz),
            torque=pb.Vector3(x=tx, y=ty, z=tz),
            frame_id="ft_sensor",
        )
        msg.header.stamp.FromNanoseconds(time.time_ns())
        self.topic.put(msg.SerializeToString(), device_ns(sample.time_s))
