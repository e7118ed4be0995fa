"""``tether bench loop``: how regularly the daemon's 1 kHz loop ticks under load.

The sim daemon runs in real-time pace in a subprocess, with a 1 kHz ``state`` subscriber in
this process, a deliberately slow subscriber in another (it must cost the daemon nothing), and
the daemon recording to MCAP. The numbers come from the loop's own timing (``srv/stats``) and,
for memory, from /proc of the daemon process, sampled every second (reading /proc costs the
daemon nothing, unlike a query).

It first runs ``tether.bench.floor`` (a lone Python loop, nothing of Tether in it) for 3 s:
``host_floor`` is what this machine allows any Python 1 kHz loop right now; then
``tether.bench.rig_tick``: ``rig_tick_us`` is what one tick of the bare rig costs (physics,
model terms, law, write), phase by phase, back to back and ``paced`` on 1 ms slots as the
daemon's ticks are. ``ratios`` sets the daemon's numbers over those
two, measured in the same run: a timing is judged as a ratio, these hosts differing 2× and
more in speed.

Targets (the issue's, from libfranka's 1 kHz contract and Polymetis' 0.22–0.31 ms controller
latency): period jitter p99 <= 100 µs, late_fraction < 0.001, peak RSS <= 400 MB and flat.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from controller.client import TetherClient
from controller.protocol.codec import message_dict
from tether.daemon_process import DaemonProcess


def _proc_memory_mb(pid: int) -> tuple[float, float]:
    """(VmRSS, VmHWM) of a process [MiB]."""
    values = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, rest = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                values[key] = int(rest.split()[0]) / 1024.0
    return values.get("VmRSS", 0.0), values.get("VmHWM", 0.0)


def _measure_apart(module: str, *args: str) -> dict[str, Any]:
    """What ``python -m module args`` prints (one JSON object), measured in a process of its
    own so nothing of this one's runs beside it."""
    done = subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, check=True
    )
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def _ratios(
    report: Mapping[str, Any], floor: Mapping[str, Any], rig_tick: Mapping[str, Any]
) -> dict[str, float | None]:
    """The daemon's numbers over their references from the same run (the targets' terms:
    work p50 over the bare rig tick's, back to back and paced, late fraction and jitter p99
    over the floor's)."""

    def over(value: float | None, reference: float | None) -> float | None:
        if value is None or not reference:
            return None
        return round(value / reference, 2)

    work = report["work_us"]["p50"]
    paced = rig_tick.get("paced") or {}

    def tick_p50(rig: Mapping[str, Any]) -> float | None:
        return (rig.get("tick") or {}).get("p50")

    return {
        "work_p50_over_rig_tick_p50": over(work, tick_p50(rig_tick)),
        "work_p50_over_sensor_rig_tick_p50": over(
            work, tick_p50(rig_tick.get("with_sensors") or {})
        ),
        "work_p50_over_paced_rig_tick_p50": over(work, tick_p50(paced)),
        "work_p50_over_paced_sensor_rig_tick_p50": over(
            work, tick_p50(paced.get("with_sensors") or {})
        ),
        "late_fraction_over_floor": over(report["late_fraction"], floor["late_fraction"]),
        "jitter_p99_over_floor": over(report["jitter_us"]["p99"], floor["jitter_us_p99"]),
    }


def run_loop_bench(
    seconds: float = 10.0,
    camera: bool = False,
    record: bool = True,
    slow_subscriber: bool = True,
    realtime_priority: int | None = None,
    switch_interval_us: float = 200.0,
    processes: str = "split",
) -> dict[str, object]:
    args = [
        "--processes",
        processes,
        "--pace",
        "realtime",
        *(() if realtime_priority is None else ("--realtime-priority", str(realtime_priority))),
        "--switch-interval-us",
        str(switch_interval_us),
    ]
    args += ["--camera-hz", "15"] if camera else ["--no-camera"]
    floor = _measure_apart("tether.bench.floor", "3", "150")
    rig_tick = _measure_apart("tether.bench.rig_tick", "3000")
    with (
        tempfile.TemporaryDirectory() as tmp,
        DaemonProcess([*args, "--record-dir", tmp]) as daemon,
    ):
        slow = None
        if slow_subscriber:
            slow = subprocess.Popen(
                [sys.executable, "-m", "tether.bench.slow_subscriber", daemon.endpoint],
                stdout=subprocess.PIPE,
                text=True,
            )
            assert slow.stdout is not None
            slow.stdout.readline()
        try:
            with TetherClient(transport=daemon.transport, name="bench-loop") as client:
                states = client.subscribe_state(capacity=200)
                path = Path(tmp) / "bench.mcap"
                if record:
                    client.start_recording(path.name)
                time.sleep(1.0)  # warm up: first ticks, first subscribers
                published0 = dict(client.stats(reset=True).published)
                received0 = states.received
                timeline = []
                began = time.monotonic()
                while time.monotonic() - began < seconds:
                    time.sleep(min(1.0, seconds - (time.monotonic() - began)))
                    timeline.append(round(_proc_memory_mb(daemon.pid)[0], 1))
                elapsed = time.monotonic() - began
                stats = client.stats()
                report = message_dict(stats)
                frames = {k: v - published0.get(k, 0) for k, v in stats.published.items()}
                received = states.received - received0
                states.close()
                recording = client.stop_recording(path.name) if record else None
                file_mb = path.stat().st_size / 2**20 if record else 0.0
                info = client.info()
        finally:
            if slow is not None:
                slow.terminate()
                slow.wait(5)
        _, peak = _proc_memory_mb(daemon.pid)
    return {
        "benchmark": "loop",
        "seconds": round(elapsed, 2),
        "ticks": report["ticks"],
        "period_us": report["period_us"],
        "jitter_us": report["jitter_us"],
        "late_fraction": report["late_fraction"],
        "long_periods": report["long_periods"],
        "resyncs": report["resyncs"],
        "work_us": report["work_us"],
        "overruns": report["overruns"],
        "rss_mb": round(peak, 1),
        "rss_mb_each_second": timeline,
        "subscriber": {"received": received, "rate_hz": round(received / elapsed, 1)},
        "slow_subscriber": slow_subscriber,
        "recorder": None
        if recording is None
        else {
            "messages": recording.messages,
            "dropped": recording.dropped,
            "file_mb": round(file_mb, 2),
        },
        "camera": camera,
        # The frames the I/O process published in the window, per second, by topic.
        "camera_rate_hz": {
            topic: round(n / elapsed, 2) for topic, n in frames.items() if "camera" in topic
        },
        "realtime_priority": realtime_priority,
        "processes": processes,
        "switch_interval_us": switch_interval_us,
        "daemon_start_s": round(daemon.start_s, 2),
        "host_floor": floor,
        "rig_tick_us": rig_tick,
        "ratios": _ratios(report, floor, rig_tick),
        "host": {"cpus": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2)},
        "daemon_threads": len(info.threads),
    }
