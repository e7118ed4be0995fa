"""What a client streams can never end the loop, be applied late, or take the arm from
another client: the loop in-process, with a wall clock the test moves."""

from __future__ import annotations

import numpy as np
import pytest

from controller.daemon import commands as commands_module
from controller.daemon.modes import Mode
from controller.protocol import tether_pb2 as pb
from tests.controller.loop_harness import Harness

BURST = 25  # more than MAX_INTERNAL_ERRORS within a second


def _run_ticks(sim: Harness, ticks: int) -> None:
    """``ControlLoop.run`` (which counts internal errors and ends on a burst) for ``ticks``."""
    end = sim.loop.now_s + ticks * 0.001
    sim.loop.at_time(end, lambda loop: loop.request_stop())
    sim.loop.run()


def test_a_burst_of_huge_twists_is_rejected_and_never_ends_the_loop(sim: Harness) -> None:
    for seq in range(1, BURST + 1):
        sim.twist([1e308, 0.0, 0.0, 0.0, 0.0, 0.0], seq=seq)
    _run_ticks(sim, 50)  # used to raise OverflowError after 20 internal errors
    rejected = sim.events("REJECTED")
    assert len(rejected) == 20 and {e.details["field"] for e in rejected} == {"twist[0:3]"}
    assert not [e for e in sim.events("SAFETY_STOP") if "internal" in e.message]


def test_a_command_that_meets_a_bug_of_ours_is_rejected_alone(
    sim: Harness, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Even an exception the checks did not foresee is the command's rejection, not one of
    the loop's internal errors that end it in a burst."""

    def broken(*args: object, **kwargs: object) -> None:
        raise ArithmeticError("a bug in decoding")

    monkeypatch.setattr(commands_module, "decode_twist", broken)
    for seq in range(1, BURST + 1):
        sim.twist([0.01, 0, 0, 0, 0, 0], seq=seq)
    _run_ticks(sim, 50)  # returns: it ended because it was asked to, not on the burst
    rejected = sim.events("REJECTED")
    assert rejected and all("internal error" in e.details["reason"] for e in rejected)
    assert not [e for e in sim.events("SAFETY_STOP") if "internal" in e.message]


def test_a_twist_that_waited_past_its_deadline_is_rejected_not_applied(sim: Harness) -> None:
    """After a 2 s stall (SIGSTOP of the daemon, a frozen network), the queued twists used to
    be applied as fresh: the deadline counted from their arrival."""
    start = sim.last_state().position_m.copy()
    sent = sim.wall.now_ns
    sim.wall.now_ns += 2_000_000_000
    for seq in range(1, 9):
        sim.twist([0.05, 0, 0, 0, 0, 0], seq=seq, sent_ns=sent + seq * 10_000_000)
    sim.step(100)
    assert sim.mode is Mode.HOLD
    rejected = sim.events("REJECTED")
    assert len(rejected) == 8 and {e.details["field"] for e in rejected} == {"stamp"}
    assert "too late" in rejected[0].message
    assert np.linalg.norm(sim.last_state().position_m - start) < 1e-4


def test_the_deadline_counts_from_the_stamp(sim: Harness) -> None:
    sent = sim.wall.now_ns
    sim.wall.now_ns += 15_000_000  # it arrives 15 ms after it was sent
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1, deadline_ms=20, sent_ns=sent)
    sim.step()
    assert sim.mode is Mode.TWIST
    received = sim.last_state().time_s
    ticks = sim.step_until(lambda: sim.mode is Mode.HOLD)
    (event,) = sim.events("WATCHDOG")
    assert event.details["deadline_s"] == pytest.approx(received + 0.005)
    assert ticks in (4, 5)


def test_a_stamp_ahead_of_the_daemons_clock_is_rejected(sim: Harness) -> None:
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1, sent_ns=sim.wall.now_ns + 200_000_000)
    sim.step()
    assert sim.mode is Mode.HOLD
    (event,) = sim.events("REJECTED")
    assert event.details["field"] == "stamp" and "ahead" in event.message


@pytest.mark.parametrize("seq", [10**12, 2**64 - 1])
def test_a_second_client_cannot_take_a_live_stream_by_its_seq(sim: Harness, seq: int) -> None:
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1, client="first")
    sim.step()
    sim.twist([0.0, 0.05, 0, 0, 0, 0], seq=seq, client="second")
    for n in range(2, 40):
        sim.twist([0.05, 0, 0, 0, 0, 0], seq=n, client="first")
        sim.step()
    twist = sim.last_state().ee_twist
    assert twist[0] > 0.01 and abs(twist[1]) < 0.005  # first still drives
    (refused,) = sim.events("REJECTED")
    assert refused.details["field"] == "client" and refused.details["client"] == "second"
    assert "controlled by first" in refused.message
    # Once first's stream lapses, second starts its own, and the change is announced.
    sim.step_until(lambda: sim.mode is Mode.HOLD)
    sim.twist([0.0, 0.05, 0, 0, 0, 0], seq=1, client="second")
    sim.step()
    assert sim.mode is Mode.TWIST
    assert "twist from second" in sim.events("MODE_CHANGED")[-1].message


def test_a_repeated_seq_is_rejected_with_an_event(sim: Harness) -> None:
    """A client that left seq at 0 got one twist per deadline window, without a word."""
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=0)
    sim.step()
    assert sim.mode is Mode.HOLD
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=5)
    sim.step()
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=5)
    sim.step()
    fields = [e.details["field"] for e in sim.events("REJECTED")]
    assert fields == ["seq", "seq"]


def test_a_twist_with_the_wrong_encoding_is_rejected(sim: Harness) -> None:
    """A request published on cmd/twist decoded as a twist and moved the arm."""
    request = pb.RecordStartRequest(name="abc", topics=["x" * 48]).SerializeToString()
    sim.twists.push(request, None)
    sim.twists.push(request)  # claims to be a twist: its fields give it away
    sim.step(20)
    assert sim.mode is Mode.HOLD
    assert [e.details["field"] for e in sim.events("REJECTED")] == ["encoding", "#1"]
