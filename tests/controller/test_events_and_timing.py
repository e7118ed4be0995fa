"""Events (rate-limited rejections) and the loop's timing statistics."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from controller.daemon.events import REJECT_BURST, EventPublisher, Kind
from controller.daemon.loop_process import RingSkill
from controller.daemon.publishers import SkillPublisher, StatePublisher
from controller.daemon.skills.base import LiveState
from controller.daemon.skills.registry import SkillPlan
from controller.daemon.timing import LATE_S, LoopTiming
from controller.ipc import records
from controller.ipc.ring import RecordRing
from controller.protocol import pb
from controller.streams import Event
from drivers.arm import ArmState


def test_rejections_are_rate_limited_and_report_what_was_suppressed() -> None:
    sent: list[bytes] = []
    events = EventPublisher(lambda data, ns: sent.append(data), lambda: 1.5)
    for _ in range(REJECT_BURST + 30):
        events.reject("cmd/twist", "twist[0]", "not finite")
    assert len(sent) == REJECT_BURST
    events.reject("srv/mode", "mode", "bad")  # another source has its own budget
    assert Event.decode(sent[-1]).source == "srv/mode"
    budget = events._budget
    budget._buckets["cmd/twist"] = (5.0, budget._buckets["cmd/twist"][1])  # refilled
    events.reject("cmd/twist", "twist[0]", "not finite")
    last = Event.decode(sent[-1])
    assert last.kind == "REJECTED" and last.details["suppressed_since_last"] == 30
    assert last.time_s == 1.5 and last.details["field"] == "twist[0]"
    events.publish(Kind.INFO, "x", "hello", {"a": np.float64(1.0)})
    assert Event.decode(sent[-1]).details == {"a": 1.0}


def test_timing_counts_late_ticks_against_the_schedule() -> None:
    timing = LoopTiming(period_s=0.001, paced=True)
    wall = 100.0
    for i in range(1000):
        device = i * 0.001
        delay = 0.002 if i == 500 else 0.0  # one tick starts 2 ms late
        timing.tick_started(wall + device + delay, device)
        timing.tick_finished(wall + device + delay + 0.0001)
    report = timing.report()
    assert report["ticks"] == 1000
    assert report["late_ticks"] == 1 and report["late_fraction"] == pytest.approx(0.001)
    assert report["long_periods"] == 1
    assert report["period_us"]["p50"] == pytest.approx(1000.0, abs=0.5)  # type: ignore[index]
    assert report["work_us"]["p50"] == pytest.approx(100.0, abs=0.5)  # type: ignore[index]
    timing.reset()
    assert timing.report()["ticks"] == 0


def test_a_stall_reanchors_the_schedule() -> None:
    timing = LoopTiming(paced=True)
    timing.tick_started(0.0, 0.0)
    timing.tick_started(0.2, 0.001)  # 199 ms late: the clock resynchronised
    timing.tick_started(0.201, 0.002)
    assert timing.resyncs == 1 and timing.late_ticks == 1
    assert LATE_S == 500e-6


def test_unpaced_loops_report_no_lateness() -> None:
    timing = LoopTiming(paced=False)
    timing.tick_started(0.0, 0.0)
    timing.tick_started(5.0, 0.001)
    assert timing.report()["late_fraction"] is None


class _Sink:
    wanted = True

    def __init__(self) -> None:
        self.times_s: list[float] = []

    def put(self, data: bytes, wall_ns: int) -> None:
        msg = pb.ArmState()
        msg.ParseFromString(data)
        self.times_s.append(round(msg.header.time_s, 6))


def _publish_at(publisher: StatePublisher, times_ms: list[int]) -> None:
    zeros = np.zeros(7)
    for ms in times_ms:
        state = ArmState(ms / 1000.0, zeros, zeros, zeros, zeros, zeros, np.eye(4), ())
        publisher.maybe_publish(state, np.zeros(6), np.zeros(6), 0.08, "hold", "", ())


def test_state_decimation_follows_the_device_clock() -> None:
    sink = _Sink()
    publisher = StatePublisher(sink, decimation=10)
    _publish_at(publisher, list(range(3, 35)))  # starts mid-slot: waits for the boundary
    assert sink.times_s == [0.01, 0.02, 0.03]
    _publish_at(publisher, [39, 41, 45, 50])  # ms 40 skipped by the device: 41 stands in
    assert sink.times_s[3:] == [0.041, 0.05]
    _publish_at(publisher, list(range(1, 21)))  # a sim reset: the same stamps as before
    assert sink.times_s[5:] == [0.01, 0.02]
    _publish_at(publisher, [20] * 25)  # the clock stands still (brakes): every 10th tick
    assert sink.times_s[7:] == [0.02, 0.02]


def test_a_reset_soon_after_a_reset_publishes_its_first_slot() -> None:
    """The new world's clock can come back to the very slot the old one last took (a
    demonstration's reset 15 ms after a scene load's): it is taken again."""
    sink = _Sink()
    publisher = StatePublisher(sink, decimation=10)
    _publish_at(publisher, list(range(1, 16)))
    _publish_at(publisher, list(range(1, 12)))
    assert sink.times_s == [0.01, 0.01]


def test_a_new_world_one_tick_after_a_reset_waits_for_its_first_boundary() -> None:
    """A scene load's world ticked once (to 1 ms) before a demonstration's reset: the new
    world's first tick, at the same millisecond, is no clock standing still but a new world,
    which waits for its first boundary, as every new world does."""
    sink = _Sink()
    publisher = StatePublisher(sink, decimation=10)
    _publish_at(publisher, list(range(1, 20)))  # nine ticks after its last slot
    publisher.new_world()
    _publish_at(publisher, [1])
    publisher.new_world()
    _publish_at(publisher, list(range(1, 12)))
    assert sink.times_s == [0.01, 0.01]


class _LivePlan:
    """A running skill plan as the skill publisher sees it."""

    id, type_name = "live", "hybrid_automaton"

    class skill:  # noqa: N801  # the plan's attribute
        @staticmethod
        def live() -> LiveState:
            zero = np.zeros(3)
            return LiveState(1, zero, zero, zero, np.zeros((0, 3)), 0)


@pytest.mark.parametrize("layout", ["one", "split"])
def test_a_skill_started_just_before_a_slot_waits_for_it(layout: str) -> None:
    """The skill stream's slots run on every tick, a skill or not: a skill that starts
    41 ms into the slot after the last one taken (by a skill before it) is first published
    at the next boundary, 50 ms before the one after, not 9 ms. In one process the
    publisher takes the slots; split, the loop process' ring writer."""
    sink = _SkillSink()
    ring = RecordRing.create(records.SKILL, 64)
    publisher = SkillPublisher(sink) if layout == "one" else RingSkill(ring)
    plan = cast(SkillPlan, _LivePlan())
    for ms in range(1, 1000):
        running = ms <= 100 or ms >= 191  # one skill to 100 ms, the next from 191 ms
        publisher.maybe_publish(ms / 1000.0, plan if running else None)
    out = np.zeros(64, records.SKILL)
    count = ring.reader(from_start=True).read(out).count
    times_s = sink.times_s or out["time_s"][:count].tolist()
    ring.close()
    ring.unlink()
    assert np.all(np.diff(times_s[2:]) == pytest.approx(0.05))
    assert times_s[:3] == pytest.approx([0.05, 0.1, 0.2])


class _SkillSink:
    wanted = True

    def __init__(self) -> None:
        self.times_s: list[float] = []

    def put(self, data: bytes, log_ns: int) -> None:
        self.times_s.append(pb.SkillState.FromString(data).header.time_s)
