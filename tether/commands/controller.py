"""``tether controller``: the controller daemon, one per robot (controller/daemon)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from controller.daemon.config import DaemonConfig

#: Printed on stdout once the daemon serves (launchers wait for it).
READY_LINE = "tether controller: ready"


def add_transport_arguments(parser: argparse.ArgumentParser) -> None:
    """The zenoh flags every networked command shares."""
    group = parser.add_argument_group("zenoh")
    group.add_argument("--zenoh-config", type=Path, metavar="FILE", help="zenoh JSON5 config file")
    group.add_argument(
        "--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on (repeatable)"
    )
    group.add_argument(
        "--connect", action="append", metavar="ENDPOINT", help="endpoint to connect to (repeatable)"
    )
    group.add_argument(
        "--multicast-scouting",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="discover peers by UDP multicast (default: as --zenoh-config says, else off)",
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("controller", help="run the controller daemon (1 kHz loop over zenoh)")
    parser.add_argument("--backend", default="sim", help="device backend by name (default: sim)")
    parser.add_argument(
        "--config",
        type=Path,
        metavar="ROBOT_TOML",
        help="hardware config naming a backend per device",
    )
    parser.add_argument("--scene", default="empty", help="sim scene name or spec file")
    parser.add_argument("--pace", choices=["realtime", "fast"], default="realtime")
    parser.add_argument("--seed", type=int, default=0, help="sim seed")
    parser.add_argument("--robot", default=None, help="robot name in keys tether/<robot>/ (panda)")
    parser.add_argument("--no-camera", action="store_true", help="do not open the camera")
    parser.add_argument("--camera-hz", type=float, default=15.0, help="sim camera rate [Hz]")
    parser.add_argument(
        "--state-decimation", type=int, default=1, help="publish state every n ticks"
    )
    parser.add_argument(
        "--wrench-decimation", type=int, default=1, help="publish every n-th F/T sample"
    )
    parser.add_argument("--max-force-n", type=float, default=40.0, help="contact force limit [N]")
    parser.add_argument(
        "--workspace", metavar="XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX", help="TCP workspace box [m]"
    )
    parser.add_argument("--deadline-ms", type=float, default=100.0, help="default twist deadline")
    parser.add_argument(
        "--record-dir",
        type=Path,
        default=None,
        help="the recordings folder: requests name files in it "
        "(default: ~/.local/share/tether/recordings)",
    )
    parser.add_argument(
        "--realtime-priority", type=int, default=0, help="SCHED_FIFO priority of the loop (0: off)"
    )
    parser.add_argument(
        "--switch-interval-us",
        type=float,
        default=200.0,
        help="interpreter switch interval while the loop runs [µs]",
    )
    add_transport_arguments(parser)
    parser.set_defaults(run=run)


def build_config(args: argparse.Namespace) -> DaemonConfig:
    from dataclasses import replace

    from controller.daemon.config import DaemonConfig, DeviceChoice
    from controller.daemon.safety import SafetyConfig, WorkspaceBox
    from controller.transport import TransportConfig

    defaults = SafetyConfig()
    safety = replace(
        defaults,
        max_force_n=args.max_force_n,
        workspace=WorkspaceBox.parse(args.workspace) if args.workspace else defaults.workspace,
    )
    if args.config is not None and not args.config.is_file():
        raise ValueError(f"--config: {args.config} is not a file")
    devices = DeviceChoice(
        backend=args.backend,
        scene=args.scene,
        pace=args.pace,
        seed=args.seed,
        hardware_config=args.config,
        camera=not args.no_camera,
        camera_hz=args.camera_hz,
    )
    return DaemonConfig(
        robot=args.robot or _configured_robot(args.config) or "panda",
        devices=devices,
        transport=TransportConfig.from_args(
            args.zenoh_config, args.listen, args.connect, args.multicast_scouting
        ),
        safety=safety,
        state_decimation=args.state_decimation,
        wrench_decimation=args.wrench_decimation,
        default_deadline_s=args.deadline_ms * 1e-3,
        **({} if args.record_dir is None else {"record_dir": args.record_dir.resolve()}),
        realtime_priority=args.realtime_priority,
        switch_interval_s=args.switch_interval_us * 1e-6,
    )


def _configured_robot(path: Path | None) -> str | None:
    """The ``robot`` a robot.toml names (drivers.config, when this checkout has it)."""
    if path is None:
        return None
    try:
        from drivers.config import load_hardware_config
    except ImportError:
        return None
    return str(load_hardware_config(path, validate=False).robot)


def run(args: argparse.Namespace) -> int:
    began = time.perf_counter()
    from controller.daemon.daemon import Daemon
    from drivers.errors import DriverError

    config = build_config(args)

    def log(line: str) -> None:
        print(f"tether controller: {line}", file=sys.stderr, flush=True)

    daemon = Daemon(config, log)
    try:
        daemon.start()
    except DriverError as exc:
        print(f"tether controller: error: {exc}", file=sys.stderr)
        return 2
    info = daemon.info()
    where = config.transport.where("daemon")
    print(
        f"{READY_LINE} in {time.perf_counter() - began:.2f} s: robot {config.robot}, "
        f"backends {info['backends']}, "
        + (
            f"scene {info['simulation']['scene']}, pace {config.devices.pace}, "
            if info["simulation"]
            else ""
        )
        + f"listening on {where}",
        flush=True,
    )
    try:
        daemon.run()
    finally:
        daemon.close()
        log("stopped: robot held, recordings closed, devices released")
    return 0
