"""``tether bench ipc``: what it costs to pass the loop's state from one process to another
at 1 kHz, through the shared-memory ring (``controller.ipc.ring``) and, in the same run,
through a ``multiprocessing`` pipe that pickles each record (the obvious alternative).

A writer process paces itself at 1 kHz and sends a record the size of the arm's state
(time, q, dq, τ, τ_d, τ_ext, the pose, the wrench: 58 float64) stamped with
``time.perf_counter_ns`` (CLOCK_MONOTONIC, one clock for every process of the host); the
reader, this process, takes each as soon as it can and notes how long after its stamp.
Reported per channel: the writer's cost per record (what the loop would pay), the one-way
latency, and the records lost or left unread.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import time
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from controller.ipc.ring import RecordRing

#: A state-sized record: stamp [ns], sequence, then the arm's 58 numbers (480 bytes).
RECORD = np.dtype(
    [
        ("stamp_ns", "<i8"),
        ("seq", "<u8"),
        ("time_s", "<f8"),
        ("q", "<f8", (7,)),
        ("dq", "<f8", (7,)),
        ("tau_j", "<f8", (7,)),
        ("tau_j_d", "<f8", (7,)),
        ("tau_ext", "<f8", (7,)),
        ("ee_pose", "<f8", (16,)),
        ("wrench", "<f8", (6,)),
    ]
)
RING_CAPACITY = 1024
PERIOD_NS = 1_000_000


def _pace(ticks: int, send: Any) -> np.ndarray:
    """Call ``send(i)`` at 1 kHz for ``ticks`` ticks; return each call's cost [ns]."""
    costs = np.empty(ticks, dtype=np.int64)
    target = time.perf_counter_ns()
    for i in range(ticks):
        target += PERIOD_NS
        while time.perf_counter_ns() < target:
            pass
        t0 = time.perf_counter_ns()
        send(i)
        costs[i] = time.perf_counter_ns() - t0
    return costs


def _ring_writer(name: str, ticks: int, report: Connection) -> None:
    ring = RecordRing.attach(name, RECORD)
    record = np.zeros((), RECORD)
    values = np.arange(7, dtype=np.float64)

    def send(i: int) -> None:
        record["stamp_ns"] = time.perf_counter_ns()
        record["seq"] = i
        record["time_s"] = i * 1e-3
        record["q"] = values
        record["dq"] = values
        ring.write(record)

    costs = _pace(ticks, send)
    report.send(costs)
    ring.close()


def _pipe_writer(conn: Connection, ticks: int, report: Connection) -> None:
    values = np.arange(7, dtype=np.float64)
    pose = np.eye(4)

    def send(i: int) -> None:
        state = {
            "stamp_ns": time.perf_counter_ns(),
            "seq": i,
            "time_s": i * 1e-3,
            "q": values.copy(),
            "dq": values.copy(),
            "tau_j": values.copy(),
            "tau_j_d": values.copy(),
            "tau_ext": values.copy(),
            "ee_pose": pose.copy(),
            "wrench": values[:6].copy(),
        }
        conn.send_bytes(pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL))

    costs = _pace(ticks, send)
    conn.send_bytes(b"")
    report.send(costs)


def _summary(costs_ns: np.ndarray, latency_ns: list[int], ticks: int) -> dict[str, object]:
    latency = np.asarray(latency_ns, dtype=np.float64) / 1e3
    cost = costs_ns.astype(np.float64) / 1e3
    return {
        "write_us": {
            "p50": round(float(np.percentile(cost, 50)), 2),
            "p99": round(float(np.percentile(cost, 99)), 2),
        },
        "latency_us": {
            "p50": round(float(np.percentile(latency, 50)), 1) if len(latency) else None,
            "p99": round(float(np.percentile(latency, 99)), 1) if len(latency) else None,
        },
        "received": len(latency_ns),
        "missing": ticks - len(latency_ns),
    }


def _measure_ring(ticks: int, ctx: Any) -> dict[str, object]:
    ring = RecordRing.create(RECORD, RING_CAPACITY)
    reader = ring.reader()
    report_out, report_in = ctx.Pipe(duplex=False)
    writer = ctx.Process(target=_ring_writer, args=(ring.name, ticks, report_in))
    out = np.zeros(64, RECORD)
    latency: list[int] = []
    lost = 0
    try:
        writer.start()
        deadline = time.monotonic() + ticks / 1000 + 30.0
        while len(latency) + lost < ticks and time.monotonic() < deadline:
            got = reader.read(out)
            now = time.perf_counter_ns()
            lost += got.lost
            latency.extend(int(now - s) for s in out["stamp_ns"][: got.count])
        costs = report_out.recv()
        writer.join(10.0)
    finally:
        del out
        ring.close()
        ring.unlink()
    return {**_summary(costs, latency, ticks), "lost": lost}


def _measure_pipe(ticks: int, ctx: Any) -> dict[str, object]:
    receive, send = ctx.Pipe(duplex=False)
    report_out, report_in = ctx.Pipe(duplex=False)
    writer = ctx.Process(target=_pipe_writer, args=(send, ticks, report_in))
    writer.start()
    latency: list[int] = []
    while True:
        payload = receive.recv_bytes()
        now = time.perf_counter_ns()
        if not payload:
            break
        latency.append(int(now - pickle.loads(payload)["stamp_ns"]))
    costs = report_out.recv()
    writer.join(10.0)
    return _summary(costs, latency, ticks)


def run_ipc_bench(seconds: float = 5.0) -> dict[str, object]:
    """Both channels, one after the other, ``seconds`` of 1 kHz records each."""
    ticks = round(seconds * 1000)
    ctx = mp.get_context("spawn")
    return {
        "benchmark": "ipc",
        "record_bytes": RECORD.itemsize,
        "ticks": ticks,
        "ring": _measure_ring(ticks, ctx),
        "pickle_pipe": _measure_pipe(ticks, ctx),
    }
