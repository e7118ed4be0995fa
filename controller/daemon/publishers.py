"""Topics the loop publishes itself: ``state`` (decimated), ``wrench``, ``tf``, ``skill`` and
``robot_description``.

Encoding one state message costs ~10 µs (protobuf plus a plain-float quaternion) and a zenoh
put under 1 µs (zenoh's own threads do the sending), so publishing stays on the loop thread:
handing the data to another Python thread would cost as much in copies and add waits for the
interpreter lock. Puts use CongestionControl.DROP, so a slow subscriber can never block the
loop or make a queue grow; state goes out ``express`` (unbatched) for latency.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol

import numpy as np
import zenoh
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.message import Message
from numpy.typing import NDArray

from controller.daemon.recorder import Recordings
from controller.daemon.robot_description import (
    LEFT_FINGER,
    LINK_FRAMES,
    RIGHT_FINGER,
    panda_description,
)
from controller.daemon.timing import SKILL_PERIOD_MS, DeviceClockSlots
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import encoding_of
from controller.streams import matched
from drivers.arm import ArmState
from drivers.errors import DriverError
from drivers.force_torque import WrenchSample
from drivers.gripper import GripperState
from drivers.panda.kinematics import DH_TABLE, HAND_TCP_OFFSET_M, child_offset
from drivers.panda.shape import FINGER_BASE_M
from drivers.spatial import quat_xyzw_from_matrix

if TYPE_CHECKING:
    from controller.daemon.skills.base import LiveState
    from controller.daemon.skills.registry import SkillPlan


def device_ns(time_s: float) -> int:
    """A device time [s] as the log time of a recording [ns]: recordings run on the device
    clock, so a fast-pace sim's plays on the sim's timeline (the headers keep the wall
    clock)."""
    return round(time_s * 1e9)


#: The frames of the rig, as ``tf`` names them (the wrench's and the camera's frame ids).
BASE, FLANGE, HAND, FT_SENSOR = "base", "flange", "hand", "ft_sensor"
#: ``tf`` goes out once per this much device time [ms]: a 3-D view needs no more than 100 Hz.
TF_PERIOD_MS = 10
#: ``robot_description`` (static) goes out once per this much device time [ms], for viewers
#: that join late.
DESCRIPTION_PERIOD_MS = 1000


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
    does), whose messages also go to the active recordings.

    Whether it has subscribers comes from a matching listener while it has some: asking
    zenoh (``matching_status``) costs some 20 µs, and the I/O process asks for every topic
    on every tick. While the listener says none, zenoh is asked all the same: the listener
    hears of a new subscriber a moment after zenoh does, and a message for a client that
    has just subscribed (an event it then asks for) must not be dropped."""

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
        # The listener first, then the status as it stands: a change in between is not lost.
        self._matching_listener = self._publisher.declare_matching_listener(self._on_matching)
        self._matching = matched(self._publisher)

    def _on_matching(self, status: zenoh.MatchingStatus) -> None:
        """Called on a zenoh thread when the first subscriber comes or the last one goes."""
        self._matching = bool(status.matching)

    def put(self, data: bytes, log_ns: int) -> None:
        self._publisher.put(data)
        self.count += 1
        if self._recordings.active:
            self._recordings.offer(self.key, data, log_ns)

    @property
    def has_subscribers(self) -> bool:
        return self._matching or matched(self._publisher)

    @property
    def wanted(self) -> bool:
        return self._matching or self._recordings.active or matched(self._publisher)

    def undeclare(self) -> None:
        self._matching_listener.undeclare()
        self._publisher.undeclare()


class StatePublisher:
    """``state`` once per ``decimation`` ms of device time (``DeviceClockSlots``), and the
    ``tf`` derived from it by ``frames`` on its own slots."""

    def __init__(
        self, topic: Output, decimation: int = 1, frames: FramePublisher | None = None
    ) -> None:
        if decimation < 1:
            raise ValueError(f"state decimation: {decimation} must be at least 1")
        self.topic = topic
        self.decimation = decimation
        self.frames = frames
        self._slots = DeviceClockSlots(decimation)
        self._seq = 0
        self._msg = pb.ArmState()

    @property
    def last_seq(self) -> int:
        """The ``seq`` of the last state published (0 before the first)."""
        return self._seq

    def new_world(self) -> int:
        """``ports.StateOutput.new_world``: here the mark is the last ``seq`` published. The
        new world's state and ``tf`` take their slots on its clock alone."""
        self._slots.restart()
        if self.frames is not None:
            self.frames.new_world()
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
        if self.frames is not None:
            self.frames.maybe_publish(state, gripper_width_m)
        if not self._slots.due(state.time_s) or not self.topic.wanted:
            return
        self._seq += 1
        pose = state.ee_pose
        # One message, filled in place each time: building one from keyword arguments (its
        # nested messages too) costs twice as much, ~28 against ~14 µs with upb.
        msg = self._msg
        msg.header.seq, msg.header.time_s = self._seq, state.time_s
        msg.q[:] = state.q.tolist()
        msg.dq[:] = state.dq.tolist()
        msg.tau_j[:] = state.tau_j.tolist()
        msg.tau_ext[:] = state.tau_ext.tolist()
        position, orientation = msg.ee_pose.position, msg.ee_pose.orientation
        position.x, position.y, position.z = pose[:3, 3].tolist()
        orientation.x, orientation.y, orientation.z, orientation.w = quat_xyzw_from_matrix(
            pose[:3, :3]
        )
        msg.ee_twist[:] = ee_twist.tolist()
        force, torque = msg.force_base, msg.torque_base
        force.x, force.y, force.z, torque.x, torque.y, torque.z = wrench_base.tolist()
        msg.gripper_width_m = gripper_width_m
        msg.mode = mode
        msg.active_skill = active_skill
        msg.errors[:] = [*state.errors, *errors]
        # Stamped last, just before serialising: the stamp is the publication time.
        msg.header.stamp.FromNanoseconds(time.time_ns())
        self.topic.put(msg.SerializeToString(), device_ns(state.time_s))


