from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ResetRequest(_message.Message):
    __slots__ = ("seed", "start", "client")
    SEED_FIELD_NUMBER: _ClassVar[int]
    START_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    seed: int
    start: str
    client: str
    def __init__(self, seed: _Optional[int] = ..., start: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class SceneRequest(_message.Message):
    __slots__ = ("scene", "seed", "client")
    SCENE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    scene: str
    seed: int
    client: str
    def __init__(self, scene: _Optional[str] = ..., seed: _Optional[int] = ..., client: _Optional[str] = ...) -> None: ...

class SceneReply(_message.Message):
    __slots__ = ("scene", "seed", "state_seq")
    SCENE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    STATE_SEQ_FIELD_NUMBER: _ClassVar[int]
    scene: str
    seed: int
    state_seq: int
    def __init__(self, scene: _Optional[str] = ..., seed: _Optional[int] = ..., state_seq: _Optional[int] = ...) -> None: ...

class DemonstrateRequest(_message.Message):
    __slots__ = ("style", "seed", "name", "topics", "metadata", "overwrite", "task", "client")
    class MetadataEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: MetadataRecord
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[MetadataRecord, _Mapping]] = ...) -> None: ...
    STYLE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    TOPICS_FIELD_NUMBER: _ClassVar[int]
    METADATA_FIELD_NUMBER: _ClassVar[int]
    OVERWRITE_FIELD_NUMBER: _ClassVar[int]
    TASK_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    style: str
    seed: int
    name: str
    topics: _containers.RepeatedScalarFieldContainer[str]
    metadata: _containers.MessageMap[str, MetadataRecord]
    overwrite: bool
    task: str
    client: str
    def __init__(self, style: _Optional[str] = ..., seed: _Optional[int] = ..., name: _Optional[str] = ..., topics: _Optional[_Iterable[str]] = ..., metadata: _Optional[_Mapping[str, MetadataRecord]] = ..., overwrite: _Optional[bool] = ..., task: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class MetadataRecord(_message.Message):
    __slots__ = ("entries",)
    class EntriesEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    ENTRIES_FIELD_NUMBER: _ClassVar[int]
    entries: _containers.ScalarMap[str, str]
    def __init__(self, entries: _Optional[_Mapping[str, str]] = ...) -> None: ...

class DemonstrateReply(_message.Message):
    __slots__ = ("name", "path", "topics", "style", "seed", "scene", "state_seq")
    NAME_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    TOPICS_FIELD_NUMBER: _ClassVar[int]
    STYLE_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SCENE_FIELD_NUMBER: _ClassVar[int]
    STATE_SEQ_FIELD_NUMBER: _ClassVar[int]
    name: str
    path: str
    topics: _containers.RepeatedScalarFieldContainer[str]
    style: str
    seed: int
    scene: str
    state_seq: int
    def __init__(self, name: _Optional[str] = ..., path: _Optional[str] = ..., topics: _Optional[_Iterable[str]] = ..., style: _Optional[str] = ..., seed: _Optional[int] = ..., scene: _Optional[str] = ..., state_seq: _Optional[int] = ...) -> None: ...

class AppearanceRequest(_message.Message):
    __slots__ = ("seed", "randomize", "distractors", "parts", "client")
    SEED_FIELD_NUMBER: _ClassVar[int]
    RANDOMIZE_FIELD_NUMBER: _ClassVar[int]
    DISTRACTORS_FIELD_NUMBER: _ClassVar[int]
    PARTS_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    seed: int
    randomize: bool
    distractors: int
    parts: _containers.RepeatedScalarFieldContainer[str]
    client: str
    def __init__(self, seed: _Optional[int] = ..., randomize: _Optional[bool] = ..., distractors: _Optional[int] = ..., parts: _Optional[_Iterable[str]] = ..., client: _Optional[str] = ...) -> None: ...

class AppearanceReply(_message.Message):
    __slots__ = ("seed", "randomized", "parts", "distractors", "applied", "state_seq")
    class AppliedEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    SEED_FIELD_NUMBER: _ClassVar[int]
    RANDOMIZED_FIELD_NUMBER: _ClassVar[int]
    PARTS_FIELD_NUMBER: _ClassVar[int]
    DISTRACTORS_FIELD_NUMBER: _ClassVar[int]
    APPLIED_FIELD_NUMBER: _ClassVar[int]
    STATE_SEQ_FIELD_NUMBER: _ClassVar[int]
    seed: int
    randomized: bool
    parts: _containers.RepeatedScalarFieldContainer[str]
    distractors: int
    applied: _containers.ScalarMap[str, str]
    state_seq: int
    def __init__(self, seed: _Optional[int] = ..., randomized: _Optional[bool] = ..., parts: _Optional[_Iterable[str]] = ..., distractors: _Optional[int] = ..., applied: _Optional[_Mapping[str, str]] = ..., state_seq: _Optional[int] = ...) -> None: ...

class DemonstratorRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class DemonstratorEvent(_message.Message):
    __slots__ = ("time_s", "phase", "message")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    PHASE_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    phase: str
    message: str
    def __init__(self, time_s: _Optional[float] = ..., phase: _Optional[str] = ..., message: _Optional[str] = ...) -> None: ...

class DemonstratorReply(_message.Message):
    __slots__ = ("active", "done", "opened", "events")
    ACTIVE_FIELD_NUMBER: _ClassVar[int]
    DONE_FIELD_NUMBER: _ClassVar[int]
    OPENED_FIELD_NUMBER: _ClassVar[int]
    EVENTS_FIELD_NUMBER: _ClassVar[int]
    active: bool
    done: bool
    opened: bool
    events: _containers.RepeatedCompositeFieldContainer[DemonstratorEvent]
    def __init__(self, active: _Optional[bool] = ..., done: _Optional[bool] = ..., opened: _Optional[bool] = ..., events: _Optional[_Iterable[_Union[DemonstratorEvent, _Mapping]]] = ...) -> None: ...

class MoveRequest(_message.Message):
    __slots__ = ("dx_m", "dy_m", "dyaw_deg", "client")
    DX_M_FIELD_NUMBER: _ClassVar[int]
    DY_M_FIELD_NUMBER: _ClassVar[int]
    DYAW_DEG_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    dx_m: float
    dy_m: float
    dyaw_deg: float
    client: str
    def __init__(self, dx_m: _Optional[float] = ..., dy_m: _Optional[float] = ..., dyaw_deg: _Optional[float] = ..., client: _Optional[str] = ...) -> None: ...

class MoveReply(_message.Message):
    __slots__ = ("grasp_position_m",)
    GRASP_POSITION_M_FIELD_NUMBER: _ClassVar[int]
    grasp_position_m: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, grasp_position_m: _Optional[_Iterable[float]] = ...) -> None: ...

