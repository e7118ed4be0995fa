"""The bare rig tick: what one 1 kHz tick of the sim rig costs with nothing of the daemon
around it, phase by phase: ``read_once`` (the physics step and the state), the model terms,
the control law (a Cartesian hold) and ``write_once``. ``tether bench loop`` runs it in a
process of its own beside the host floor, so the daemon's work per tick can be read as a
ratio of what the rig itself needs, on the same host in the same run.

Run as ``python -m tether.bench.rig_tick [ticks]``; prints one JSON object.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from controller.laws import CartesianImpedance, ModelTerms
from drivers.arm import ControlMode, TorqueCommand
from sim.backends.arm import SimArm

PHASES = ("read", "model", "law", "write")
WARM_UP_TICKS = 200  # the compiled kernels load on their first calls


def measure_rig_tick(ticks: int = 3000) -> dict[str, object]:
    """Time ``ticks`` ticks of the empty rig at fast pace; p50 and p99 [µs] per phase."""
    times = np.empty((ticks, len(PHASES) + 1))
    with SimArm(world="bench-rig-tick", scene="empty", pace="fast", seed=0) as arm:
        law = CartesianImpedance()
        target = arm.read_state().ee_pose.copy()
        arm.start_control(ControlMode.TORQUE)
        for i in range(-WARM_UP_TICKS, ticks):
            t0 = time.perf_counter()
            state = arm.read_once()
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
