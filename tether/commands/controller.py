"""``tether controller``: the controller daemon, one per robot (controller/daemon)."""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from tether.commands.connection import add_tls_arguments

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
    add_tls_arguments(parser)


def add_parser(sub: argparse._SubParsersAction) -> None:
    parser = sub.add_parser("controller", help="run the controller daemon (1 kHz loop over zenoh)")
    parser.add_argument("--backend", help="device backend by name (default: sim)")
    parser.add_argument(
        "--config",
        type=Path,
        metavar="TOML",
        help="the daemon's config file: devices (a robot.toml), safety, loop, recording, "
        "transport (controller/daemon/config_file.py); these flags win over it",
    )
    backend = parser.add_argument_group(
        "backend options", "handed to the backend's plug-in; the sim's are these four"
    )
    backend.add_argument("--scene", help="sim: scene name or spec file (default: empty)")
    backend.add_argument("--pace", choices=["realtime", "fast"], help="sim (default: realtime)")
    backend.add_argument("--seed", type=int, help="sim: seed of every noise source (default: 0)")
    backend.add_argument("--camera-hz", type=float, help="sim camera rate [Hz] (default: 15)")
    backend.add_argument(
        "--option", action="append", metavar="KEY=VALUE", help="any backend option (repeatable)"
    )
    parser.add_argument("--robot", default=None, help="robot name in keys tether/<robot>/ (panda)")
    parser.add_argument("--no-camera", action="store_true", help="do not open the camera")
    parser.add_argument("--state-decimation", type=int, help="publish state every n ticks (1)")
    parser.add_argument("--wrench-decimation", type=int, help="publish every n-th F/T sample (1)")
    parser.add_argument("--max-force-n", type=float, help="contact force limit [N] (40)")
    parser.add_argument(
        "--workspace", metavar="XMIN,XMAX,YMIN,YMAX,ZMIN,ZMAX", help="TCP workspace box [m]"
    )
    parser.add_argument("--deadline-ms", type=float, help="default twist deadline [ms] (100)")
    parser.add_argument(
        "--record-dir",
        type=Path,
        default=None,
        help="the recordings folder: requests name files in it "
        "(default: ~/.local/share/tether/recordings)",
    )
    parser.add_argument(
        "--realtime-priority", type=int, help="SCHED_FIFO priority of the loop (0: off)"
    )
    parser.add_argument(
        "--processes",
        choices=("one", "split"),
        help="split: the loop in a process of its own, without zenoh, protobuf or MCAP "
        "(default); one: the loop on the daemon's main thread",
    )
    parser.add_argument(
        "--switch-interval-us",
        type=float,
        help="interpreter switch interval while the loop runs [µs] (200)",
    )
    add_transport_arguments(parser)
    parser.set_defaults(run=run)


def build_config(args: argparse.Namespace) -> DaemonConfig:
    """The daemon's settings: these flags over the ``--config`` file over the defaults."""
    from controller.daemon.config_file import Overrides, build_daemon_config, load_daemon_file

    file = load_daemon_file(args.config) if args.config is not None else None
    overrides = Overrides(
        robot=args.robot,
        backend=args.backend,
        options=backend_options(args),
        camera=False if args.no_camera else None,
        max_force_n=args.max_force_n,
        workspace=args.workspace,
        state_decimation=args.state_decimation,
        wrench_decimation=args.wrench_decimation,
        default_deadline_ms=args.deadline_ms,
        realtime_priority=args.realtime_priority,
        switch_interval_us=args.switch_interval_us,
        processes=args.processes,
        record_dir=args.record_dir,
        zenoh_config=args.zenoh_config,
        listen=args.listen or (),
        connect=args.connect or (),
        multicast_scouting=args.multicast_scouting,
        tls=args.tls,
        lab=args.lab,
    )
    return build_daemon_config(file, overrides, default_backend="sim")


def backend_options(args: argparse.Namespace) -> dict[str, str | int | float]:
    """The backend options the command line gives: the sim's flags, then ``--option``s."""
    named = {"scene": args.scene, "pace": args.pace, "seed": args.seed, "camera_hz": args.camera_hz}
    options: dict[str, str | int | float] = {k: v for k, v in named.items() if v is not None}
    for item in args.option or ():
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--option: {item!r} is not KEY=VALUE")
        options[key] = value
    return options


def run(args: argparse.Namespace) -> int:
    began = time.perf_counter()
    from controller.daemon.daemon import Daemon
    from drivers.errors import DriverError

    config = build_config(args)
    logging.basicConfig(
        level=logging.INFO, format="tether controller: %(message)s", stream=sys.stderr
    )
    log = logging.getLogger("tether.controller")
    daemon = Daemon(config)
    given_up = ""
    try:  # what a failed start opened is closed too (a loop process, say)
        try:
            daemon.start()
        except DriverError as exc:
            print(f"tether controller: error: {exc}", file=sys.stderr)
            return 2
        info = daemon.info()
        where = config.transport.where("daemon")
        backend = "".join(f"{k} {v}, " for k, v in sorted(info.backend_info.items()))
        print(
            f"{READY_LINE} in {time.perf_counter() - began:.2f} s: robot {config.robot}, "
            f"backends {dict(info.backends)}, {backend}listening on {where}",
            flush=True,
        )
        daemon.run()
    except KeyboardInterrupt as exc:  # a signal before the daemon served
        given_up = str(exc) or "interrupted"
    finally:
        daemon.close()
    if given_up:
        log.info("start-up given up (%s): what it opened is closed", given_up)
        _leave(130)
    log.info("stopped: robot held, recordings closed, devices released")
    _leave(0)
    return 0


def _leave(status: int) -> None:
    """Exit now, without finalizing the interpreter: zenoh's own threads may still call into
    Python, and one that does while the interpreter finalizes aborts the process ("FATAL:
    exception not rethrown", exit -6) after a clean stop. Everything is closed by now."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
