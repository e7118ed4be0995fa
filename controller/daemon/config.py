"""The daemon's settings: which robot, which devices, rates, safety and transport."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from controller.daemon.commands import DEFAULT_DEADLINE_S, MAX_DEADLINE_S
from controller.daemon.devices import DeviceChoice
from controller.daemon.lease import DEFAULT_LAPSE_S, MAX_LAPSE_S, MIN_LAPSE_S
from controller.daemon.recording_files import default_record_dir
from controller.daemon.safety import SafetyConfig
from controller.protocol.keys import Keys
from controller.transport import TransportConfig

__all__ = ["DaemonConfig", "DeviceChoice"]

#: How the daemon's work is laid out in processes (``DaemonConfig.processes``).
PROCESSES = ("one", "split")


@dataclass(frozen=True)
class DaemonConfig:
    """Attributes:
    robot: The ``<robot>`` of every key, ``tether/<robot>/...``.
    devices: Where the devices come from.
    transport: How to join zenoh.
    safety: Limits and gains of the safety layer.
    state_decimation: Publish ``state`` every n-th tick (1 = 1 kHz).
    wrench_decimation: Publish every n-th F/T sample.
    gripper_rate_hz: ``gripper`` publication rate [Hz].
    default_deadline_s: Twist deadline when a command leaves it 0 [s].
    lease_lapse_s: How long the command lease lasts after its holder's last command [s]
        (docs/protocol.md, "The command lease").
    record_dir: The recordings folder: requests name files in it, and nothing else.
    realtime_priority: SCHED_FIFO priority for the loop thread (0: leave the scheduler alone;
        None: the layout's default, none in one process and ``loop_process.FIFO_PRIORITY``
        for the loop process of real devices that pace it).
    switch_interval_s: The interpreter's thread switch interval while the loop runs [s]:
        how long another thread may keep the interpreter lock when the loop wants it.
    processes: ``split`` (the default): the loop in a process of its own, without zenoh,
        protobuf or MCAP (``controller.daemon.split``); ``one``: the loop on the daemon's
        main thread, beside them.
    """

    robot: str = "panda"
    devices: DeviceChoice = field(default_factory=DeviceChoice)
    transport: TransportConfig = field(default_factory=TransportConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    state_decimation: int = 1
    wrench_decimation: int = 1
    gripper_rate_hz: float = 50.0
    default_deadline_s: float = DEFAULT_DEADLINE_S
    lease_lapse_s: float = DEFAULT_LAPSE_S
    record_dir: Path = field(default_factory=default_record_dir)
    realtime_priority: int | None = None
    switch_interval_s: float = 0.0002
    processes: str = "split"

    def __post_init__(self) -> None:
        Keys(self.robot)  # validates the name
        if not 1 <= self.state_decimation <= 1000:
            raise ValueError(f"state_decimation: {self.state_decimation} outside [1, 1000]")
        if not 1 <= self.wrench_decimation <= 1000:
            raise ValueError(f"wrench_decimation: {self.wrench_decimation} outside [1, 1000]")
        if not 0.0 < self.gripper_rate_hz <= 1000.0:
            raise ValueError(f"gripper_rate_hz: {self.gripper_rate_hz} outside (0, 1000]")
        if not 0.001 <= self.default_deadline_s <= MAX_DEADLINE_S:
            raise ValueError(
                f"default_deadline_s: {self.default_deadline_s} outside [0.001, {MAX_DEADLINE_S}]"
            )
        if not MIN_LAPSE_S <= self.lease_lapse_s <= MAX_LAPSE_S:
            raise ValueError(
                f"lease_lapse_s: {self.lease_lapse_s} outside [{MIN_LAPSE_S}, {MAX_LAPSE_S}]"
            )
        if self.realtime_priority is not None and not 0 <= self.realtime_priority <= 99:
            raise ValueError(f"realtime_priority: {self.realtime_priority} outside [0, 99]")
        if self.processes not in PROCESSES:
            raise ValueError(f"processes: {self.processes!r} is not one of {PROCESSES}")
        if not 1e-6 <= self.switch_interval_s <= 0.1:
            raise ValueError(f"switch_interval_s: {self.switch_interval_s} outside [1e-6, 0.1]")

    @property
    def keys(self) -> Keys:
        return Keys(self.robot)