def _vector3(v: NDArray[np.float64]) -> pb.Vector3:
    x, y, z = v.tolist()
    return pb.Vector3(x=x, y=y, z=z)


class SkillPublisher:
    """``skill`` every ``SKILL_PERIOD_MS`` of device time while a skill with a live state (an
    ECE skill) runs: its m̂, f̂, executed direction and PFO particles, ~1.3 kB with 100."""

    def __init__(self, topic: Output) -> None:
        self.topic = topic
        self._slots = DeviceClockSlots(SKILL_PERIOD_MS)

    def maybe_publish(self, time_s: float, plan: SkillPlan | None) -> None:
        due = self._slots.due(time_s)  # every tick, a skill or not: see DeviceClockSlots
        if plan is None or not due or not self.topic.wanted:
            return
        live = plan.skill.live()
        if live is not None:
            self.publish(time_s, plan.id, plan.type_name, live)

    def publish(self, time_s: float, skill_id: str, type_name: str, live: LiveState) -> None:
        """One ``skill`` message, now (the loop process has taken the slot)."""
        msg = pb.SkillState(
            header=pb.Header(time_s=time_s),
            id=skill_id,
            type=type_name,
            ece=live.ece,
            motion=_vector3(live.motion),
            force=_vector3(live.force),
            direction=_vector3(live.direction),
            particles=live.particles.ravel().tolist(),
            trials=live.trials,
        )
        msg.header.stamp.FromNanoseconds(time.time_ns())
        self.topic.put(msg.SerializeToString(), device_ns(time_s))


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
            frame_id=FT_SENSOR,
        )
        msg.header.stamp.FromNanoseconds(time.time_ns())
        self.topic.put(msg.SerializeToString(), device_ns(sample.time_s))


def frame_transform(
    parent: str, child: str, transform: NDArray[np.float64], stamp_ns: int
) -> FrameTransform:
    """``child`` in ``parent`` coordinates (a 4x4 transform) as a foxglove.FrameTransform."""
    qx, qy, qz, qw = quat_xyzw_from_matrix(transform[:3, :3])
    x, y, z = transform[:3, 3].tolist()
    out = FrameTransform(
        parent_frame_id=parent,
        child_frame_id=child,
        translation=Vector3(x=x, y=y, z=z),
        rotation=Quaternion(x=qx, y=qy, z=qz, w=qw),
    )
    out.timestamp.FromNanoseconds(stamp_ns)
    return out


