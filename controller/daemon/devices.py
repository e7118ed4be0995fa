"""Opening the daemon's devices by backend name, through ``drivers.registry`` only.

``--backend NAME`` opens every device kind that backend provides (``sim`` and ``mock`` provide
all four; ``franka`` the arm and the hand), with the constructor arguments its plug-in makes
of the backend's options (``controller.daemon.plugins``). ``--config robot.toml``
(``drivers.config``) names a backend and its parameters per device. Only the arm is required;
without an F/T sensor the contact-force limit cannot act, and the daemon says so in
``srv/info``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controller.daemon.plugins import DaemonPlugin
from drivers.arm import Arm
from drivers.camera import RgbdCamera
from drivers.config import ConfigError, DeviceConfig, parse_hardware_config
from drivers.device import Device
from drivers.force_torque import ForceTorqueSensor
from drivers.gripper import Gripper
from drivers.registry import backends, create
from drivers.spec_error import read_toml

KINDS = ("arm", "gripper", "force_torque", "camera")
#: The sections of a daemon file that are the daemon's own, not devices
#: (``controller.daemon.config_file``).
DAEMON_SECTIONS = ("backend", "safety", "loop", "control", "recording", "transport")


def hardware_tables(path: Path) -> dict[str, Any]:
    """The robot.toml part of a daemon file: everything but the daemon's sections."""
    data = read_toml(path, ConfigError)
    return {k: v for k, v in data.items() if k not in DAEMON_SECTIONS}


@dataclass(frozen=True)
class DeviceChoice:
    """Where the devices come from: every device from one backend by name (``sim``,
    ``mock``), or a ``robot.toml`` (drivers.config) naming a backend per device.

    Attributes:
        backend: Registry name used for every device kind (ignored with ``hardware_config``).
        options: The backend's own options, which its plug-in checks and hands to the
            devices (``controller.daemon.plugins``; the sim's: scene, pace, seed, camera_hz).
        hardware_config: Path of a robot.toml.
        camera: Open the camera.
    """

    backend: str = "mock"  # `tether controller` picks its own default
    options: Mapping[str, str | int | float | bool | None] = field(default_factory=dict)
    hardware_config: Path | None = None
    camera: bool = True

    def arm_backend(self) -> str:
        """The arm's backend, which names the daemon's plug-in: ``backend``, or the arm
        table's of ``hardware_config`` (read and checked, nothing opened). Raises ConfigError
        or ValueError, as opening the devices would."""
        if self.hardware_config is None:
            return self.backend
        path = self.hardware_config
        try:
            config = parse_hardware_config(hardware_tables(path), str(path))
        except ConfigError as exc:
            raise ConfigError(exc.field, exc.reason, path) from None
        arm = config.devices.get("arm")
        if arm is None:
            raise ValueError(f"--config: {path} configures no [arm]")
        return arm.backend


@dataclass
class Devices:
    """The opened devices. The camera is constructed but connected by its publisher thread."""

    arm: Arm
    gripper: Gripper | None = None
    force_torque: ForceTorqueSensor | None = None
    camera: RgbdCamera | None = None
    backends: dict[str, str] = field(default_factory=dict)
    robot: str | None = None  # from robot.toml, if one was given
    #: What the camera was built from, to build it again in a process of its own.
    camera_config: DeviceConfig | None = None

    def close(self) -> None:
        for device in (self.camera, self.force_torque, self.gripper, self.arm):
            if device is not None and device.is_connected:
                try:
                    device.close()
                except Exception:  # closing the rest matters more than one failure
                    continue


def _construct(
    choice: DeviceChoice, robot: str, plugin: DaemonPlugin
) -> tuple[dict[str, Device], dict[str, DeviceConfig], str | None]:
    if choice.hardware_config is not None:
        return _from_hardware_config(choice.hardware_config, choice.camera)
    options = plugin.check_options(choice.options)
    made: dict[str, Device] = {}
    configs: dict[str, DeviceConfig] = {}
    for kind in KINDS:
        if kind == "camera" and not choice.camera:
            continue
        if choice.backend not in backends(kind):
            if kind == "arm":
                raise ValueError(
                    f"--backend: no arm backend {choice.backend!r}; "
                    f"available: {', '.join(sorted(backends('arm')))}"
                )
            continue
        params = plugin.device_options(kind, options, robot)
        made[kind] = create(kind, choice.backend, **params)
        configs[kind] = DeviceConfig(kind, choice.backend, params)
    return made, configs, None


def _from_hardware_config(
    path: Path, camera: bool
) -> tuple[dict[str, Device], dict[str, DeviceConfig], str | None]:
    """The devices of a daemon file's device tables (a robot.toml, ``drivers.config``)."""
    try:
        config = parse_hardware_config(hardware_tables(path), str(path))
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.reason, path) from None
    made = {}
    for kind in KINDS:
        if kind in config.devices and (kind != "camera" or camera):
            made[kind] = config.create(kind)
    if "arm" not in made:
        raise ValueError(f"--config: {path} configures no [arm]")
    return made, dict(config.devices), str(config.robot)


def open_devices(choice: DeviceChoice, robot: str, plugin: DaemonPlugin | None = None) -> Devices:
    """Construct and connect the devices (the camera is left for its thread). Raises
    ValueError for a bad choice and DriverError if a device fails to connect."""
    made, configs, configured_robot = _construct(choice, robot, plugin or DaemonPlugin())
    opened: list[Device] = []
    try:
        for kind in ("arm", "gripper", "force_torque"):
            if kind in made:
                made[kind].connect()
                opened.append(made[kind])
    except Exception:
        for device in reversed(opened):
            device.close()
        raise
    arm = made["arm"]
    assert isinstance(arm, Arm)
    return Devices(
        arm=arm,
        gripper=made.get("gripper"),  # type: ignore[arg-type]
        force_torque=made.get("force_torque"),  # type: ignore[arg-type]
        camera=made.get("camera"),  # type: ignore[arg-type]
        backends={kind: device.backend for kind, device in made.items()},
        robot=configured_robot,
        camera_config=configs.get("camera"),
    )
