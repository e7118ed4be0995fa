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

class SkillState(_message.Message):
    __slots__ = ("header", "id", "type", "ece", "motion", "force", "direction", "particles", "trials")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ID_FIELD_NUMBER: _ClassVar[int]
    TYPE_FIELD_NUMBER: _ClassVar[int]
    ECE_FIELD_NUMBER: _ClassVar[int]
    MOTION_FIELD_NUMBER: _ClassVar[int]
    FORCE_FIELD_NUMBER: _ClassVar[int]
    DIRECTION_FIELD_NUMBER: _ClassVar[int]
    PARTICLES_FIELD_NUMBER: _ClassVar[int]
    TRIALS_FIELD_NUMBER: _ClassVar[int]
    header: Header
    id: str
    type: str
    ece: int
    motion: Vector3
    force: Vector3
    direction: Vector3
    particles: _containers.RepeatedScalarFieldContainer[float]
    trials: int
    def __init__(self, header: _Optional[_Union[Header, _Mapping]] = ..., id: _Optional[str] = ..., type: _Optional[str] = ..., ece: _Optional[int] = ..., motion: _Optional[_Union[Vector3, _Mapping]] = ..., force: _Optional[_Union[Vector3, _Mapping]] = ..., direction: _Optional[_Union[Vector3, _Mapping]] = ..., particles: _Optional[_Iterable[float]] = ..., trials: _Optional[int] = ...) -> None: ...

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

class Error(_message.Message):
    __slots__ = ("reason", "field")
    REASON_FIELD_NUMBER: _ClassVar[int]
    FIELD_FIELD_NUMBER: _ClassVar[int]
    reason: str
    field: str
    def __init__(self, reason: _Optional[str] = ..., field: _Optional[str] = ...) -> None: ...

class InfoRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class InfoReply(_message.Message):
    __slots__ = ("protocol", "robot", "pid", "uptime_s", "backends", "mode", "modes", "active_skill", "skills", "services", "topics", "key_prefix", "state_rate_hz", "default_deadline_ms", "safety", "force_limit_active", "camera_started", "recordings", "record_dir", "clients", "transport", "threads", "backend_info", "backend_options", "control_holder", "lease_lapse_ms")
    class BackendsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    class TopicsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    class BackendInfoEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    class BackendOptionsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: str
        def __init__(self, key: _Optional[str] = ..., value: _Optional[str] = ...) -> None: ...
    PROTOCOL_FIELD_NUMBER: _ClassVar[int]
    ROBOT_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    UPTIME_S_FIELD_NUMBER: _ClassVar[int]
    BACKENDS_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    MODES_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_SKILL_FIELD_NUMBER: _ClassVar[int]
    SKILLS_FIELD_NUMBER: _ClassVar[int]
    SERVICES_FIELD_NUMBER: _ClassVar[int]
    TOPICS_FIELD_NUMBER: _ClassVar[int]
    KEY_PREFIX_FIELD_NUMBER: _ClassVar[int]
    STATE_RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_DEADLINE_MS_FIELD_NUMBER: _ClassVar[int]
    SAFETY_FIELD_NUMBER: _ClassVar[int]
    FORCE_LIMIT_ACTIVE_FIELD_NUMBER: _ClassVar[int]
    CAMERA_STARTED_FIELD_NUMBER: _ClassVar[int]
    RECORDINGS_FIELD_NUMBER: _ClassVar[int]
    RECORD_DIR_FIELD_NUMBER: _ClassVar[int]
    CLIENTS_FIELD_NUMBER: _ClassVar[int]
    TRANSPORT_FIELD_NUMBER: _ClassVar[int]
    THREADS_FIELD_NUMBER: _ClassVar[int]
    BACKEND_INFO_FIELD_NUMBER: _ClassVar[int]
    BACKEND_OPTIONS_FIELD_NUMBER: _ClassVar[int]
    CONTROL_HOLDER_FIELD_NUMBER: _ClassVar[int]
    LEASE_LAPSE_MS_FIELD_NUMBER: _ClassVar[int]
    protocol: str
    robot: str
    pid: int
    uptime_s: float
    backends: _containers.ScalarMap[str, str]
    mode: str
    modes: _containers.RepeatedScalarFieldContainer[str]
    active_skill: str
    skills: _containers.RepeatedScalarFieldContainer[str]
    services: _containers.RepeatedScalarFieldContainer[str]
    topics: _containers.ScalarMap[str, str]
    key_prefix: str
    state_rate_hz: float
    default_deadline_ms: float
    safety: SafetyLimits
    force_limit_active: bool
    camera_started: bool
    recordings: _containers.RepeatedCompositeFieldContainer[RecordingStatus]
    record_dir: str
    clients: _containers.RepeatedScalarFieldContainer[str]
    transport: TransportInfo
    threads: _containers.RepeatedScalarFieldContainer[str]
    backend_info: _containers.ScalarMap[str, str]
    backend_options: _containers.ScalarMap[str, str]
    control_holder: str
    lease_lapse_ms: float
    def __init__(self, protocol: _Optional[str] = ..., robot: _Optional[str] = ..., pid: _Optional[int] = ..., uptime_s: _Optional[float] = ..., backends: _Optional[_Mapping[str, str]] = ..., mode: _Optional[str] = ..., modes: _Optional[_Iterable[str]] = ..., active_skill: _Optional[str] = ..., skills: _Optional[_Iterable[str]] = ..., services: _Optional[_Iterable[str]] = ..., topics: _Optional[_Mapping[str, str]] = ..., key_prefix: _Optional[str] = ..., state_rate_hz: _Optional[float] = ..., default_deadline_ms: _Optional[float] = ..., safety: _Optional[_Union[SafetyLimits, _Mapping]] = ..., force_limit_active: _Optional[bool] = ..., camera_started: _Optional[bool] = ..., recordings: _Optional[_Iterable[_Union[RecordingStatus, _Mapping]]] = ..., record_dir: _Optional[str] = ..., clients: _Optional[_Iterable[str]] = ..., transport: _Optional[_Union[TransportInfo, _Mapping]] = ..., threads: _Optional[_Iterable[str]] = ..., backend_info: _Optional[_Mapping[str, str]] = ..., backend_options: _Optional[_Mapping[str, str]] = ..., control_holder: _Optional[str] = ..., lease_lapse_ms: _Optional[float] = ...) -> None: ...

class SafetyLimits(_message.Message):
    __slots__ = ("joint_margin_rad", "joint_stop_margin_rad", "velocity_stop_fraction", "torque_fraction", "workspace_lower_m", "workspace_upper_m", "workspace_margin_m", "workspace_stop_m", "max_force_n", "max_linear_speed_m_per_s", "max_angular_speed_rad_per_s")
    JOINT_MARGIN_RAD_FIELD_NUMBER: _ClassVar[int]
    JOINT_STOP_MARGIN_RAD_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_STOP_FRACTION_FIELD_NUMBER: _ClassVar[int]
    TORQUE_FRACTION_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_LOWER_M_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_UPPER_M_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_MARGIN_M_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_STOP_M_FIELD_NUMBER: _ClassVar[int]
    MAX_FORCE_N_FIELD_NUMBER: _ClassVar[int]
    MAX_LINEAR_SPEED_M_PER_S_FIELD_NUMBER: _ClassVar[int]
    MAX_ANGULAR_SPEED_RAD_PER_S_FIELD_NUMBER: _ClassVar[int]
    joint_margin_rad: float
    joint_stop_margin_rad: float
    velocity_stop_fraction: float
    torque_fraction: float
    workspace_lower_m: _containers.RepeatedScalarFieldContainer[float]
    workspace_upper_m: _containers.RepeatedScalarFieldContainer[float]
    workspace_margin_m: float
    workspace_stop_m: float
    max_force_n: float
    max_linear_speed_m_per_s: float
    max_angular_speed_rad_per_s: float
    def __init__(self, joint_margin_rad: _Optional[float] = ..., joint_stop_margin_rad: _Optional[float] = ..., velocity_stop_fraction: _Optional[float] = ..., torque_fraction: _Optional[float] = ..., workspace_lower_m: _Optional[_Iterable[float]] = ..., workspace_upper_m: _Optional[_Iterable[float]] = ..., workspace_margin_m: _Optional[float] = ..., workspace_stop_m: _Optional[float] = ..., max_force_n: _Optional[float] = ..., max_linear_speed_m_per_s: _Optional[float] = ..., max_angular_speed_rad_per_s: _Optional[float] = ...) -> None: ...

