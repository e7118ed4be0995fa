"""The daemon's config file: one TOML for the devices, the safety limits, the rates, the
recordings folder and the transport. ``tether controller --config FILE``; a flag given on
the command line wins over the file, and the file over the defaults.

Its device tables (``robot``, ``[arm]``, ``[gripper]``, ``[force_torque]``, ``[camera]``) are a
robot.toml (``drivers.config``, docs/real_robot.md); a file without them names one backend for
every device in ``[backend]``. The other sections::

    [backend]                  # without device tables: one backend for every device
    name = "sim"
    camera = true
    [backend.options]          # the backend's own (its plug-in checks them)
    scene = "latch_lock_1"

    [safety]                   # controller.daemon.safety.SafetyConfig, by field name
    max_force_n = 40.0
    workspace_lower_m = [0.1, -0.6, 0.0]
    workspace_upper_m = [0.9, 0.6, 0.9]

    [loop]
    state_decimation = 1       # publish state every n-th tick
    wrench_decimation = 1
    gripper_rate_hz = 50.0
    default_deadline_ms = 100.0
    realtime_priority = 0      # SCHED_FIFO priority (0: none; unset: 49 for a split loop
                               # of real devices)
    switch_interval_us = 200.0
    processes = "split"        # the loop in a process of its own; "one": beside the I/O

    [control]
    lease_lapse_ms = 500.0     # the command lease lapses this long after its holder's last
                               # command (docs/protocol.md, "The command lease")

    [recording]
    dir = "/data/recordings"

    [transport]                # controller.transport.TransportConfig
    zenoh_config = "zenoh.json5"
    listen = ["tcp/0.0.0.0:7447"]
    connect = []
    multicast_scouting = false

Every value is checked as it is read; a bad one raises ConfigError naming the section, the
field and the file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field

from controller.daemon.config import DaemonConfig, DeviceChoice
from controller.daemon.devices import DAEMON_SECTIONS, hardware_tables
from controller.daemon.plugins import load_plugin
from controller.daemon.safety import SafetyConfig, WorkspaceBox
from controller.protocol.keys import Keys
from controller.security.access import acl_config, load_access
from controller.security.certs import default_lab, identity
from controller.transport import TlsSettings, TransportConfig
from drivers.config import DEVICE_KINDS, ConfigError
from drivers.schema import Finite, Flag, Integer, Model, Text, limits, validate
from drivers.spec_error import read_toml

#: The sections that belong to the daemon, not to the devices.
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class BackendSection(Model):
    key_noun: ClassVar[str] = "key"
    name: Text = Field(description="the backend of every device, by its registry name")
    camera: Flag = True
    options: dict[str, str | int | float | bool] = Field(default_factory=dict)


class SafetySection(Model):
    """Overrides of ``SafetyConfig``; what is left out keeps its default."""

    key_noun: ClassVar[str] = "key"
    max_force_n: Annotated[Finite, limits(0.0, 200.0, "N")] | None = None
    force_filter_s: Annotated[Finite, limits(0.001, 1.0, "s")] | None = None
    max_linear_speed_m_per_s: Annotated[Finite, limits(0.0, 2.0, "m/s")] | None = None
    max_angular_speed_rad_per_s: Annotated[Finite, limits(0.0, 5.0, "rad/s")] | None = None
    workspace_lower_m: Vector3 | None = None
    workspace_upper_m: Vector3 | None = None
    workspace_margin_m: Annotated[Finite, limits(0.0, 0.5, "m")] | None = None
    joint_margin_rad: Annotated[Finite, limits(0.0, 1.0, "rad")] | None = None
    joint_stop_margin_rad: Annotated[Finite, limits(0.0, 1.0, "rad")] | None = None
    torque_fraction: Annotated[Finite, limits(0.05, 1.0)] | None = None


class LoopSection(Model):
    key_noun: ClassVar[str] = "key"
    state_decimation: Annotated[Integer, Field(ge=1, le=1000)] | None = None
    wrench_decimation: Annotated[Integer, Field(ge=1, le=1000)] | None = None
    gripper_rate_hz: Annotated[Finite, limits(0.1, 1000.0, "Hz")] | None = None
    default_deadline_ms: Annotated[Finite, limits(1.0, 1000.0, "ms")] | None = None
    realtime_priority: Annotated[Integer, Field(ge=0, le=99)] | None = None
    switch_interval_us: Annotated[Finite, limits(1.0, 100_000.0, "µs")] | None = None
    processes: Literal["one", "split"] | None = None


class ControlSection(Model):
    key_noun: ClassVar[str] = "key"
    lease_lapse_ms: Annotated[Finite, limits(50.0, 60_000.0, "ms")] | None = None


class RecordingSection(Model):
    key_noun: ClassVar[str] = "key"
    dir: Text | None = None


class TransportSection(Model):
    key_noun: ClassVar[str] = "key"
    zenoh_config: Text | None = None
    listen: list[Text] = Field(default_factory=list)
    connect: list[Text] = Field(default_factory=list)
    multicast_scouting: Flag | None = None
    tls: Text | None = Field(default=None, description="the daemon's identity in the lab (mTLS)")
    lab: Text | None = Field(default=None, description="the lab's folder of certificates")


class DaemonSections(Model):
    key_noun: ClassVar[str] = "section"
    backend: BackendSection | None = None
    safety: SafetySection = Field(default_factory=SafetySection)
    loop: LoopSection = Field(default_factory=LoopSection)
    control: ControlSection = Field(default_factory=ControlSection)
    recording: RecordingSection = Field(default_factory=RecordingSection)
    transport: TransportSection = Field(default_factory=TransportSection)


class DaemonFile:
    """A daemon config file, read and checked.

    Attributes:
        path: The file.
        sections: Its daemon sections.
        has_devices: Whether it has device tables (then it is a robot.toml as well).
    """

    def __init__(self, path: Path, sections: DaemonSections, has_devices: bool) -> None:
        self.path = path
        self.sections = sections
        self.has_devices = has_devices

    def relative(self, text: str) -> Path:
        """A path the file names, relative to the file's folder."""
        path = Path(text).expanduser()
        return path if path.is_absolute() else self.path.parent / path