class SnapshotRequest(_message.Message):
    __slots__ = ("width", "height", "client")
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    width: int
    height: int
    client: str
    def __init__(self, width: _Optional[int] = ..., height: _Optional[int] = ..., client: _Optional[str] = ...) -> None: ...

class SnapshotReply(_message.Message):
    __slots__ = ("width", "height", "rgb8", "time_s")
    WIDTH_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_FIELD_NUMBER: _ClassVar[int]
    RGB8_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    width: int
    height: int
    rgb8: bytes
    time_s: float
    def __init__(self, width: _Optional[int] = ..., height: _Optional[int] = ..., rgb8: _Optional[bytes] = ..., time_s: _Optional[float] = ...) -> None: ...

class GroundTruthRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class GroundTruthReply(_message.Message):
    __slots__ = ("scene", "time_s", "mechanism", "type", "joints", "is_open", "grasp_frame", "grasped", "fingers_on_knob")
    class JointsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    SCENE_FIELD_NUMBER: _ClassVar[int]
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    MECHANISM_FIELD_NUMBER: _ClassVar[int]
    TYPE_FIELD_NUMBER: _ClassVar[int]
    JOINTS_FIELD_NUMBER: _ClassVar[int]
    IS_OPEN_FIELD_NUMBER: _ClassVar[int]
    GRASP_FRAME_FIELD_NUMBER: _ClassVar[int]
    GRASPED_FIELD_NUMBER: _ClassVar[int]
    FINGERS_ON_KNOB_FIELD_NUMBER: _ClassVar[int]
    scene: str
    time_s: float
    mechanism: str
    type: str
    joints: _containers.ScalarMap[str, float]
    is_open: bool
    grasp_frame: _containers.RepeatedScalarFieldContainer[float]
    grasped: bool
    fingers_on_knob: int
    def __init__(self, scene: _Optional[str] = ..., time_s: _Optional[float] = ..., mechanism: _Optional[str] = ..., type: _Optional[str] = ..., joints: _Optional[_Mapping[str, float]] = ..., is_open: _Optional[bool] = ..., grasp_frame: _Optional[_Iterable[float]] = ..., grasped: _Optional[bool] = ..., fingers_on_knob: _Optional[int] = ...) -> None: ...
