"""``tether bench latency``: state publish -> client receive, and client twist -> torque.

``state_latency_us``: the daemon stamps each state with the wall clock just before it puts it;
a thread of this process, blocked in the subscriber's ``recv``, stamps its arrival. Both run
on one host, so one clock. ``command_latency_us``: this process streams (zero) twists stamped
at sending; the daemon's loop measures from that stamp to the ``write_once`` that applied it
(half a tick of it, on average, is the wait for the next tick). Targets: state p50 <= 150 µs,
command p99 <= 1.5 ms.

The twists go out at ``twist_rate_hz`` on average, each period drawn from ±50 % of the
mean: at a fixed period the stream locks to one phase of the loop's tick for the whole run,
and the wait for the tick, 0 to 1 ms by that phase, would be drawn once per run, not once
per twist (runs of the same build differed by 1 ms in p50).

``transport_floor`` (``tether.bench.transport_floor``, run after the daemon has stopped) is
what zenoh alone takes on this host for a payload of a state's size, and for a command
that only waits for the next tick; ``ratios`` sets the daemon's numbers over it, measured in
the same run (these hosts differ 2× and more in speed, and the floor with them).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from controller.client import TetherClient
from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import message_dict
from controller.streams import Stream
from tether.bench.transport_floor import measure_transport_floor, percentiles_us
from tether.daemon_process import DaemonProcess


def _stamp_latency(data: bytes, received_ns: int) -> tuple[float, int]:
    """(latency [µs], encoded size [bytes]) of one state."""
    header = pb.ArmState.FromString(data).header
    return (received_ns - header.stamp.ToNanoseconds()) * 1e-3, len(data)


def run_latency_bench(
    seconds: float = 5.0,
    twist_rate_hz: float = 250.0,
    processes: str = "split",
    realtime_priority: int | None = None,
) -> dict[str, object]:
    args = ["--no-camera", "--pace", "realtime", "--processes", processes]
    if realtime_priority is not None:
        args += ["--realtime-priority", str(realtime_priority)]
    with DaemonProcess(args) as daemon:
        with TetherClient(transport=daemon.transport, name="bench-latency") as client:
            stream = Stream(client.session, client.keys.state, _stamp_latency, capacity=20_000)
            time.sleep(1.0)
            stream.drain()
            client.stats(reset=True)
            latencies: list[tuple[float, int]] = []
            sent = 0
            rng = np.random.default_rng(0)
            with client.twist_streamer(deadline_ms=100) as twists:
                period = 1.0 / twist_rate_hz
                began = time.perf_counter()
                next_send = began
                while time.perf_counter() - began < seconds:
                    twists.send([0.0] * 6)
                    sent += 1
                    next_send += period * rng.uniform(0.5, 1.5)
                    latencies.extend(stream.drain())
                    time.sleep(max(0.0, next_send - time.perf_counter()))
            latencies.extend(stream.drain())
            report = message_dict(client.stats())
            stream.close()
    state = percentiles_us(np.array([latency for latency, _ in latencies]))
    command = report["command_latency_us"]
    floor = measure_transport_floor(payload_bytes=int(np.median([n for _, n in latencies])))
    return {
        "benchmark": "latency",
        "seconds": seconds,
        "state_latency_us": state,
        "command_latency_us": command,
        # Of it, the stamp to the I/O process' subscriber (split only): the transport's share.
        "command_arrival_us": report.get("command_arrival_us"),
        "twists_sent": sent,
        "loop_period_us": report["period_us"],
        "processes": processes,
        "realtime_priority": realtime_priority,
        "transport_floor": floor,
        "ratios": latency_ratios(state, command, floor),
    }


def latency_ratios(
    state: dict[str, Any], command: dict[str, Any], floor: dict[str, Any]
) -> dict[str, float | None]:
    """The targets' terms over the floor's: state p50 over zenoh's own p50, command p99 over
    that of a command that only waits for its tick."""
    command_p99 = command.get("p99")
    command_floor_p99 = floor["command_floor_us"]["p99"]
    return {
        "state_p50_over_floor_p50": round(state["p50"] / floor["latency_us"]["p50"], 2),
        "command_p99_over_floor_p99": (
            None if command_p99 is None else round(command_p99 / command_floor_p99, 2)
        ),
    }
