"""``tether bench loop --backend franka``: the 1 kHz torque loop against a libfranka server
(a real Panda, or franky-sim on this host), holding a pose; loop rate and command success.

With ``--franky-sim`` the bench starts ``franky-sim -s mujoco`` on loopback itself and stops
it afterwards (it needs the ``real`` extra)."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from controller.daemon.config import DaemonConfig, DeviceChoice
from controller.daemon.daemon import Daemon
from controller.daemon.loop_process import ArmLoopReport
from controller.daemon.split import LoopProcess
from controller.transport import TransportConfig
from drivers.franka.arm import FrankaArm
from drivers.franka.bench import run_hold_benchmark
from tether.bench.slot_counter import SlotCounter
from tether.daemon_process import free_endpoint

FRANKY_SIM_PORT = 1337  # libfranka's command port, which franky-sim serves
STARTUP_TIMEOUT_S = 60.0
#: How long the daemon bench's bare reference holds [s of robot time].
BARE_SECONDS = 3.0


def _wait_for_port(host: str, port: int, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            s.settimeout(0.5)
            if s.connect_ex((host, port)) == 0:
                return
        time.sleep(0.2)
    raise OSError(f"nothing listens on {host}:{port} after {timeout_s:g} s")


def _start_franky_sim(robot_ip: str) -> subprocess.Popen[bytes]:
    exe = shutil.which("franky-sim")
    if exe is None:
        raise OSError("--franky-sim: the franky-sim command is missing (pip install '.[real]')")
    server = subprocess.Popen(
        [exe, "-s", "mujoco", "--hostname", robot_ip],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        _wait_for_port(robot_ip, FRANKY_SIM_PORT, STARTUP_TIMEOUT_S)
    except OSError:
        server.terminate()
        server.wait(10)
        raise
    return server


def run_franka_loop_bench(seconds: float, robot_ip: str, start_franky_sim: bool) -> dict[str, Any]:
    server = _start_franky_sim(robot_ip) if start_franky_sim else None
    try:
        with FrankaArm(robot_ip=robot_ip, realtime="ignore") as arm:
            report = run_hold_benchmark(arm, seconds)
    finally:
        if server is not None:
            server.terminate()
            server.wait(10)
    return {"benchmark": "loop", "backend": "franka", "robot_ip": robot_ip, **asdict(report)}


def run_franka_daemon_bench(
    seconds: float, robot_ip: str, start_franky_sim: bool, processes: str
) -> dict[str, Any]:
    """The franka backend through the daemon (``--processes one`` or ``split``), holding,
    with a 1 kHz counter thread in the daemon's own process: the share of its 1 ms slots it
    kept says how much of the interpreter lock the loop leaves to the daemon's other
    threads (in one process, pylibfranka holds it inside ``read_once``). ``lone_counter``
    is the same counter over the same seconds alone in a process of its own: what the host
    itself leaves a 1 kHz thread, with the server, the loop and the daemon beside it.

    ``bare_loop`` is the reference from the same run: the same server held for
    ``BARE_SECONDS`` by a lone loop with nothing of the daemon around it (on a small host
    franky-sim's own physics, not the client, can set the rate)."""
    server = _start_franky_sim(robot_ip) if start_franky_sim else None
    try:
        with FrankaArm(robot_ip=robot_ip, realtime="ignore") as arm:
            bare = asdict(run_hold_benchmark(arm, BARE_SECONDS))
        with tempfile.TemporaryDirectory() as tmp:
            robot_toml = Path(tmp) / "robot.toml"
            robot_toml.write_text(
                f'robot = "panda"\n[arm]\nbackend = "franka"\nrobot_ip = "{robot_ip}"\n'
                'realtime = "ignore"\n'
            )
            config = DaemonConfig(
                devices=DeviceChoice(hardware_config=robot_toml, camera=False),
                transport=TransportConfig.from_args(None, [free_endpoint()], [], False),
                record_dir=Path(tmp),
                processes=processes,
            )
            through = _hold_through_daemon(config, seconds)
            return {"processes": processes, **through, "bare_loop": bare}
    finally:
        if server is not None:
            server.terminate()
            server.wait(10)


def _hold_through_daemon(config: DaemonConfig, seconds: float) -> dict[str, Any]:
    daemon = Daemon(config)
    daemon.start()
    counter = SlotCounter()
    report: dict[str, Any] = {}

    def finish() -> None:
        report["loop"] = _arm_report(daemon)
        counter.stop()
        daemon.stop()

    # The same counter alone in a process of its own, over the same seconds: what the host
    # leaves a 1 kHz thread, beside what the daemon's process leaves it.
    lone = subprocess.Popen(
        [sys.executable, "-m", "tether.bench.slot_counter", str(seconds)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        threading.Thread(target=counter.run, name="counter", daemon=True).start()
        threading.Timer(seconds, finish).start()
        daemon.run()  # on this (the main) thread, as `tether controller` does
    finally:
        daemon.close()
        out, _ = lone.communicate(timeout=seconds + 30)
    kept, lone_kept = counter.report(), json.loads(out)
    over = kept["kept_fraction"] / lone_kept["kept_fraction"] if lone_kept["kept"] else None
    return {
        "counter": kept,
        "lone_counter": lone_kept,
        "counter_over_lone": None if over is None else round(over, 3),
        **report,
    }


def _arm_report(daemon: Daemon) -> dict[str, Any] | None:
    """The franka arm's loop report (rate, command success), from whichever process."""
    loop = daemon.loop
    if isinstance(loop, LoopProcess):
        report: dict[str, Any] | None = loop.call(ArmLoopReport())
        return report
    arm = daemon.devices.arm
    return asdict(arm.loop_report()) if isinstance(arm, FrankaArm) else None
