"""The command watchdog: a stream is good until its deadline, and the hold begins on the
first tick at or after it."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from controller.daemon.watchdog import CommandWatchdog


@given(
    st.integers(1, 500),  # deadline in ticks
    st.floats(0.0, 0.00099),  # arrival offset within a tick [s]
)
def test_the_hold_begins_on_the_first_tick_at_or_after_the_deadline(
    deadline_ticks: int, offset_s: float
) -> None:
    dt = 0.001
    watchdog = CommandWatchdog()
    arrival = 10 * dt + offset_s
    watchdog.accept("a", 7, arrival, deadline_ticks * dt)
    tick = 10
    while True:
        tick += 1
        expiry = watchdog.check(tick * dt)
        if expiry is not None:
            break
    assert expiry.previous_tick_s < expiry.deadline_s <= expiry.tripped_s
    assert 0.0 <= expiry.late_s < dt
    assert expiry.last_seq == 7 and expiry.client == "a"
    assert watchdog.check((tick + 1) * dt) is None  # fires once


def test_a_fresh_command_extends_the_deadline() -> None:
    watchdog = CommandWatchdog()
    watchdog.accept("a", 1, 0.0, 0.1)
    assert watchdog.check(0.05) is None
    watchdog.accept("a", 2, 0.05, 0.1)
    assert watchdog.check(0.12) is None
    assert watchdog.check(0.151) is not None


def test_older_commands_are_refused_in_a_live_stream_but_start_a_new_one_after_expiry() -> None:
    watchdog = CommandWatchdog()
    watchdog.accept("a", 100, 0.0, 0.1)
    assert watchdog.refusal("a", 99, 0.01) == ("seq", "99 is not after 100, the stream's last")
    assert watchdog.refusal("a", 100, 0.01) is not None
    assert watchdog.refusal("a", 101, 0.01) is None
    assert watchdog.check(0.2) is not None
    assert watchdog.refusal("a", 1, 0.2) is None  # a restarted client counts from 1 again


def test_a_live_stream_belongs_to_its_client_whatever_the_others_seq() -> None:
    """A second client cannot take the arm by sending a huge sequence number, nor starve the
    first by sending the largest one (both worked with one counter for all clients)."""
    watchdog = CommandWatchdog()
    watchdog.accept("first", 5, 0.0, 0.1)
    for seq in (10**12, 2**64 - 1):
        field, reason = watchdog.refusal("second", seq, 0.05) or ("", "")
        assert field == "client" and "controlled by first" in reason
    assert watchdog.refusal("first", 6, 0.05) is None
    watchdog.accept("first", 6, 0.05, 0.1)
    assert watchdog.check(0.16) is not None  # first's stream lapses: anyone may start one
    assert watchdog.refusal("second", 1, 0.16) is None


def test_a_watchdog_armed_for_anyone_takes_the_first_client() -> None:
    watchdog = CommandWatchdog()
    watchdog.accept("", 0, 0.0, 0.1)  # twist mode requested, nothing streamed yet
    assert watchdog.refusal("whoever", 1, 0.01) is None


def test_a_disarmed_watchdog_never_fires() -> None:
    watchdog = CommandWatchdog()
    assert watchdog.check(1.0) is None
    watchdog.accept("a", 1, 0.0, 0.01)
    watchdog.disarm()
    assert watchdog.check(1.0) is None