class TransportInfo(_message.Message):
    __slots__ = ("config_file", "listen", "connect", "multicast_scouting")
    CONFIG_FILE_FIELD_NUMBER: _ClassVar[int]
    LISTEN_FIELD_NUMBER: _ClassVar[int]
    CONNECT_FIELD_NUMBER: _ClassVar[int]
    MULTICAST_SCOUTING_FIELD_NUMBER: _ClassVar[int]
    config_file: str
    listen: _containers.RepeatedScalarFieldContainer[str]
    connect: _containers.RepeatedScalarFieldContainer[str]
    multicast_scouting: bool
    def __init__(self, config_file: _Optional[str] = ..., listen: _Optional[_Iterable[str]] = ..., connect: _Optional[_Iterable[str]] = ..., multicast_scouting: _Optional[bool] = ...) -> None: ...

class TimeRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class TimeReply(_message.Message):
    __slots__ = ("wall_ns", "device_time_s", "clock_id")
    WALL_NS_FIELD_NUMBER: _ClassVar[int]
    DEVICE_TIME_S_FIELD_NUMBER: _ClassVar[int]
    CLOCK_ID_FIELD_NUMBER: _ClassVar[int]
    wall_ns: int
    device_time_s: float
    clock_id: str
    def __init__(self, wall_ns: _Optional[int] = ..., device_time_s: _Optional[float] = ..., clock_id: _Optional[str] = ...) -> None: ...

class StatsRequest(_message.Message):
    __slots__ = ("reset", "client")
    RESET_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    reset: bool
    client: str
    def __init__(self, reset: _Optional[bool] = ..., client: _Optional[str] = ...) -> None: ...

class Percentiles(_message.Message):
    __slots__ = ("p50", "p99", "max", "count")
    P50_FIELD_NUMBER: _ClassVar[int]
    P99_FIELD_NUMBER: _ClassVar[int]
    MAX_FIELD_NUMBER: _ClassVar[int]
    COUNT_FIELD_NUMBER: _ClassVar[int]
    p50: float
    p99: float
    max: float
    count: int
    def __init__(self, p50: _Optional[float] = ..., p99: _Optional[float] = ..., max: _Optional[float] = ..., count: _Optional[int] = ...) -> None: ...

