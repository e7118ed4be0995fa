"""A recorded demonstration (MCAP) as numpy arrays: what the learning pipelines read.

The ``state`` topic carries the RA-L data at 100 Hz: end-effector pose and the wrist F/T
wrench rotated into the base frame. The sensor reads the environment's force on the tool;
the demonstrator applied the opposite. Images are indexed, not loaded: ``color_frames``
decodes them on demand.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from numpy.typing import NDArray

from controller.protocol import Keys
from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import array3, pose_from_msg
from controller.recording import RecordingError, read_messages, read_metadata

METADATA = "tether.demo"
#: The message of each topic a demonstration is read from.
STATE_TYPE = pb.ArmState.DESCRIPTOR
EVENT_TYPE = pb.Event.DESCRIPTOR
IMAGE_TYPE = RawImage.DESCRIPTOR


@dataclass(frozen=True)
class DemoEvent:
    """An event of the recording (teacher phase changes, mode changes)."""

    time_s: float
    kind: int
    source: str
    message: str
    details: dict[str, object] = field(default_factory=dict)


@dataclass(frozen=True)
class Demonstration:
    """Attributes:
    times_s: Device (sim) time of each state sample (N,) [s].
    positions: End-effector positions (N, 3) [m], base frame.
    rotations: End-effector orientations (N, 3, 3), base frame.
    forces_base: Wrist F/T force (N, 3) [N] in the base frame, as the sensor reads it.
    torques_base: Wrist F/T torque (N, 3) [Nm] about the sensor, in the base frame.
    image_times_s: Device time of each colour frame (M,) [s].
    image_state_index: For each colour frame, the state sample nearest in time (M,).
    events: The recording's events, in time order.
    metadata: The ``tether.demo`` record (scene, teacher, seed, versions, ...).
    """

    path: Path
    times_s: NDArray[np.float64]
    positions: NDArray[np.float64]
    rotations: NDArray[np.float64]
    forces_base: NDArray[np.float64]
    torques_base: NDArray[np.float64]
    image_times_s: NDArray[np.float64]
    image_state_index: NDArray[np.int64]
    events: list[DemoEvent]
    metadata: dict[str, str]

    def not_opened_warning(self, path: str | Path) -> str | None:
        """What to tell a learner when the recording says the mechanism did not open (the
        teacher's or the operator's verdict); None when it opened or does not say."""
        opened = self.metadata.get("opened", "true")
        if opened == "true":
            return None
        return (
            f"warning: {path} says the mechanism did not open in it (opened={opened}); "
            "the policy learns what it shows"
        )

    def __len__(self) -> int:
        return len(self.times_s)

    @property
    def applied_forces_base(self) -> NDArray[np.float64]:
        """Force (N, 3) [N] the demonstrator applied to the mechanism: minus the reading."""
        return -self.forces_base


def load_demonstration(path: str | Path, robot: str = "panda") -> Demonstration:
    """Read a demonstration MCAP. Raises ValueError if it has no state samples, and
    RecordingError (a ValueError naming the file) if it is cut off, damaged or not MCAP at
    all."""
    path = Path(path)
    keys = Keys(robot)
    color = keys.camera("wrist", "color")
    times, positions, rotations, forces, torques = [], [], [], [], []
    state_log_ns: list[int] = []
    image_log_ns: list[int] = []
    events: list[DemoEvent] = []
    expected = {keys.state: STATE_TYPE, keys.events: EVENT_TYPE, color: IMAGE_TYPE}
    checked: set[object] = set()  # the descriptors found to be ours
    for record in read_messages(path, list(expected)):
        msg = record.message
        if getattr(msg, "DESCRIPTOR", None) not in checked:
            _check_type(path, record.topic, msg, expected[record.topic])
            checked.add(msg.DESCRIPTOR)
        if record.topic == keys.state:
            try:
                pose = pose_from_msg(msg.ee_pose)
            except ValueError as exc:  # no orientation at all: a zero quaternion
                raise RecordingError(
                    f"{path}: the {record.topic} message logged at {record.log_time_ns} ns "
                    f"has no usable end-effector pose ({exc})"
                ) from None
            state_log_ns.append(record.log_time_ns)
            times.append(msg.header.time_s)
            positions.append(pose[:3, 3])
            rotations.append(pose[:3, :3])
            forces.append(array3(msg.force_base))
            torques.append(array3(msg.torque_base))
        elif record.topic == keys.events:
            details = _details(path, msg.details_json)
            events.append(DemoEvent(msg.header.time_s, msg.kind, msg.source, msg.message, details))
        else:
            image_log_ns.append(record.log_time_ns)
    if not times:
        raise ValueError(f"{path}: no {keys.state} messages: not a demonstration")
    t = np.array(times)
    # Images carry no device time, but the recorder logs every topic on one clock: each
    # frame belongs with the state logged nearest to it (whatever the pace of the sim).
    logged = np.array(state_log_ns, dtype=np.int64)
    image_log = np.array(image_log_ns, dtype=np.int64)
    last = len(logged) - 1
    right = np.clip(np.searchsorted(logged, image_log), min(1, last), last)
    left = np.maximum(right - 1, 0)
    nearer_left = np.abs(image_log - logged[left]) <= np.abs(logged[right] - image_log)
    nearest = np.where(nearer_left, left, right)
    image_t = t[nearest]
    return Demonstration(
        path=path,
        times_s=t,
        positions=np.array(positions),
        rotations=np.array(rotations),
        forces_base=np.array(forces),
        torques_base=np.array(torques),
        image_times_s=image_t.astype(np.float64),
        image_state_index=np.asarray(nearest, dtype=np.int64),
        events=events,
        metadata=read_metadata(path).get(METADATA, {}),
    )


def _check_type(path: Path, topic: str, msg: object, expected: Any) -> None:
    """A damaged schema can decode a channel as another message, or as ours with a field
    renamed or retyped: say so, naming the file."""
    descriptor = getattr(msg, "DESCRIPTOR", None)
    if descriptor is expected or (descriptor is not None and _same_schema(descriptor, expected)):
        return
    name = getattr(descriptor, "full_name", type(msg).__name__)
    raise RecordingError(
        f"{path}: {topic} holds {name} messages whose schema is not {expected.full_name}'s"
    )


def _same_schema(given: Any, expected: Any) -> bool:
    """Whether ``given`` has every field of ``expected`` (ours, which is not recursive), with
    its number, type and cardinality."""
    if given.full_name != expected.full_name:
        return False
    for ours in expected.fields:
        theirs = given.fields_by_name.get(ours.name)
        if theirs is None or (theirs.number, theirs.type, theirs.is_repeated) != (
            ours.number,
            ours.type,
            ours.is_repeated,
        ):
            return False
        kind = ours.message_type
        if kind is not None and not _same_schema(theirs.message_type, kind):
            return False
    return True


def _details(path: Path, text: str) -> dict[str, object]:
    """An event's ``details_json``; RecordingError naming the file if it is not an object."""
    if not text:
        return {}
    try:
        details = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise RecordingError(f"{path}: an event's details_json is not JSON ({exc})") from None
    if not isinstance(details, dict):
        raise RecordingError(f"{path}: an event's details_json is not a JSON object")
    return details


def color_frames(path: str | Path, robot: str = "panda") -> Iterator[tuple[int, NDArray[np.uint8]]]:
    """The recording's wrist colour frames, decoded one at a time: (log time [ns], (H, W, 3))."""
    topic = Keys(robot).camera("wrist", "color")
    for record in read_messages(path, [topic]):
        msg = record.message
        if len(msg.data) != msg.height * msg.width * 3:
            raise RecordingError(
                f"{path}: the {topic} frame logged at {record.log_time_ns} ns holds "
                f"{len(msg.data)} bytes, not {msg.width}x{msg.height} rgb8"
            )
        image = np.frombuffer(msg.data, dtype=np.uint8).reshape(msg.height, msg.width, 3)
        yield record.log_time_ns, image