class FramePublisher:
    """``tf`` (foxglove.FrameTransforms) every ``TF_PERIOD_MS`` of device time: the flange
    in the base from the state's end-effector pose, the rig's fixed frames on the flange
    (the hand's TCP, the F/T sensor, the camera), the joint frames ``link1``..``link7`` from
    the joint positions, and the fingers on the hand from the gripper's width, so that
    Foxglove's 3-D panel and any tf reader can place the wrench, the images and the robot
    description's links. ``robot_description`` goes out once per ``DESCRIPTION_PERIOD_MS``
    (and at the start of each recording, ``controller.daemon.recording_services``).

    Args:
        flange_to_ee: The hand's TCP in flange coordinates (``Arm.flange_to_ee``).
        fixed: Child frame -> what gives its transform in flange coordinates. A device that
            knows it only once connected (the sim camera, connected by its own thread)
            raises DriverError until then, and its frame joins when it can.
        description: Where ``robot_description`` goes (None: nowhere).
    """

    def __init__(
        self,
        topic: Output,
        flange_to_ee: NDArray[np.float64],
        fixed: dict[str, Callable[[], NDArray[np.float64]]],
        description: Output | None = None,
    ) -> None:
        self.topic = topic
        self._ee_to_flange = np.linalg.inv(flange_to_ee)
        self._known: dict[str, NDArray[np.float64]] = {HAND: flange_to_ee.copy()}
        self._pending = dict(fixed)
        self._slots = DeviceClockSlots(TF_PERIOD_MS)
        # Built once per set of known frames and updated in place: the fixed frames' poses
        # never change, so each tick only stamps them (a transform costs ~17 µs to build).
        self._msg: FrameTransforms | None = None
        self._description = description
        self.description_bytes = panda_description(BASE, HAND).SerializeToString()
        self._description_slots = DeviceClockSlots(DESCRIPTION_PERIOD_MS)

    def new_world(self) -> None:
        """The frames take their slots on a new world's clock alone (``StatePublisher``)."""
        self._slots.restart()

    def _resolve(self) -> None:
        for child, transform in list(self._pending.items()):
            try:
                self._known[child] = np.array(transform(), dtype=float)
            except DriverError:
                continue
            del self._pending[child]
            self._msg = None

    def _message(self) -> FrameTransforms:
        """[base→flange, base→link1→...→link7, hand→left/right finger, flange→fixed ...]:
        the moving ones first, at fixed places, so each publish updates them by index."""
        if self._msg is None:
            chain = zip((BASE, *LINK_FRAMES[:-1]), LINK_FRAMES, strict=True)
            self._msg = FrameTransforms(
                transforms=[
                    frame_transform(BASE, FLANGE, np.eye(4), 0),
                    *(frame_transform(parent, link, _translation(i), 0)
                      for i, (parent, link) in enumerate(chain)),
                    frame_transform(HAND, LEFT_FINGER, np.eye(4), 0),
                    frame_transform(HAND, RIGHT_FINGER, np.eye(4), 0),
                    *(frame_transform(FLANGE, c, t, 0) for c, t in self._known.items()),
                ]
            )  # fmt: skip
        return self._msg

    def maybe_publish(self, state: ArmState, gripper_width_m: float = math.nan) -> None:
        if self._description is not None and self._description_slots.due(state.time_s):
            if self._description.wanted:
                self._description.put(self.description_bytes, device_ns(state.time_s))
        if not self._slots.due(state.time_s) or not self.topic.wanted:
            return
        if self._pending:
            self._resolve()
        stamp_ns = device_ns(state.time_s)
        msg = self._message()
        transforms = msg.transforms
        base_to_flange = state.ee_pose @ self._ee_to_flange
        qx, qy, qz, qw = quat_xyzw_from_matrix(base_to_flange[:3, :3])
        x, y, z = base_to_flange[:3, 3].tolist()
        t, r = transforms[0].translation, transforms[0].rotation
        t.x, t.y, t.z = x, y, z
        r.x, r.y, r.z, r.w = qx, qy, qz, qw
        # Each link turns about its own z by q_i after DH's fixed turn about x by alpha_i,
        # so its rotation in its parent is q_x(alpha_i) ⊗ q_z(q_i), in closed form, and its
        # translation never changes: 7 links for ~10 µs, where 4×4 products cost ~500 µs.
        for transform, (c_alpha, s_alpha), theta in zip(
            transforms[1:_FINGERS_AT], _HALF_ALPHAS, state.q.tolist(), strict=True
        ):
            c, s = math.cos(0.5 * theta), math.sin(0.5 * theta)
            r = transform.rotation
            r.x, r.y, r.z, r.w = s_alpha * c, -s_alpha * s, c_alpha * s, c_alpha * c
        half = 0.0 if math.isnan(gripper_width_m) else gripper_width_m / 2
        fingers = transforms[_FINGERS_AT : _FINGERS_AT + 2]
        for transform, sign in zip(fingers, (1.0, -1.0), strict=True):
            t = transform.translation
            t.x, t.y, t.z = 0.0, sign * half, FINGER_BASE_M - HAND_TCP_OFFSET_M
        seconds, nanos = divmod(stamp_ns, 1_000_000_000)
        for transform in transforms:
            transform.timestamp.seconds, transform.timestamp.nanos = seconds, nanos
        self.topic.put(msg.SerializeToString(), stamp_ns)


#: Where the finger frames sit in ``FramePublisher``'s message: after the flange and links.
_FINGERS_AT = 1 + len(LINK_FRAMES)
#: (cos, sin) of half of each joint's DH alpha.
_HALF_ALPHAS = tuple((math.cos(alpha / 2), math.sin(alpha / 2)) for _, _, alpha in DH_TABLE)


def _translation(i: int) -> NDArray[np.float64]:
    """Joint frame i+1's origin in frame i's (i = 0: the base) as a 4×4 transform."""
    out = np.eye(4)
    out[:3, 3] = child_offset(i)
    return out


class GripperStatePublisher:
    """``gripper``: each state the gripper's poller reads (``gripper.GripperService``),
    logged on the loop's device clock."""

    def __init__(self, topic: Output, clock: Callable[[], float]) -> None:
        self._topic = topic
        self._clock = clock
        self._seq = 0

    def publish(self, state: GripperState) -> None:
        self._seq += 1
        msg = pb.GripperState(
            header=pb.Header(seq=self._seq, time_s=state.time_s),
            width_m=state.width_m,
            is_grasped=state.is_grasped,
            is_moving=state.is_moving,
        )
        msg.header.stamp.FromNanoseconds(time.time_ns())
        self._topic.put(msg.SerializeToString(), device_ns(self._clock()))
