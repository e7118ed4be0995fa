import datetime

from google.protobuf import timestamp_pb2 as _timestamp_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Header(_message.Message):
    __slots__ = ("seq", "time_s", "stamp")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    STAMP_FIELD_NUMBER: _ClassVar[int]
    seq: int
    time_s: float
    stamp: _timestamp_pb2.Timestamp
    def __init__(self, seq: _Optional[int] = ..., time_s: _Optional[float] = ..., stamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ...) -> None: ...

class Vector3(_message.Message):
    __slots__ = ("x", "y", "z")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ...) -> None: ...

class Quaternion(_message.Message):
    __slots__ = ("x", "y", "z", "w")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    W_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    w: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ..., w: _Optional[float] = ...) -> None: ...

class Pose(_message.Message):
    __slots__ = ("position", "orientation")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    position: Vector3
    orientation: Quaternion
    def __init__(self, position: _Optional[_Union[Vector3, _Mapping]] = ..., orientation: _Optional[_Union[Quaternion, _Mapping]] = ...) -> None: ...

class Wrench(_message.Message):
    __slots__ = ("header", "force", "torque", "frame_id")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    FORCE_FIELD_NUMBER: _ClassVar[int]
    TORQUE_FIELD_NUMBER: _ClassVar[int]
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    header: Header
    force: Vector3
    torque: Vector3
    frame_id: str
    def __init__(self, header: _Optional[_Union[Header, _Mapping]] = ..., force: _Optional[_Union[Vector3, _Mapping]] = ..., torque: _Optional[_Union[Vector3, _Mapping]] = ..., frame_id: _Optional[str] = ...) -> None: ...

class ArmState(_message.Message):
    __slots__ = ("header", "q", "dq", "tau_j", "tau_ext", "ee_pose", "ee_twist", "force_base", "torque_base", "gripper_width_m", "mode", "active_skill", "errors")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    Q_FIELD_NUMBER: _ClassVar[int]
    DQ_FIELD_NUMBER: _ClassVar[int]
    TAU_J_FIELD_NUMBER: _ClassVar[int]
    TAU_EXT_FIELD_NUMBER: _ClassVar[int]
    EE_POSE_FIELD_NUMBER: _ClassVar[int]
    EE_TWIST_FIELD_NUMBER: _ClassVar[int]
    FORCE_BASE_FIELD_NUMBER: _ClassVar[int]
    TORQUE_BASE_FIELD_NUMBER: _ClassVar[int]
    GRIPPER_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_SKILL_FIELD_NUMBER: _ClassVar[int]
    ERRORS_FIELD_NUMBER: _ClassVar[int]
    header: Header
    q: _containers.RepeatedScalarFieldContainer[float]
    dq: _containers.RepeatedScalarFieldContainer[float]
    tau_j: _containers.RepeatedScalarFieldContainer[float]
    tau_ext: _containers.RepeatedScalarFieldContainer[float]
    ee_pose: Pose
    ee_twist: _containers.RepeatedScalarFieldContainer[float]
    force_base: Vector3
    torque_base: Vector3
    gripper_width_m: float
    mode: str
    active_skill: str
    errors: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, header: _Optional[_Union[Header, _Mapping]] = ..., q: _Optional[_Iterable[float]] = ..., dq: _Optional[_Iterable[float]] = ..., tau_j: _Optional[_Iterable[float]] = ..., tau_ext: _Optional[_Iterable[float]] = ..., ee_pose: _Optional[_Union[Pose, _Mapping]] = ..., ee_twist: _Optional[_Iterable[float]] = ..., force_base: _Optional[_Union[Vector3, _Mapping]] = ..., torque_base: _Optional[_Union[Vector3, _Mapping]] = ..., gripper_width_m: _Optional[float] = ..., mode: _Optional[str] = ..., active_skill: _Optional[str] = ..., errors: _Optional[_Iterable[str]] = ...) -> None: ...

