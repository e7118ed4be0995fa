"""The bare rig tick: what one 1 kHz tick of the sim rig costs with nothing of the daemon
around it, phase by phase: ``read_once`` (the physics step and the state), the model terms,
the control law (a Cartesian hold) and ``write_once``. ``tether bench loop`` runs it in a
process of its own beside the host floor, so the daemon's work per tick can be read as a
ratio of what the rig itself needs, on the same host in the same run.

Measured twice: the arm alone (``tick``, the reference the targets name), and the rig as the
daemon opens it (``with_sensors``: the gripper and the F/T sensor on the same world, the
sensor read each tick). The sensor's own physics (the constraint forces it measures) runs
inside ``read_once``, and the daemon reads and rotates each sample, so that rig is what the
daemon's tick has around it.

Both are measured twice more, ``paced``: each tick starts on a 1 ms slot after spinning to it,
as the daemon's ticks do (the sim world spins to each slot), instead of straight after the
last one. On the shared VMs here the same tick costs up to twice as much paced: what ran on
the core in between (the spin, the hypervisor, neighbours) has moved the tick's code and data
out of the caches. The daemon's ``work_us`` is measured paced, so ``paced`` is the reference
measured under the same conditions, and the back-to-back one the rig at its best.

Run as ``python -m tether.bench.rig_tick [ticks]``; prints one JSON object.
"""

from __future__ import annotations

import json
import sys
import time
from contextlib import ExitStack

import numpy as np

from controller.laws import CartesianImpedance, ModelTerms
from drivers.arm import ControlMode, TorqueCommand
from drivers.errors import DeviceTimeoutError
from sim.backends.arm import SimArm
from sim.backends.force_torque import SimForceTorque
from sim.backends.gripper import SimGripper
from tether.bench.floor import PERIOD_S, spin_until

PHASES = ("read", "model", "law", "write")
WARM_UP_TICKS = 200  # the compiled kernels load on their first calls


def measure_rig_tick(ticks: int = 3000) -> dict[str, object]:
    """Time ``ticks`` ticks of the empty rig, the arm alone and with the daemon's sensors,
    back to back (fast pace) and ``paced`` (each on a 1 ms slot); p50 and p99 [µs] per
    phase."""
    return {
        **_measure(ticks, sensors=False, paced=False),
        "with_sensors": _measure(ticks, sensors=True, paced=False),
        "paced": {
            **_measure(ticks, sensors=False, paced=True),
            "with_sensors": _measure(ticks, sensors=True, paced=True),
        },
    }


def _measure(ticks: int, sensors: bool, paced: bool) -> dict[str, object]:
    times = np.empty((ticks, len(PHASES) + 1))
    world = f"bench-rig-tick-{'sensors' if sensors else 'arm'}"
    with ExitStack() as stack:
        arm = stack.enter_context(SimArm(world=world, scene="empty", pace="fast", seed=0))
        sensor = stack.enter_context(SimForceTorque(world=world)) if sensors else None
        if sensors:
            stack.enter_context(SimGripper(world=world))
        law = CartesianImpedance()
        target = arm.read_state().ee_pose.copy()
        arm.start_control(ControlMode.TORQUE)
        slot = time.perf_counter()
        for i in range(-WARM_UP_TICKS, ticks):
            if paced:
                slot = max(slot + PERIOD_S, time.perf_counter() - PERIOD_S)  # after a stall
                t0 = spin_until(slot)
            else:
                t0 = time.perf_counter()
            state = arm.read_once()
            if sensor is not None:
                try:
                    sensor.read(timeout_s=0.0)
                except DeviceTimeoutError:
                    pass
            t1 = time.perf_counter()
            terms = ModelTerms.of(arm.model, state)
            t2 = time.perf_counter()
            tau = law.torques(state, terms, target)
            t3 = time.perf_counter()
            arm.write_once(TorqueCommand(tau))
            t4 = time.perf_counter()
            if i >= 0:
                times[i] = (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0)
        arm.stop_control()
    micro = times * 1e6
    return {
        "ticks": ticks,
        **{
            name: {
                "p50": round(float(np.percentile(micro[:, k], 50)), 1),
                "p99": round(float(np.percentile(micro[:, k], 99)), 1),
            }
            for k, name in enumerate((*PHASES, "tick"))
        },
    }


if __name__ == "__main__":
    print(json.dumps(measure_rig_tick(*(int(a) for a in sys.argv[1:2]))))
