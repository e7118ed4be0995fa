"""The loop's own timing statistics, and a pacer for when the arm does not pace the loop.

In sim the physics steps inside ``read_once`` and the sim world paces it to the wall clock
(or not at all, in fast pace); on the Panda ``read_once`` waits for the robot's 1 kHz packet.
Either way the loop measures itself here: the period between tick starts, how late each tick
began against the 1 kHz schedule, how long its work took, and the latency from a client's
twist to the torque that applied it. Recording a tick is a few array stores and allocates
nothing; percentiles are computed on demand from copies, off the loop thread.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: A tick that starts later than this after its slot on the schedule counts as late [s].
LATE_S = 500e-6
#: Lateness beyond this means the clock was resynchronised (a stall): re-anchor the schedule.
RESYNC_S = 0.05


def _percentiles(values: NDArray[np.float64], scale: float) -> dict[str, float | None]:
    if values.size == 0:
        return {"p50": None, "p99": None, "max": None}
    p50, p99 = np.percentile(values, [50, 99])
    return {
        "p50": round(float(p50) * scale, 1),
        "p99": round(float(p99) * scale, 1),
        "max": round(float(values.max()) * scale, 1),
    }


class _Ring:
    """The newest ``capacity`` samples of a float series."""

    def __init__(self, capacity: int) -> None:
        # Filled now, so its pages are resident from the start: memory stays flat later.
        self.values = np.full(capacity, 0.0)
        self.count = 0

    def add(self, value: float) -> None:
        self.values[self.count % self.values.size] = value
        self.count += 1

    def snapshot(self) -> NDArray[np.float64]:
        n = min(self.count, self.values.size)
        return self.values[:n].copy()

    def clear(self) -> None:
        self.count = 0

    def percentiles(self, scale: float) -> dict[str, float | None]:
        """p50, p99 and max of the samples kept, times ``scale``, and how many were added."""
        return _percentiles(self.snapshot(), scale) | {"count": self.count}


@dataclass
class _Anchor:
    wall_s: float
    device_s: float


class LoopTiming:
    """Per-tick timing of the control loop.

    Args:
        period_s: The nominal tick [s].
        paced: Whether ticks follow the wall clock (realtime sim, real robot); lateness is
            only measured then.
        capacity: Samples kept per series for percentiles (the newest).
    """

    def __init__(self, period_s: float = 0.001, paced: bool = True, capacity: int = 1 << 17):
        self.period_s = period_s
        self.paced = paced
        self._periods = _Ring(capacity)
        self._work = _Ring(capacity)
        self._command = _Ring(8192)
        self.reset()

    def reset(self) -> None:
        """Start a new measurement window."""
        self._periods.clear()
        self._work.clear()
        self._command.clear()
        self.ticks = 0
        self.late_ticks = 0
        self.long_periods = 0
        self.resyncs = 0
        self.overruns = 0
        self._last_start = 0.0
        self._anchor: _Anchor | None = None
        self._window_start = time.perf_counter()

    def tick_started(self, wall_s: float, device_s: float) -> None:
        """Record a tick that began at ``wall_s`` (perf_counter) with device time ``device_s``."""
        if self.ticks:
            period = wall_s - self._last_start
            self._periods.add(period)
            if period > self.period_s + LATE_S:
                self.long_periods += 1
        self._last_start = wall_s
        self.ticks += 1
        if not self.paced:
            return
        anchor = self._anchor
        if anchor is None:
            self._anchor = _Anchor(wall_s, device_s)
            return
        late = (wall_s - anchor.wall_s) - (device_s - anchor.device_s)
        if late > LATE_S:
            self.late_ticks += 1
        if late > RESYNC_S or late < -RESYNC_S:
            self.resyncs += 1
            self._anchor = _Anchor(wall_s, device_s)

    def tick_finished(self, wall_s: float) -> None:
        """Record the end of the tick's work (``wall_s`` perf_counter)."""
        if not self.ticks:  # reset in the middle of this tick
            return
        work = wall_s - self._last_start
        self._work.add(work)
        if work > self.period_s:
            self.overruns += 1

    def command_applied(self, latency_s: float) -> None:
        """A client's command reached the arm ``latency_s`` after the client sent it."""
        self._command.add(latency_s)

    def report(self) -> dict[str, object]:
        """Statistics of the current window (called off the loop thread)."""
        periods = self._periods.snapshot()
        work = self._work.snapshot()
        jitter = np.abs(periods - self.period_s) if periods.size else periods
        ticks = max(self.ticks, 1)
        return {
            "ticks": self.ticks,
            "window_s": round(time.perf_counter() - self._window_start, 3),
            "paced": self.paced,
            "period_us": _percentiles(periods, 1e6),
            "jitter_us": _percentiles(jitter, 1e6),
            "late_fraction": round(self.late_ticks / ticks, 6) if self.paced else None,
            "late_ticks": self.late_ticks if self.paced else None,
            "long_periods": self.long_periods,
            "resyncs": self.resyncs,
            "work_us": _percentiles(work, 1e6),
            "overruns": self.overruns,
            "command_latency_us": self._command.percentiles(1e6),
        }