class StatsReply(_message.Message):
    __slots__ = ("ticks", "window_s", "paced", "period_us", "jitter_us", "late_fraction", "late_ticks", "long_periods", "resyncs", "work_us", "overruns", "command_latency_us", "rss_mb", "peak_rss_mb", "recordings", "published", "events", "cycle_collections", "command_arrival_us")
    class PublishedEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    TICKS_FIELD_NUMBER: _ClassVar[int]
    WINDOW_S_FIELD_NUMBER: _ClassVar[int]
    PACED_FIELD_NUMBER: _ClassVar[int]
    PERIOD_US_FIELD_NUMBER: _ClassVar[int]
    JITTER_US_FIELD_NUMBER: _ClassVar[int]
    LATE_FRACTION_FIELD_NUMBER: _ClassVar[int]
    LATE_TICKS_FIELD_NUMBER: _ClassVar[int]
    LONG_PERIODS_FIELD_NUMBER: _ClassVar[int]
    RESYNCS_FIELD_NUMBER: _ClassVar[int]
    WORK_US_FIELD_NUMBER: _ClassVar[int]
    OVERRUNS_FIELD_NUMBER: _ClassVar[int]
    COMMAND_LATENCY_US_FIELD_NUMBER: _ClassVar[int]
    RSS_MB_FIELD_NUMBER: _ClassVar[int]
    PEAK_RSS_MB_FIELD_NUMBER: _ClassVar[int]
    RECORDINGS_FIELD_NUMBER: _ClassVar[int]
    PUBLISHED_FIELD_NUMBER: _ClassVar[int]
    EVENTS_FIELD_NUMBER: _ClassVar[int]
    CYCLE_COLLECTIONS_FIELD_NUMBER: _ClassVar[int]
    COMMAND_ARRIVAL_US_FIELD_NUMBER: _ClassVar[int]
    ticks: int
    window_s: float
    paced: bool
    period_us: Percentiles
    jitter_us: Percentiles
    late_fraction: float
    late_ticks: int
    long_periods: int
    resyncs: int
    work_us: Percentiles
    overruns: int
    command_latency_us: Percentiles
    rss_mb: float
    peak_rss_mb: float
    recordings: _containers.RepeatedCompositeFieldContainer[RecordingStatus]
    published: _containers.ScalarMap[str, int]
    events: int
    cycle_collections: _containers.RepeatedCompositeFieldContainer[Collection]
    command_arrival_us: Percentiles
    def __init__(self, ticks: _Optional[int] = ..., window_s: _Optional[float] = ..., paced: _Optional[bool] = ..., period_us: _Optional[_Union[Percentiles, _Mapping]] = ..., jitter_us: _Optional[_Union[Percentiles, _Mapping]] = ..., late_fraction: _Optional[float] = ..., late_ticks: _Optional[int] = ..., long_periods: _Optional[int] = ..., resyncs: _Optional[int] = ..., work_us: _Optional[_Union[Percentiles, _Mapping]] = ..., overruns: _Optional[int] = ..., command_latency_us: _Optional[_Union[Percentiles, _Mapping]] = ..., rss_mb: _Optional[float] = ..., peak_rss_mb: _Optional[float] = ..., recordings: _Optional[_Iterable[_Union[RecordingStatus, _Mapping]]] = ..., published: _Optional[_Mapping[str, int]] = ..., events: _Optional[int] = ..., cycle_collections: _Optional[_Iterable[_Union[Collection, _Mapping]]] = ..., command_arrival_us: _Optional[_Union[Percentiles, _Mapping]] = ...) -> None: ...

class Collection(_message.Message):
    __slots__ = ("freed", "ms")
    FREED_FIELD_NUMBER: _ClassVar[int]
    MS_FIELD_NUMBER: _ClassVar[int]
    freed: int
    ms: float
    def __init__(self, freed: _Optional[int] = ..., ms: _Optional[float] = ...) -> None: ...