def load_daemon_file(path: str | Path) -> DaemonFile:
    """Read and check the daemon sections of ``path`` (the device tables are checked when
    the devices are opened, by ``drivers.config``). Raises ConfigError naming the field."""
    path = Path(path)
    data = read_toml(path, ConfigError)
    daemon = {k: data[k] for k in DAEMON_SECTIONS if k in data}
    sections = validate(DaemonSections, daemon, ConfigError, source=path)
    has_devices = any(kind in data for kind in DEVICE_KINDS)
    if has_devices == (sections.backend is not None):
        raise ConfigError(
            "backend",
            "name the devices either in device tables ([arm], ...) or in [backend], not both"
            if has_devices
            else "no devices: add device tables ([arm], ...) or a [backend] section",
            path,
        )
    return DaemonFile(path, sections, has_devices)


@dataclass(frozen=True)
class Overrides:
    """What the command line says; None (or empty) leaves the file's value, then the default.

    Attributes are those of the file's sections; ``workspace`` is six numbers
    ``"xmin,xmax,ymin,ymax,zmin,zmax"`` [m], and ``options`` add to (and win over) the file's
    backend options.
    """

    robot: str | None = None
    backend: str | None = None
    options: Mapping[str, str | int | float | bool] = field(default_factory=dict)
    camera: bool | None = None
    max_force_n: float | None = None
    workspace: str | None = None
    state_decimation: int | None = None
    wrench_decimation: int | None = None
    default_deadline_ms: float | None = None
    realtime_priority: int | None = None
    switch_interval_us: float | None = None
    processes: str | None = None
    record_dir: Path | None = None
    zenoh_config: Path | None = None
    listen: Sequence[str] = ()
    connect: Sequence[str] = ()
    multicast_scouting: bool | None = None
    tls: str | None = None
    lab: Path | None = None


def _first(*values: Any) -> Any:
    """The first value that is not None."""
    return next((v for v in values if v is not None), None)


