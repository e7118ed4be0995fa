"""The command lease without zenoh: one holder at a time, renewed by its commands, given back
on release or after its lapse of silence, held while the holder's skill runs; and the loop
refusing the twists of a client that does not hold it."""

from __future__ import annotations

import pytest

from controller.daemon.lease import CommandLease, LeaseHeldError
from controller.daemon.modes import Mode
from tests.controller.loop_harness import Harness


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def lease(clock: Clock) -> CommandLease:
    return CommandLease(0.5, clock)


def test_a_free_lease_lets_anyone_command_and_holds_nothing(lease: CommandLease) -> None:
    lease.command("alice")
    lease.command("bob")
    assert lease.holder == ""


def test_the_holder_commands_and_the_others_are_refused_by_its_name(
    lease: CommandLease, clock: Clock
) -> None:
    grant = lease.acquire("alice")
    assert (grant.holder, grant.lapse_s, grant.renewed) == ("alice", 0.5, False)
    lease.command("alice")
    clock.now += 0.2
    with pytest.raises(LeaseHeldError, match="controlled by alice") as refused:
        lease.command("bob")
    assert refused.value.field == "client" and refused.value.holder == "alice"
    assert "lapses in 300 ms" in refused.value.reason
    with pytest.raises(LeaseHeldError, match="controlled by alice"):
        lease.acquire("bob")
    assert lease.acquire("alice").renewed


def test_a_release_gives_the_lease_to_whoever_asks_next(lease: CommandLease) -> None:
    lease.acquire("alice")
    assert not lease.release("bob")  # only the holder releases it
    assert lease.holder == "alice"
    assert lease.release("alice")
    assert lease.holder == ""
    lease.command("bob")
    assert not lease.acquire("bob").renewed
    assert lease.holder == "bob"


def test_the_lease_lapses_after_silence_and_each_command_renews_it(
    lease: CommandLease, clock: Clock
) -> None:
    lease.acquire("alice")
    for _ in range(10):  # 10 commands 0.4 s apart: 4 s, held throughout
        clock.now += 0.4
        lease.command("alice")
    assert lease.holder == "alice"
    clock.now += 0.499
    assert lease.holder == "alice"
    clock.now += 0.002
    assert lease.holder == ""
    assert lease.acquire("bob").holder == "bob"


def test_the_holders_running_skill_keeps_the_lease(lease: CommandLease, clock: Clock) -> None:
    lease.acquire("alice")
    running = [True]
    lease.hold_while("alice", lambda: running[0])
    lease.hold_while("bob", lambda: True)  # not the holder: no effect
    clock.now += 5.0
    with pytest.raises(LeaseHeldError):
        lease.command("bob")
    running[0] = False  # the skill ended: the lease lapses a lapse later
    clock.now += 0.4
    assert lease.holder == "alice"
    clock.now += 0.2
    assert lease.holder == ""


def test_a_new_holder_does_not_inherit_the_old_ones_skill(
    lease: CommandLease, clock: Clock
) -> None:
    lease.acquire("alice")
    lease.hold_while("alice", lambda: True)
    assert lease.release("alice")
    lease.acquire("bob")
    clock.now += 0.6
    assert lease.holder == ""


@pytest.mark.parametrize("lapse_s", [0.0, 0.01, 61.0, float("nan")])
def test_a_lapse_out_of_range_is_refused(lapse_s: float) -> None:
    with pytest.raises(ValueError, match="lapse_s"):
        CommandLease(lapse_s)


def test_the_loop_refuses_the_twists_of_a_client_without_the_lease(sim: Harness) -> None:
    sim.loop.lease.acquire("holder")
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1, client="other")
    sim.step()
    assert sim.mode is Mode.HOLD
    (refused,) = sim.events("REJECTED")
    assert refused.details["field"] == "client" and refused.details["client"] == "other"
    assert "controlled by holder" in refused.message
    sim.twist([0.05, 0, 0, 0, 0, 0], seq=1, client="holder")
    sim.step()
    assert sim.mode is Mode.TWIST
    assert sim.loop.lease.release("holder")
