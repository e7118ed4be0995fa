"""The hardware configuration file (``robot.toml``): which backend drives each device, and how.

One table per device kind (``arm``, ``gripper``, ``force_torque``, ``camera``), each naming its
``backend`` (a registry name) and that backend's constructor parameters::

    robot = "panda"                      # the <robot> in zenoh keys tether/<robot>/...

    [arm]
    backend = "franka"
    robot_ip = "172.16.0.2"

    [force_torque]
    backend = "netft"
    sensor_ip = "192.168.1.1"
    counts_per_force = 1000000

    [force_torque.flange_to_sensor]      # a transform: translation [m] + roll-pitch-yaw [rad]
    translation_m = [0.0, 0.0, 0.0]
    rpy_rad = [0.0, 0.0, 0.0]

Loading checks everything before anything is opened: unknown keys, unknown backends, unknown
parameters, and each value (by constructing the device, whose constructor validates its
parameters against their annotations with ``drivers.schema.validated``, without touching
hardware). Errors name the bad field as ``section.key``, and the file.

The value types at the bottom (``Host``, ``Port``, ``Transform``) are the ones backends
annotate their parameters with.
"""

from __future__ import annotations

import inspect
import ipaddress
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import AfterValidator, ConfigDict, Field, PlainValidator, Strict

from drivers import schema
from drivers.device import Device
from drivers.errors import DriverError
from drivers.schema import Finite, Model, float_array
from drivers.spatial import matrix_from_rpy
from drivers.spec_error import SpecError, read_toml

#: Device kinds a configuration may hold, in the order the daemon opens them.
DEVICE_KINDS = ("arm", "gripper", "force_torque", "camera")


class ConfigError(SpecError, DriverError):
    """A configuration value is wrong. ``field`` names it, e.g. ``"force_torque.port"``;
    ``source`` is the robot.toml it came from, if any."""

    object_word = "a table"


def _robot_name(value: str) -> str:
    if not re.fullmatch(r"[A-Za-z0-9_\-]+", value):
        raise ValueError(f"expected a name of letters, digits, '_' or '-', got {value!r}")
    return value


class DeviceTable(Model):
    """One device's table: its ``backend`` and that backend's parameters (checked by it)."""

    model_config = ConfigDict(extra="allow", frozen=True)

    backend: Annotated[str, Strict()] = Field(
        description='the backend\'s name, e.g. backend = "sim"'
    )


class HardwareFile(Model):
    """A robot.toml."""

    key_noun: ClassVar[str] = "section"

    robot: Annotated[str, Strict(), AfterValidator(_robot_name)] = Field(
        "panda", description="the <robot> in zenoh keys tether/<robot>/..."
    )
    arm: DeviceTable | None = None
    gripper: DeviceTable | None = None
    force_torque: DeviceTable | None = None
    camera: DeviceTable | None = None


@dataclass(frozen=True)
class DeviceConfig:
    """One device: its kind, backend name and constructor parameters (already parsed)."""

    kind: str
    backend: str
    params: Mapping[str, Any] = field(default_factory=dict)

    def create(self) -> Device:
        """Construct (not connect) the device. Raises ConfigError naming a bad parameter."""
        from drivers.registry import create  # noqa: PLC0415 - the registry imports every interface

        try:
            return create(self.kind, self.backend, **dict(self.params))
        except ConfigError as exc:
            raise exc.within(self.kind) from None
        except DriverError as exc:
            name = getattr(exc, "field", None)
            reason = getattr(exc, "reason", str(exc))
            raise ConfigError(f"{self.kind}.{name}" if name else self.kind, reason) from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(self.kind, str(exc)) from None


@dataclass(frozen=True)
class HardwareConfig:
    """A parsed ``robot.toml``."""

    robot: str
    devices: Mapping[str, DeviceConfig]
    source: str = "<memory>"

    def device(self, kind: str) -> DeviceConfig:
        if kind not in self.devices:
            raise ConfigError(
                kind, f"not configured in {self.source}; configured: {sorted(self.devices)}"
            )
        return self.devices[kind]

    def create(self, kind: str) -> Device:
        """Construct (not connect) the device of ``kind``."""
        return self.device(kind).create()


def load_hardware_config(path: str | Path, validate: bool = True) -> HardwareConfig:
    """Read and check a ``robot.toml``. Raises ConfigError naming the first bad field and
    the file."""
    path = Path(path)
    data = read_toml(path, ConfigError)
    try:
        return parse_hardware_config(data, str(path), validate)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.reason, path) from None


def parse_hardware_config(
    data: Mapping[str, Any], source: str = "<memory>", validate: bool = True
) -> HardwareConfig:
    """Check a configuration already read from TOML (a nested mapping)."""
    doc = schema.validate(HardwareFile, data, ConfigError)
    devices = {
        kind: _device_config(kind, table)
        for kind in DEVICE_KINDS
        if (table := getattr(doc, kind)) is not None
    }
    config = HardwareConfig(doc.robot, devices, source)
    if validate:
        for device in devices.values():
            device.create()
    return config