def build_daemon_config(
    file: DaemonFile | None, cli: Overrides, default_backend: str
) -> DaemonConfig:
    """The daemon's settings: the command line over the file over the defaults (the backend
    ``default_backend`` where neither names one)."""
    sections = file.sections if file is not None else DaemonSections()
    backend = sections.backend
    devices_file = file.path if file is not None and file.has_devices and not cli.backend else None
    devices = DeviceChoice(
        backend=_first(cli.backend, backend.name if backend else None, default_backend),
        options={**(backend.options if backend else {}), **cli.options},
        hardware_config=devices_file,
        camera=_first(cli.camera, backend.camera if backend else None, True),
    )
    loop = sections.loop
    transport = sections.transport
    recording_dir = _first(
        cli.record_dir,
        file.relative(sections.recording.dir) if file and sections.recording.dir else None,
    )
    zenoh_config = _first(
        cli.zenoh_config,
        file.relative(transport.zenoh_config) if file and transport.zenoh_config else None,
    )
    deadline_ms = _first(cli.default_deadline_ms, loop.default_deadline_ms)
    switch_us = _first(cli.switch_interval_us, loop.switch_interval_us)
    lapse_ms = sections.control.lease_lapse_ms
    settings: dict[str, Any] = {
        "state_decimation": _first(cli.state_decimation, loop.state_decimation),
        "wrench_decimation": _first(cli.wrench_decimation, loop.wrench_decimation),
        "gripper_rate_hz": loop.gripper_rate_hz,
        "default_deadline_s": None if deadline_ms is None else deadline_ms * 1e-3,
        "realtime_priority": _first(cli.realtime_priority, loop.realtime_priority),
        "switch_interval_s": None if switch_us is None else switch_us * 1e-6,
        "processes": _first(cli.processes, loop.processes),
        "lease_lapse_s": None if lapse_ms is None else lapse_ms * 1e-3,
        "record_dir": None if recording_dir is None else Path(recording_dir).resolve(),
    }
    robot = _first(cli.robot, _configured_robot(file), "panda")
    tls_name = _first(cli.tls, transport.tls)
    lab = _first(cli.lab, file.relative(transport.lab) if file and transport.lab else None)
    tls = (
        None
        if tls_name is None
        else daemon_tls(Path(lab or default_lab()), tls_name, robot, devices.backend)
    )
    return DaemonConfig(
        robot=robot,
        devices=devices,
        transport=replace(
            TransportConfig.from_args(
                zenoh_config,
                list(cli.listen) or transport.listen,
                list(cli.connect) or transport.connect,
                _first(cli.multicast_scouting, transport.multicast_scouting),
            ),
            tls=tls,
        ),
        safety=_safety(sections.safety, cli),
        **{k: v for k, v in settings.items() if v is not None},
    )


def daemon_tls(lab: Path, name: str, robot: str, backend: str) -> TlsSettings:
    """The daemon's mutual TLS as ``name`` of ``lab``, with the lab's access list as zenoh's
    access-control rules (deny by default)."""
    found = identity(lab, name)
    read_only = load_plugin(backend).read_only_services
    rules = acl_config(Keys(robot).prefix, load_access(lab), read_only)
    return TlsSettings(found.ca, found.certificate, found.key, rules)


def _xyz(values: Any) -> tuple[float, float, float]:
    """A corner of the workspace box [m] as the box takes it (the section checked its size)."""
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def _safety(section: SafetySection, cli: Overrides) -> SafetyConfig:
    values = {k: v for k, v in section.model_dump().items() if v is not None}
    lower, upper = values.pop("workspace_lower_m", None), values.pop("workspace_upper_m", None)
    defaults = SafetyConfig()
    workspace = defaults.workspace
    if lower is not None or upper is not None:
        workspace = WorkspaceBox(_xyz(lower or workspace.lower_m), _xyz(upper or workspace.upper_m))
    if cli.workspace is not None:
        workspace = WorkspaceBox.parse(cli.workspace)
    if cli.max_force_n is not None:
        values["max_force_n"] = cli.max_force_n
    return replace(defaults, workspace=workspace, **values)


def _configured_robot(file: DaemonFile | None) -> str | None:
    """The ``robot`` a file's device tables name."""
    if file is None or not file.has_devices:
        return None
    tables = hardware_tables(file.path)
    robot = tables.get("robot")
    return None if robot is None else str(robot)