class CommandArrivals:
    """How long after its stamp each twist reached the daemon's subscriber (the I/O process
    of the split layout): the transport's share of ``command_latency_us``. The rest of
    that is the wait for the loop's next tick and the tick's work up to ``write_once``.
    Added to on zenoh's callback thread; reported off it."""

    def __init__(self) -> None:
        self._latencies = _Ring(8192)

    def arrived(self, stamp_ns: int) -> None:
        self._latencies.add((time.time_ns() - stamp_ns) * 1e-9)

    def report(self, reset: bool = False) -> dict[str, float | None]:
        out = self._latencies.percentiles(1e6)
        if reset:
            self._latencies.clear()
        return out


class Pacer:
    """Paces a loop at ``period_s`` on the wall clock when nothing else does (the arm on its
    brakes after a reflex). Sleeps, then spins the last ``spin_s``: sleep alone wakes late on
    a shared VM."""

    def __init__(self, period_s: float = 0.001, spin_s: float = 0.0003) -> None:
        self.period_s = period_s
        self.spin_s = spin_s
        self._next = time.perf_counter() + period_s

    def wait(self) -> None:
        now = time.perf_counter()
        if now - self._next > 0.05:
            self._next = now
        remaining = self._next - now
        if remaining > self.spin_s:
            time.sleep(remaining - self.spin_s)
        while time.perf_counter() < self._next:
            pass
        self._next += self.period_s


#: ``skill`` goes out once per this much device time [ms] while an ECE skill runs: a PFO
#: trial lasts 100 ms, so each trial's direction is seen.
SKILL_PERIOD_MS = 50


class DeviceClockSlots:
    """Instants once per ``period_ms`` of device time.

    Slots on the device clock, not on a tick counter, put the published samples on the
    same instants in every run: a seeded sim episode records the same stamps whenever the
    daemon started (its tick count before the reset does not matter).
    """

    def __init__(self, period_ms: int) -> None:
        self.period_ms = period_ms
        self._slot: int | None = None  # the device-clock slot last taken
        self._last_ms: int | None = None  # the device clock at the last tick [ms]
        self._ticks = 0  # loop ticks since the last slot taken

    def restart(self) -> None:
        """A new world (``ControlLoop.resync``): its clock owes nothing to the old one's, not
        even the ticks since the old one's last slot. Otherwise an old world whose last tick
        came at the very millisecond of the new one's first looks like a clock standing still,
        and that first tick takes a slot off the boundary (a demonstration reset one tick
        after a scene load's recorded a state at 1 ms, now and then)."""
        self._slot = self._last_ms = None
        self._ticks = 0

    def due(self, time_s: float) -> bool:
        """Called once a tick, on every tick: whether this tick's device time takes a slot.
        A caller that skips ticks (while it has nothing to publish) would make a later
        start look like a device that skipped the boundary, and take a slot off it."""
        self._ticks += 1
        time_ms = round(time_s * 1000.0)
        if time_ms == self._last_ms:
            # The device clock stands still (the arm on its brakes): count loop ticks.
            if self._ticks < self.period_ms:
                return False
        else:
            if self._last_ms is not None and time_ms < self._last_ms:
                self._slot = None  # the clock went back (a sim reset): every slot is new
            self._last_ms = time_ms
            slot = time_ms // self.period_ms
            # On the slot boundary; or just after it, when the device skipped that
            # millisecond and the previous slot was taken. A jump (the first sample, a sim
            # reset) waits for the next boundary.
            on_time = time_ms % self.period_ms == 0
            late = self._slot is not None and slot == self._slot + 1
            if slot == self._slot or not (on_time or late):
                return False
            self._slot = slot
        self._ticks = 0
        return True