def _device_config(kind: str, table: DeviceTable) -> DeviceConfig:
    from drivers.registry import backend_class, backends  # noqa: PLC0415

    backend = table.backend
    available = backends(kind)
    if backend not in available:
        raise ConfigError(
            f"{kind}.backend",
            f"unknown backend {backend!r}; available: {', '.join(sorted(available))}",
        )
    try:
        cls = backend_class(kind, backend)
    except DriverError as exc:
        raise ConfigError(f"{kind}.backend", str(exc)) from None
    params = dict(table.model_extra or {})
    accepted = _parameters(cls)
    unknown = sorted(set(params) - accepted) if accepted is not None else []
    if unknown:
        valid = ", ".join(sorted(accepted or ()))
        raise ConfigError(
            f"{kind}.{unknown[0]}",
            f"unknown parameter of {kind} backend {backend!r}; valid: {valid}",
        )
    return DeviceConfig(kind, backend, params)


def _parameters(cls: type) -> set[str] | None:
    """Keyword parameters of a backend's constructor (None if it takes ``**kwargs``)."""
    sig = inspect.signature(cls)
    names = set()
    for name, p in sig.parameters.items():
        if p.kind is inspect.Parameter.VAR_KEYWORD:
            return None
        if p.kind in (
            inspect.Parameter.POSITIONAL_OR_KEYWORD,
            inspect.Parameter.KEYWORD_ONLY,
        ):
            names.add(name)
    return names


# -- value types of backend parameters -----------------------------------------------------------

_HOSTNAME = re.compile(
    r"^(?=.{1,253}$)([A-Za-z0-9]([A-Za-z0-9\-]{0,61}[A-Za-z0-9])?)(\.[A-Za-z0-9]([A-Za-z0-9\-]{0,61}[A-Za-z0-9])?)*$"
)


def _host(value: str) -> str:
    try:
        ipaddress.ip_address(value)
    except ValueError:
        if not _HOSTNAME.match(value):
            raise ValueError(f"{value!r} is neither an IP address nor a host name") from None
    return value


#: An IPv4/IPv6 address or a host name.
Host = Annotated[
    str, Strict(), Field(description="an IP address or host name"), AfterValidator(_host)
]
#: A TCP/UDP port.
Port = Annotated[int, Strict(), Field(ge=1, le=65535)]


def transform_from(translation_m: ArrayLike, rpy_rad: ArrayLike) -> NDArray[np.float64]:
    """A 4×4 transform from a translation [m] and roll-pitch-yaw [rad] (R = Rz(y)·Ry(p)·Rx(r))."""
    out = np.eye(4)
    out[:3, :3] = matrix_from_rpy(rpy_rad)
    out[:3, 3] = np.asarray(translation_m, dtype=np.float64)
    return out


_Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]


class TransformTable(Model):
    """A transform table: ``translation_m`` [m] and ``rpy_rad`` [rad] (each zero if left
    out), or ``matrix`` (4×4) alone."""

    key_noun: ClassVar[str] = "key"

    translation_m: _Vector3 | None = None
    rpy_rad: _Vector3 | None = None
    matrix: Any = None

    def transform(self) -> NDArray[np.float64]:
        if self.matrix is not None:
            if self.translation_m is not None or self.rpy_rad is not None:
                raise ConfigError("matrix", "give matrix alone, or translation_m and rpy_rad")
            try:
                return _rigid(float_array(self.matrix, (4, 4), ConfigError))
            except ConfigError as exc:
                raise exc.within("matrix") from None
        return transform_from(self.translation_m or [0.0] * 3, self.rpy_rad or [0.0] * 3)


def _rigid(mat: NDArray[np.float64]) -> NDArray[np.float64]:
    rot = mat[:3, :3]
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or not math.isclose(
        float(np.linalg.det(rot)), 1.0, abs_tol=1e-6
    ):
        raise ConfigError("", "rotation part is not a rotation (R·Rᵀ ≠ I or det ≠ 1)")
    if not np.allclose(mat[3], [0.0, 0.0, 0.0, 1.0]):
        raise ConfigError("", "last row must be [0, 0, 0, 1]")
    return mat


def check_transform(name: str, value: object) -> NDArray[np.float64]:
    """A rigid 4×4 transform, given as a 4×4 array, a table ``{matrix = [[...], ...]}``, or a
    table ``{translation_m = [x, y, z], rpy_rad = [roll, pitch, yaw]}``. Raises ConfigError
    naming ``name`` (or the key inside it)."""
    try:
        if isinstance(value, Mapping):
            return schema.validate(TransformTable, value, ConfigError).transform()
        return _rigid(float_array(value, (4, 4), ConfigError))
    except ConfigError as exc:
        raise exc.within(name) from None


#: A rigid transform parameter (see ``check_transform``); the function gets a (4, 4) array.
Transform = Annotated[
    ArrayLike | Mapping[str, Any], PlainValidator(lambda value: check_transform("", value))
]
