"""Conversions between driver types (numpy) and wire messages (protobuf).

This is the wire's border for quaternions: ``pose_to_msg`` and ``pose_from_msg`` are where
a rotation becomes a ``Quaternion`` message and back. Foxglove's schemas order it (x, y, z,
w), which is the project's order too (``drivers/spatial.py``), so nothing is reordered."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from google.protobuf.message import Message
from numpy.typing import NDArray

from controller.protocol import tether_pb2 as pb
from drivers.arm import ArmState
from drivers.force_torque import WrenchSample
from drivers.spatial import matrix_from_quat_xyzw, quat_xyzw_from_matrix


def header(seq: int, time_s: float, wall_ns: int | None = None) -> pb.Header:
    """A header stamped with the wall clock now (or ``wall_ns``)."""
    msg = pb.Header(seq=seq, time_s=time_s)
    msg.stamp.FromNanoseconds(time.time_ns() if wall_ns is None else wall_ns)
    return msg


def vector3(values: NDArray[np.float64]) -> pb.Vector3:
    x, y, z = values.tolist() if isinstance(values, np.ndarray) else map(float, values)
    return pb.Vector3(x=x, y=y, z=z)


def array3(msg: pb.Vector3) -> NDArray[np.float64]:
    return np.array([msg.x, msg.y, msg.z])


def pose_to_msg(pose: NDArray[np.float64]) -> pb.Pose:
    """A (4, 4) transform as position + quaternion (x, y, z, w): the wire's order (Foxglove's
    ``Pose``) is the project's, so the fields are filled as they come."""
    x, y, z, w = quat_xyzw_from_matrix(pose[:3, :3])
    px, py, pz = pose[:3, 3].tolist()
    return pb.Pose(
        position=pb.Vector3(x=px, y=py, z=pz), orientation=pb.Quaternion(x=x, y=y, z=z, w=w)
    )


def pose_from_msg(msg: pb.Pose) -> NDArray[np.float64]:
    """The (4, 4) transform of a Pose message (its quaternion read as (x, y, z, w))."""
    out = np.eye(4)
    q = msg.orientation
    out[:3, :3] = matrix_from_quat_xyzw((q.x, q.y, q.z, q.w))
    out[:3, 3] = array3(msg.position)
    return out


def sensor_pose(
    ee_pose: NDArray[np.float64],
    flange_to_ee: NDArray[np.float64],
    flange_to_sensor: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The F/T sensor frame (4, 4) in the base frame."""
    return ee_pose @ np.linalg.inv(flange_to_ee) @ flange_to_sensor


def wrench_in_base(
    sample: WrenchSample, sensor_in_base: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(force [N], torque [Nm]) of a sensor-frame sample, rotated into the base frame."""
    rot = sensor_in_base[:3, :3]
    return rot @ sample.force_n, rot @ sample.torque_nm


def wrench_msg(sample: WrenchSample, frame_id: str = "ft_sensor") -> pb.Wrench:
    return pb.Wrench(
        header=header(sample.sequence, sample.time_s),
        force=vector3(sample.force_n),
        torque=vector3(sample.torque_nm),
        frame_id=frame_id,
    )


def arm_state_msg(
    state: ArmState,
    seq: int,
    ee_twist: NDArray[np.float64],
    force_base: NDArray[np.float64],
    torque_base: NDArray[np.float64],
    gripper_width_m: float,
    mode: str,
    active_skill: str = "",
    errors: tuple[str, ...] = (),
) -> pb.ArmState:
    """The ``state`` topic's message for one tick."""
    return pb.ArmState(
        header=header(seq, state.time_s),
        q=state.q.tolist(),
        dq=state.dq.tolist(),
        tau_j=state.tau_j.tolist(),
        tau_ext=state.tau_ext.tolist(),
        ee_pose=pose_to_msg(state.ee_pose),
        ee_twist=np.asarray(ee_twist, dtype=np.float64).tolist(),
        force_base=vector3(force_base),
        torque_base=vector3(torque_base),
        gripper_width_m=gripper_width_m,
        mode=mode,
        active_skill=active_skill,
        errors=list(state.errors) + list(errors),
    )


def message_dict(msg: Message) -> dict[str, Any]:
    """A message as plain data, every field included (absent ``optional`` ones as None):
    what a command prints as JSON. (``json_format.MessageToDict`` writes 64-bit integers as
    strings, as the JSON mapping of protobuf asks; a report wants numbers.)"""
    out: dict[str, Any] = {}
    for field in msg.DESCRIPTOR.fields:
        value = getattr(msg, field.name)
        if field.has_presence and not field.is_repeated and not msg.HasField(field.name):
            out[field.name] = None
        elif field.message_type is not None and field.message_type.GetOptions().map_entry:
            entry = field.message_type.fields_by_name["value"]
            out[field.name] = {
                k: message_dict(v) if entry.message_type is not None else v
                for k, v in value.items()
            }
        elif field.is_repeated:
            out[field.name] = [
                message_dict(v) if field.message_type is not None else v for v in value
            ]
        elif field.message_type is not None:
            out[field.name] = message_dict(value)
        else:
            out[field.name] = value
    return out
