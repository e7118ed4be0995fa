"""``tether bench tick``: the loop process' tick beside the bare rig tick, in one process.

``tether bench loop`` times the daemon's ticks among everything else the host runs, and
its work per tick is a ratio of two numbers measured seconds apart, in other processes.
This takes the host out of the ratio. The loop the loop process runs (``loop_process.
control_loop``: the sim rig with its gripper and F/T sensor, safety, the command rings, the
state record into its ring, holding) and the bare rig tick of ``tether.bench.rig_tick``
(``read_once``, model terms, the law, ``write_once``, the arm alone) step in fast pace, in
alternating blocks in this one process: a slow moment of the host falls on both alike.
``ratio`` is the loop's p50 over the bare tick's: what the loop's own Python costs a tick,
with no I/O process, no subscriber and no spinning beside it.

Run as ``python -m tether.bench.loop_tick [blocks]``; prints one JSON object.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager

import numpy as np

from controller.daemon.config import DaemonConfig
from controller.daemon.devices import DeviceChoice, open_devices
from controller.daemon.loop import ControlLoop
from controller.daemon.loop_process import DTYPES, LoopSettings, PipeEvents, control_loop
from controller.daemon.plugins import load_plugin
from controller.ipc.ring import RecordRing
from controller.laws import CartesianImpedance, ModelTerms
from drivers.arm import ControlMode, TorqueCommand
from sim.backends.arm import SimArm

#: Ticks per block; the blocks alternate between the loop and the bare tick.
BLOCK_TICKS = 300
WARM_UP_TICKS = 500  # the compiled kernels load on their first calls


def measure_loop_tick(blocks: int = 20) -> dict[str, object]:
    """``blocks`` blocks of each, alternating; p50 and p99 of each tick [µs] and the ratio
    of the p50s, overall and per pair of blocks (its spread says how steady the host was)."""
    with ExitStack() as stack:
        step_loop = stack.enter_context(_loop_ticks())
        step_bare = stack.enter_context(_bare_ticks())
        for step in (step_loop, step_bare):
            _block(step, WARM_UP_TICKS)
        loop_blocks, bare_blocks = [], []
        for _ in range(blocks):
            bare_blocks.append(_block(step_bare, BLOCK_TICKS))
            loop_blocks.append(_block(step_loop, BLOCK_TICKS))
    loop_us, bare_us = np.concatenate(loop_blocks), np.concatenate(bare_blocks)
    pairs = [np.median(a) / np.median(b) for a, b in zip(loop_blocks, bare_blocks, strict=True)]
    return {
        "benchmark": "tick",
        "ticks": int(loop_us.size),
        "loop_tick_us": _percentiles(loop_us),
        "rig_tick_us": _percentiles(bare_us),
        "ratio": round(float(np.median(loop_us) / np.median(bare_us)), 2),
        "ratio_per_block": {
            "min": round(float(min(pairs)), 2),
            "max": round(float(max(pairs)), 2),
        },
    }


def _percentiles(us: np.ndarray) -> dict[str, float]:
    return {name: round(float(np.percentile(us, q)), 1) for name, q in (("p50", 50), ("p99", 99))}


def _block(step: Callable[[], None], ticks: int) -> np.ndarray:
    out = np.empty(ticks)
    for i in range(ticks):
        t0 = time.perf_counter()
        step()
        out[i] = (time.perf_counter() - t0) * 1e6
    return out


@contextmanager
def _loop_ticks() -> Iterator[Callable[[], None]]:
    """One tick of the loop the loop process runs over the sim rig, in fast pace."""
    config = DaemonConfig()
    choice = DeviceChoice("sim", {"scene": "empty", "pace": "fast", "seed": 0}, camera=False)
    settings = LoopSettings(
        devices=choice,
        robot=config.robot,
        safety=config.safety,
        default_deadline_s=config.default_deadline_s,
        lease_lapse_s=config.lease_lapse_s,
        realtime_priority=0,
        switch_interval_s=config.switch_interval_s,
        gripper_rate_hz=config.gripper_rate_hz,
        identity_in_key=False,
        command_keys=("cmd/twist", "cmd/stop"),
    )
    rings = {role: RecordRing.create(dtype, 1024) for role, dtype in DTYPES.items()}
    tick_fd = os.eventfd(0, os.EFD_NONBLOCK)
    plugin = load_plugin("sim")
    devices = open_devices(choice, settings.robot, plugin)
    gripper = None
    try:
        plugin.attach(devices)
        loop: ControlLoop
        outputs = PipeEvents(lambda: loop.now_s)
        # Not lossless: no publisher acknowledges the records here, and none need be kept.
        loop, _, gripper = control_loop(settings, devices, rings, outputs, tick_fd, False)
        loop.start()

        def tick() -> None:
            loop.step()
            os.eventfd_read(tick_fd)  # what the I/O process' publisher would take

        yield tick
    finally:
        if gripper is not None:
            gripper.close()
        devices.close()
        os.close(tick_fd)
        for ring in rings.values():
            ring.close()
            ring.unlink()


@contextmanager
def _bare_ticks() -> Iterator[Callable[[], None]]:
    """One tick of the bare rig, as ``tether.bench.rig_tick`` times it."""
    with SimArm(world="bench-tick-bare", scene="empty", pace="fast", seed=0) as arm:
        law = CartesianImpedance()
        target = arm.read_state().ee_pose.copy()
        arm.start_control(ControlMode.TORQUE)

        def tick() -> None:
            state = arm.read_once()
            arm.write_once(
                TorqueCommand(law.torques(state, ModelTerms.of(arm.model, state), target))
            )

        yield tick
        arm.stop_control()


if __name__ == "__main__":
    print(json.dumps(measure_loop_tick(*(int(a) for a in sys.argv[1:2]))))