class ModeRequest(_message.Message):
    __slots__ = ("mode", "client")
    MODE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    mode: str
    client: str
    def __init__(self, mode: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class ModeReply(_message.Message):
    __slots__ = ("mode",)
    MODE_FIELD_NUMBER: _ClassVar[int]
    mode: str
    def __init__(self, mode: _Optional[str] = ...) -> None: ...

class StopRequest(_message.Message):
    __slots__ = ("reason", "client")
    REASON_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    reason: str
    client: str
    def __init__(self, reason: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class StopReply(_message.Message):
    __slots__ = ("mode",)
    MODE_FIELD_NUMBER: _ClassVar[int]
    mode: str
    def __init__(self, mode: _Optional[str] = ...) -> None: ...

class SkillStartRequest(_message.Message):
    __slots__ = ("skill_json", "client")
    SKILL_JSON_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    skill_json: str
    client: str
    def __init__(self, skill_json: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class SkillStartReply(_message.Message):
    __slots__ = ("id", "type")
    ID_FIELD_NUMBER: _ClassVar[int]
    TYPE_FIELD_NUMBER: _ClassVar[int]
    id: str
    type: str
    def __init__(self, id: _Optional[str] = ..., type: _Optional[str] = ...) -> None: ...

class SkillAbortRequest(_message.Message):
    __slots__ = ("id", "client")
    ID_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    id: str
    client: str
    def __init__(self, id: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class SkillStatusRequest(_message.Message):
    __slots__ = ("id", "client")
    ID_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    id: str
    client: str
    def __init__(self, id: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class SkillRecord(_message.Message):
    __slots__ = ("id", "type", "status", "message", "result_json", "started_s", "ended_s", "summary_json")
    ID_FIELD_NUMBER: _ClassVar[int]
    TYPE_FIELD_NUMBER: _ClassVar[int]
    STATUS_FIELD_NUMBER: _ClassVar[int]
    MESSAGE_FIELD_NUMBER: _ClassVar[int]
    RESULT_JSON_FIELD_NUMBER: _ClassVar[int]
    STARTED_S_FIELD_NUMBER: _ClassVar[int]
    ENDED_S_FIELD_NUMBER: _ClassVar[int]
    SUMMARY_JSON_FIELD_NUMBER: _ClassVar[int]
    id: str
    type: str
    status: str
    message: str
    result_json: str
    started_s: float
    ended_s: float
    summary_json: str
    def __init__(self, id: _Optional[str] = ..., type: _Optional[str] = ..., status: _Optional[str] = ..., message: _Optional[str] = ..., result_json: _Optional[str] = ..., started_s: _Optional[float] = ..., ended_s: _Optional[float] = ..., summary_json: _Optional[str] = ...) -> None: ...

class GripperRequest(_message.Message):
    __slots__ = ("action", "width_m", "speed_m_per_s", "force_n", "epsilon_inner_m", "epsilon_outer_m", "timeout_s", "client")
    ACTION_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    SPEED_M_PER_S_FIELD_NUMBER: _ClassVar[int]
    FORCE_N_FIELD_NUMBER: _ClassVar[int]
    EPSILON_INNER_M_FIELD_NUMBER: _ClassVar[int]
    EPSILON_OUTER_M_FIELD_NUMBER: _ClassVar[int]
    TIMEOUT_S_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    action: str
    width_m: float
    speed_m_per_s: float
    force_n: float
    epsilon_inner_m: float
    epsilon_outer_m: float
    timeout_s: float
    client: str
    def __init__(self, action: _Optional[str] = ..., width_m: _Optional[float] = ..., speed_m_per_s: _Optional[float] = ..., force_n: _Optional[float] = ..., epsilon_inner_m: _Optional[float] = ..., epsilon_outer_m: _Optional[float] = ..., timeout_s: _Optional[float] = ..., client: _Optional[str] = ...) -> None: ...

class GripperReply(_message.Message):
    __slots__ = ("ok", "width_m", "max_width_m", "is_grasped", "is_moving")
    OK_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    MAX_WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    IS_GRASPED_FIELD_NUMBER: _ClassVar[int]
    IS_MOVING_FIELD_NUMBER: _ClassVar[int]
    ok: bool
    width_m: float
    max_width_m: float
    is_grasped: bool
    is_moving: bool
    def __init__(self, ok: _Optional[bool] = ..., width_m: _Optional[float] = ..., max_width_m: _Optional[float] = ..., is_grasped: _Optional[bool] = ..., is_moving: _Optional[bool] = ...) -> None: ...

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

class RecordStartRequest(_message.Message):
    __slots__ = ("name", "topics", "metadata", "overwrite", "client")
    class MetadataEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: MetadataRecord
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[MetadataRecord, _Mapping]] = ...) -> None: ...
    NAME_FIELD_NUMBER: _ClassVar[int]
    TOPICS_FIELD_NUMBER: _ClassVar[int]
    METADATA_FIELD_NUMBER: _ClassVar[int]
    OVERWRITE_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    name: str
    topics: _containers.RepeatedScalarFieldContainer[str]
    metadata: _containers.MessageMap[str, MetadataRecord]
    overwrite: bool
    client: str
    def __init__(self, name: _Optional[str] = ..., topics: _Optional[_Iterable[str]] = ..., metadata: _Optional[_Mapping[str, MetadataRecord]] = ..., overwrite: _Optional[bool] = ..., client: _Optional[str] = ...) -> None: ...

class RecordStartReply(_message.Message):
    __slots__ = ("name", "path", "topics")
    NAME_FIELD_NUMBER: _ClassVar[int]
    PATH_FIELD_NUMBER: _ClassVar[int]
    TOPICS_FIELD_NUMBER: _ClassVar[int]
    name: str
    path: str
    topics: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, name: _Optional[str] = ..., path: _Optional[str] = ..., topics: _Optional[_Iterable[str]] = ...) -> None: ...

class RecordStopRequest(_message.Message):
    __slots__ = ("name", "metadata", "at_time_s", "client")
    class MetadataEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: MetadataRecord
        def __init__(self, key: _Optional[str] = ..., value: _Optional[_Union[MetadataRecord, _Mapping]] = ...) -> None: ...
    NAME_FIELD_NUMBER: _ClassVar[int]
    METADATA_FIELD_NUMBER: _ClassVar[int]
    AT_TIME_S_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    name: str
    metadata: _containers.MessageMap[str, MetadataRecord]
    at_time_s: float
    client: str
    def __init__(self, name: _Optional[str] = ..., metadata: _Optional[_Mapping[str, MetadataRecord]] = ..., at_time_s: _Optional[float] = ..., client: _Optional[str] = ...) -> None: ...

class RecordingSummary(_message.Message):
    __slots__ = ("path", "counts", "messages", "dropped", "duration_s")
    class CountsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    PATH_FIELD_NUMBER: _ClassVar[int]
    COUNTS_FIELD_NUMBER: _ClassVar[int]
    MESSAGES_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    path: str
    counts: _containers.ScalarMap[str, int]
    messages: int
    dropped: int
    duration_s: float
    def __init__(self, path: _Optional[str] = ..., counts: _Optional[_Mapping[str, int]] = ..., messages: _Optional[int] = ..., dropped: _Optional[int] = ..., duration_s: _Optional[float] = ...) -> None: ...

class RecordStatusRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class RecordingStatus(_message.Message):
    __slots__ = ("path", "queued", "dropped", "counts", "running_s")
    class CountsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    PATH_FIELD_NUMBER: _ClassVar[int]
    QUEUED_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FIELD_NUMBER: _ClassVar[int]
    COUNTS_FIELD_NUMBER: _ClassVar[int]
    RUNNING_S_FIELD_NUMBER: _ClassVar[int]
    path: str
    queued: int
    dropped: int
    counts: _containers.ScalarMap[str, int]
    running_s: float
    def __init__(self, path: _Optional[str] = ..., queued: _Optional[int] = ..., dropped: _Optional[int] = ..., counts: _Optional[_Mapping[str, int]] = ..., running_s: _Optional[float] = ...) -> None: ...

class RecordingFile(_message.Message):
    __slots__ = ("name", "bytes")
    NAME_FIELD_NUMBER: _ClassVar[int]
    BYTES_FIELD_NUMBER: _ClassVar[int]
    name: str
    bytes: int
    def __init__(self, name: _Optional[str] = ..., bytes: _Optional[int] = ...) -> None: ...

class RecordStatusReply(_message.Message):
    __slots__ = ("recordings", "folder", "files", "topics")
    RECORDINGS_FIELD_NUMBER: _ClassVar[int]
    FOLDER_FIELD_NUMBER: _ClassVar[int]
    FILES_FIELD_NUMBER: _ClassVar[int]
    TOPICS_FIELD_NUMBER: _ClassVar[int]
    recordings: _containers.RepeatedCompositeFieldContainer[RecordingStatus]
    folder: str
    files: _containers.RepeatedCompositeFieldContainer[RecordingFile]
    topics: _containers.RepeatedScalarFieldContainer[str]
    def __init__(self, recordings: _Optional[_Iterable[_Union[RecordingStatus, _Mapping]]] = ..., folder: _Optional[str] = ..., files: _Optional[_Iterable[_Union[RecordingFile, _Mapping]]] = ..., topics: _Optional[_Iterable[str]] = ...) -> None: ...

class RecordFetchRequest(_message.Message):
    __slots__ = ("name", "offset", "length", "client")
    NAME_FIELD_NUMBER: _ClassVar[int]
    OFFSET_FIELD_NUMBER: _ClassVar[int]
    LENGTH_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    name: str
    offset: int
    length: int
    client: str
    def __init__(self, name: _Optional[str] = ..., offset: _Optional[int] = ..., length: _Optional[int] = ..., client: _Optional[str] = ...) -> None: ...

class RecordFetchReply(_message.Message):
    __slots__ = ("name", "offset", "size", "data")
    NAME_FIELD_NUMBER: _ClassVar[int]
    OFFSET_FIELD_NUMBER: _ClassVar[int]
    SIZE_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    name: str
    offset: int
    size: int
    data: bytes
    def __init__(self, name: _Optional[str] = ..., offset: _Optional[int] = ..., size: _Optional[int] = ..., data: _Optional[bytes] = ...) -> None: ...

class FtBiasRequest(_message.Message):
    __slots__ = ("samples", "client")
    SAMPLES_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    samples: int
    client: str
    def __init__(self, samples: _Optional[int] = ..., client: _Optional[str] = ...) -> None: ...

class FtBiasReply(_message.Message):
    __slots__ = ("samples", "force", "torque")
    SAMPLES_FIELD_NUMBER: _ClassVar[int]
    FORCE_FIELD_NUMBER: _ClassVar[int]
    TORQUE_FIELD_NUMBER: _ClassVar[int]
    samples: int
    force: Vector3
    torque: Vector3
    def __init__(self, samples: _Optional[int] = ..., force: _Optional[_Union[Vector3, _Mapping]] = ..., torque: _Optional[_Union[Vector3, _Mapping]] = ...) -> None: ...

class WorldResetRequest(_message.Message):
    __slots__ = ("reason", "client")
    REASON_FIELD_NUMBER: _ClassVar[int]
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    reason: str
    client: str
    def __init__(self, reason: _Optional[str] = ..., client: _Optional[str] = ...) -> None: ...

class WorldResetReply(_message.Message):
    __slots__ = ("state_seq", "how")
    STATE_SEQ_FIELD_NUMBER: _ClassVar[int]
    HOW_FIELD_NUMBER: _ClassVar[int]
    state_seq: int
    how: str
    def __init__(self, state_seq: _Optional[int] = ..., how: _Optional[str] = ...) -> None: ...

class OperatorDoneRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class OperatorDoneReply(_message.Message):
    __slots__ = ("was_asked",)
    WAS_ASKED_FIELD_NUMBER: _ClassVar[int]
    was_asked: bool
    def __init__(self, was_asked: _Optional[bool] = ...) -> None: ...

class ControlAcquireRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class ControlAcquireReply(_message.Message):
    __slots__ = ("holder", "lapse_ms", "renewed")
    HOLDER_FIELD_NUMBER: _ClassVar[int]
    LAPSE_MS_FIELD_NUMBER: _ClassVar[int]
    RENEWED_FIELD_NUMBER: _ClassVar[int]
    holder: str
    lapse_ms: float
    renewed: bool
    def __init__(self, holder: _Optional[str] = ..., lapse_ms: _Optional[float] = ..., renewed: _Optional[bool] = ...) -> None: ...

class ControlReleaseRequest(_message.Message):
    __slots__ = ("client",)
    CLIENT_FIELD_NUMBER: _ClassVar[int]
    client: str
    def __init__(self, client: _Optional[str] = ...) -> None: ...

class ControlReleaseReply(_message.Message):
    __slots__ = ("released", "holder")
    RELEASED_FIELD_NUMBER: _ClassVar[int]
    HOLDER_FIELD_NUMBER: _ClassVar[int]
    released: bool
    holder: str
    def __init__(self, released: _Optional[bool] = ..., holder: _Optional[str] = ...) -> None: ...