class GripperState(_message.Message):
    __slots__ = ("header", "width_m", "is_grasped", "is_moving")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    IS_GRASPED_FIELD_NUMBER: _ClassVar[int]
    IS_MOVING_FIELD_NUMBER: _ClassVar[int]
    header: Header
    width_m: float
    is_grasped: bool
    is_moving: bool
    def __init__(self, header: _Optional[_Union[Header, _Mapping]] = ..., width_m: _Optional[float] = ..., is_grasped: _Optional[bool] = ..., is_moving: _Optional[bool] = ...) -> None: ...

class Event(_message.Message):
    __slots__ = ("header", "kind", "source", "message", "details_json")
    class Kind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        KIND_UNSPECIFIED: _ClassVar[Event.Kind]
        SKILL_STARTED: _ClassVar[Event.Kind]
        TRANSITION: _ClassVar[Event.Kind]
        CONTACT: _ClassVar[Event.Kind]
        SKILL_DONE: _ClassVar[Event.Kind]
        SKILL_FAILED: _ClassVar[Event.Kind]
        SAFETY_STOP: _ClassVar[Event.Kind]
        REJECTED: _ClassVar[Event.Kind]
        MODE_CHANGED: _ClassVar[Event.Kind]
        WATCHDOG: _ClassVar[Event.Kind]
        INFO: _ClassVar[Event.Kind]
    KIND_UNSPECIFIED: Event.Kind
    SKILL_STARTED: Event.Kind
    TRANSITION: Event.Kind
    CONTACT: Event.Kind
    SKILL_DONE: Event.Kind
    SKILL_FAILED: Event.Kind
    SAFETY_STOP: Event.Kind
    REJECTED: Event.Kind
    MODE_CHANGED: Event.Kind
    WATCHDOG: Event.Kind
    INFO: Event.Kind
    HEADER_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    DETAILS_JSON_FIELD_NUMBER: _ClassVar[int]
    header: Header
    kind: Event.Kind
    source: str
    message: str
    details_json: str
    def __init__(self, header: _Optional[_Union[Header, _Mapping]] = ..., kind: _Optional[_Union[Event.Kind, str]] = ..., source: _Optional[str] = ..., message: _Optional[str] = ..., details_json: _Optional[str] = ...) -> None: ...

class TwistCommand(_message.Message):
    __slots__ = ("seq", "twist", "deadline_ms", "stamp", "client")
    SEQ_FIELD_NUMBER: _ClassVar[int]
    TWIST_FIELD_NUMBER: _ClassVar[int]
    DEADLINE_MS_FIELD_NUMBER: _ClassVar[int]
    STAMP_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    seq: int
    twist: _containers.RepeatedScalarFieldContainer[float]
    deadline_ms: float
    stamp: _timestamp_pb2.Timestamp
    client: str
    def __init__(self, seq: _Optional[int] = ..., twist: _Optional[_Iterable[float]] = ..., deadline_ms: _Optional[float] = ..., stamp: _Optional[_Union[datetime.datetime, _timestamp_pb2.Timestamp, _Mapping]] = ..., client: _Optional[str] = ...) -> None: ...

class StopCommand(_message.Message):
    __slots__ = ("reason",)
    REASON_FIELD_NUMBER: _ClassVar[int]
    reason: str
    def __init__(self, reason: _Optional[str] = ...) -> None: ...

class Request(_message.Message):
    __slots__ = ("client", "payload_json")
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    PAYLOAD_JSON_FIELD_NUMBER: _ClassVar[int]
    client: str
    payload_json: str
    def __init__(self, client: _Optional[str] = ..., payload_json: _Optional[str] = ...) -> None: ...

class Reply(_message.Message):
    __slots__ = ("ok", "error", "error_field", "payload_json", "data")
    OK_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_FIELD_NUMBER: _ClassVar[int]
    PAYLOAD_JSON_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    ok: bool
    error: str
    error_field: str
    payload_json: str
    data: bytes
    def __init__(self, ok: _Optional[bool] = ..., error: _Optional[str] = ..., error_field: _Optional[str] = ..., payload_json: _Optional[str] = ..., data: _Optional[bytes] = ...) -> None: ...
