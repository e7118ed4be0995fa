"""What this host allows one message through zenoh, with nothing of Tether's in its path: a
lone publisher process puts stamped payloads at 1 kHz and this process, subscribed, stamps
their arrival. ``tether bench latency`` runs it after the daemon, so the daemon's latencies
can be read against the transport's own on the same host in the same run.

Both sides open the sessions the daemon and its clients open (``TransportConfig``: peer
mode, no scouting, TCP on loopback), the publisher puts ``express`` with congestion control
``DROP`` as the state publisher does, and a thread blocked in the subscriber's channel
stamps each arrival, as a client's ``Stream`` does. The payload is the size of a state.

``command_floor_us`` adds to each message's latency the wait for a 1 kHz loop's next tick, drawn
uniformly over the period: what a command would take if the daemon did nothing but wait for
the tick that applies it.

Run as ``python -m tether.bench.transport_floor [seconds] [payload_bytes]``; prints one JSON
object. (``--publish ENDPOINT SECONDS PAYLOAD_BYTES`` runs the publishing side.)
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import threading
import time

import numpy as np
import zenoh

from controller.transport import TransportConfig
from tether.daemon_process import free_endpoint

MODULE = "tether.bench.transport_floor"
KEY = "tether-bench/transport-floor"
RATE_HZ = 1000.0
#: Samples sent in the first WARM_UP_S are not counted (the session's links settle).
WARM_UP_S = 0.5
#: The longest the publisher waits for the subscriber to be seen [s].
MATCH_TIMEOUT_S = 10.0
LOOP_PERIOD_US = 1000.0
#: Each payload begins with its index and its wall-clock stamp [ns].
STAMP = struct.Struct("<qq")
WARM_UP_TICKS = round(WARM_UP_S * RATE_HZ)


def measure_transport_floor(seconds: float = 3.0, payload_bytes: int = 700) -> dict[str, object]:
    """Latency [µs] of ``seconds`` of 1 kHz puts of ``payload_bytes`` from another process."""
    endpoint = free_endpoint()
    publisher = subprocess.Popen(
        [sys.executable, "-m", MODULE, "--publish", endpoint, str(seconds), str(payload_bytes)],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert publisher.stdout is not None
        if publisher.stdout.readline().strip() != "listening":
            raise RuntimeError(f"the floor's publisher did not start (exit {publisher.wait()})")
        arrivals = _receive_until_done(endpoint, publisher)
    finally:
        if publisher.poll() is None:
            publisher.kill()
        publisher.wait()
    if publisher.returncode != 0:
        raise RuntimeError(f"the floor's publisher failed (exit {publisher.returncode})")
    counted = arrivals[arrivals[:, 0] >= WARM_UP_TICKS]
    latency = (counted[:, 2] - counted[:, 1]) * 1e-3
    if latency.size == 0:
        raise RuntimeError("the floor's subscriber received nothing")
    wait = np.random.default_rng(0).uniform(0.0, LOOP_PERIOD_US, latency.size)
    return {
        "seconds": seconds,
        "payload_bytes": payload_bytes,
        "endpoint": endpoint.split("/", 1)[0],
        "latency_us": percentiles_us(latency),
        "command_floor_us": percentiles_us(latency + wait),
        "received_fraction": round(latency.size / round(seconds * RATE_HZ), 4),
    }


def percentiles_us(values: np.ndarray) -> dict[str, float | int]:
    """p50, p99 and max of latencies [µs], to 0.1 µs, and how many there were."""
    return {
        "p50": round(float(np.percentile(values, 50)), 1),
        "p99": round(float(np.percentile(values, 99)), 1),
        "max": round(float(values.max()), 1),
        "count": int(values.size),
    }


def _receive_until_done(endpoint: str, publisher: subprocess.Popen[str]) -> np.ndarray:
    """(index, sent ns, arrived ns) of every sample, until the publisher ends."""
    received: list[tuple[int, int, int]] = []
    with TransportConfig(connect=(endpoint,)).open("client") as session:
        subscriber = session.declare_subscriber(KEY, zenoh.handlers.FifoChannel(4096))
        handler = subscriber.handler

        def pump() -> None:
            while True:
                try:
                    sample = handler.recv()
                except zenoh.ZError:
                    return  # undeclared
                data = sample.payload.to_bytes()
                index, sent_ns = STAMP.unpack_from(data)
                received.append((index, sent_ns, time.time_ns()))

        thread = threading.Thread(target=pump, name="floor-subscriber", daemon=True)
        thread.start()
        publisher.wait()
        time.sleep(0.05)  # the last puts in flight
        subscriber.undeclare()
        thread.join(1.0)
    return np.array(received, dtype=np.int64).reshape(-1, 3)


def publish(endpoint: str, seconds: float, payload_bytes: int) -> None:
    """The publishing side: listen on ``endpoint``, wait for a subscriber, then put
    ``WARM_UP_S + seconds`` of stamped payloads at ``RATE_HZ``, each stamped just before it
    goes out (as the daemon stamps a state)."""
    with TransportConfig(listen=(endpoint,)).open("daemon") as session:
        publisher = session.declare_publisher(
            KEY, congestion_control=zenoh.CongestionControl.DROP, express=True
        )
        print("listening", flush=True)
        deadline = time.monotonic() + MATCH_TIMEOUT_S
        while not publisher.matching_status:
            if time.monotonic() > deadline:
                raise SystemExit("no subscriber matched the floor's publisher")
            time.sleep(0.01)
        padding = bytes(max(0, payload_bytes - STAMP.size))
        began = time.perf_counter()
        for i in range(WARM_UP_TICKS + round(seconds * RATE_HZ)):
            publisher.put(STAMP.pack(i, time.time_ns()) + padding)
            time.sleep(max(0.0, began + (i + 1) / RATE_HZ - time.perf_counter()))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--publish"]:
        publish(sys.argv[2], float(sys.argv[3]), int(sys.argv[4]))
    else:
        seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 3.0
        payload = int(sys.argv[2]) if len(sys.argv) > 2 else 700
        print(json.dumps(measure_transport_floor(seconds, payload)))
