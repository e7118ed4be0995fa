"""The benches' references: the bare rig tick measured phase by phase and the transport's
own latency, and the daemon's numbers set over them and over the host floor."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

import pytest

from tether.bench.latency import latency_ratios
from tether.bench.loop import _ratios
from tether.bench.loop_tick import BLOCK_TICKS, measure_loop_tick
from tether.bench.rig_tick import PHASES, _measure, measure_rig_tick
from tether.bench.sim import BLOCK_TICKS as SIM_BLOCK_TICKS
from tether.bench.sim import run_sim_bench
from tether.bench.slot_counter import SlotCounter
from tether.bench.transport_floor import LOOP_PERIOD_US, measure_transport_floor


def test_the_bare_rig_tick_is_timed_phase_by_phase() -> None:
    result = measure_rig_tick(ticks=200)
    assert result["ticks"] == 200
    phases = [result[name] for name in PHASES]
    tick = result["tick"]
    assert all(0 < p["p50"] <= p["p99"] for p in [*phases, tick])  # type: ignore[index]
    assert tick["p50"] >= max(p["p50"] for p in phases)  # type: ignore[index]
    sensors = result["with_sensors"]  # the rig as the daemon opens it: F/T and gripper too
    assert sensors["ticks"] == 200  # type: ignore[index]
    assert sensors["tick"]["p50"] > 0  # type: ignore[index]
    paced = result["paced"]  # the same two rigs, each tick on a 1 ms slot as the daemon's
    assert paced["ticks"] == 200 and paced["with_sensors"]["ticks"] == 200  # type: ignore[index]


def test_the_sim_bench_times_bare_physics_beside_the_rig_on_the_rigs_own_state() -> None:
    ticks = 3 * SIM_BLOCK_TICKS
    result = run_sim_bench(seconds=ticks / 1000)
    assert result["ticks"] == ticks
    rig, physics = result["steps_per_s"], result["physics_only_steps_per_s"]
    assert 0 < rig < physics  # type: ignore[operator]  # the rig steps the physics and more
    assert result["ratio"] == pytest.approx(rig / physics, rel=0.01)  # type: ignore[operator]
    assert result["tracking_error_mm"]["rms"] < 50  # type: ignore[index]  # the law tracks


def test_the_loops_tick_is_timed_beside_the_bare_tick_and_leaves_no_ring_behind() -> None:
    before = set(os.listdir("/dev/shm"))
    result = measure_loop_tick(blocks=2)
    assert result["ticks"] == 2 * BLOCK_TICKS
    loop, bare = result["loop_tick_us"], result["rig_tick_us"]
    assert 0 < bare["p50"] <= bare["p99"] and 0 < loop["p50"] <= loop["p99"]  # type: ignore[index]
    # The loop does all the bare tick does and more (the sensors, safety, the state record).
    assert result["ratio"] > 1.0  # type: ignore[operator]
    spread = result["ratio_per_block"]
    assert spread["min"] <= result["ratio"] <= spread["max"]  # type: ignore[index]
    assert set(os.listdir("/dev/shm")) <= before  # the loop's rings are unlinked


def test_a_paced_rig_tick_starts_on_each_1_ms_slot() -> None:
    def wall_s(ticks: int) -> float:
        began = time.perf_counter()
        result = _measure(ticks, sensors=False, paced=True)
        assert result["ticks"] == ticks
        return time.perf_counter() - began

    # 300 more ticks take 300 more slots (0.3 s); back to back some 300 × 0.2 ms.
    assert wall_s(400) - wall_s(100) >= 0.25


def test_ratios_are_the_daemons_numbers_over_the_same_runs_references() -> None:
    report = {"work_us": {"p50": 300.0}, "late_fraction": 0.004, "jitter_us": {"p99": 50.0}}
    floor = {"late_fraction": 0.002, "jitter_us_p99": 0.5}
    rig_tick = {
        "tick": {"p50": 120.0},
        "with_sensors": {"tick": {"p50": 200.0}},
        "paced": {"tick": {"p50": 240.0}, "with_sensors": {"tick": {"p50": 375.0}}},
    }
    assert _ratios(report, floor, rig_tick) == {
        "work_p50_over_rig_tick_p50": 2.5,
        "work_p50_over_sensor_rig_tick_p50": 1.5,
        "work_p50_over_paced_rig_tick_p50": 1.25,
        "work_p50_over_paced_sensor_rig_tick_p50": 0.8,
        "late_fraction_over_floor": 2.0,
        "jitter_p99_over_floor": 100.0,
    }
    # A floor with no late tick at all gives no ratio rather than a division by zero.
    quiet = {"late_fraction": 0.0, "jitter_us_p99": 0.5}
    assert _ratios(report, quiet, rig_tick)["late_fraction_over_floor"] is None


def test_the_transport_floor_times_stamped_puts_from_another_process() -> None:
    result = measure_transport_floor(seconds=0.3, payload_bytes=453)
    assert result["payload_bytes"] == 453
    assert result["endpoint"] == "tcp"
    latency, command = result["latency_us"], result["command_floor_us"]
    assert 0 < latency["p50"] <= latency["p99"] <= latency["max"]  # type: ignore[index]
    # Each command also waits for its tick (0 to 1 ms): the same messages, later.
    assert command["count"] == latency["count"]  # type: ignore[index]
    assert command["p50"] > latency["p50"]  # type: ignore[index]
    assert command["max"] < latency["max"] + LOOP_PERIOD_US  # type: ignore[index]
    assert 0.9 <= result["received_fraction"] <= 1.0  # type: ignore[operator]


def test_latency_ratios_are_the_daemons_numbers_over_the_transport_floor() -> None:
    floor = {"latency_us": {"p50": 200.0}, "command_floor_us": {"p99": 1250.0}}
    state = {"p50": 300.0}
    assert latency_ratios(state, {"p99": 2500.0}, floor) == {
        "state_p50_over_floor_p50": 1.5,
        "command_p99_over_floor_p99": 2.0,
    }
    # No twist applied (none timed): no command ratio rather than a crash.
    assert latency_ratios(state, {"p99": None}, floor)["command_p99_over_floor_p99"] is None


def test_the_lone_counter_counts_its_seconds_in_a_process_of_its_own() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "tether.bench.slot_counter", "0.5"],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    report = json.loads(done.stdout)
    assert 450 <= report["slots"] <= 700  # 0.5 s of 1 ms slots (the timer may end it late)
    assert 0 < report["kept"] <= report["slots"]


def test_a_counter_loses_the_slots_a_thread_holding_the_interpreter_lock_takes() -> None:
    counter = SlotCounter()
    thread = threading.Thread(target=counter.run)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.05)  # this thread gives the lock up every 50 ms at most
    try:
        thread.start()
        time.sleep(0.1)
        before = counter.report()
        end = time.perf_counter() + 0.3
        while time.perf_counter() < end:  # pure Python: it holds the lock
            pass
        after = counter.report()
    finally:
        sys.setswitchinterval(interval)
        counter.stop()
        thread.join()
    slots = int(after["slots"]) - int(before["slots"])
    kept = int(after["kept"]) - int(before["kept"])
    assert slots >= 200  # the schedule went on through the 0.3 s (its last count may lag)
    assert kept <= 0.1 * slots  # but woke in time only where it got the lock, some 6 times
