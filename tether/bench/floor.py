"""What this host allows a Python 1 kHz loop, with nothing of Tether in it: a lone process
that paces itself like the sim world (spinning on ``perf_counter`` to each 1 ms slot) and
busy-waits ``work_us`` per tick. ``tether bench loop`` runs it first, so the daemon's numbers
can be read against the machine's own (on a shared VM, hypervisor steal and neighbours alone
make ticks late).

Run as ``python -m tether.bench.floor [seconds] [work_us]``; prints one JSON object.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

LATE_S = 500e-6
PERIOD_S = 0.001


def spin_until(target: float) -> float:
    """Spin on ``perf_counter`` to ``target``; return the time it ended. The sim world waits
    for its slots so too: sleep alone wakes late on a shared VM."""
    while (now := time.perf_counter()) < target:
        pass
    return now


def measure_floor(seconds: float = 3.0, work_us: float = 150.0) -> dict[str, object]:
    ticks = int(seconds * 1000)
    periods = np.empty(ticks)
    late = 0
    target = last = time.perf_counter()
    for i in range(ticks):
        target += PERIOD_S
        if time.perf_counter() - target > 0.05:  # resynchronise after a stall, as the world
            target = time.perf_counter()
        now = spin_until(target)
        late += now - target > LATE_S
        periods[i] = now - last
        last = now
        spin_until(now + work_us * 1e-6)  # the tick's work
    p = periods[1:]
    jitter = np.abs(p - PERIOD_S)
    return {
        "seconds": seconds,
        "work_us": work_us,
        "period_us": {
            "p50": round(float(np.percentile(p, 50)) * 1e6, 1),
            "p99": round(float(np.percentile(p, 99)) * 1e6, 1),
            "max": round(float(p.max()) * 1e6, 1),
        },
        "jitter_us_p99": round(float(np.percentile(jitter, 99)) * 1e6, 1),
        "late_fraction": round(late / ticks, 6),
    }


if __name__ == "__main__":
    args = [float(a) for a in sys.argv[1:3]]
    print(json.dumps(measure_floor(*args)))
