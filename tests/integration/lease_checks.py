"""The command lease, seen from two authorised clients (docs/protocol.md, "The command
lease"): shared by the loopback tests and the TLS ones, where each name is a certificate's."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

from controller.client import RequestRejectedError, TetherClient
from tests.integration.conftest import stream_twist, wait_event


def refused_by(call: Callable[[], Any], holder: str) -> RequestRejectedError:
    """``call`` is refused because ``holder`` controls the arm."""
    with pytest.raises(RequestRejectedError) as refused:
        call()
    assert refused.value.field == "client", refused.value
    assert f"controlled by {holder}" in refused.value.error, refused.value
    return refused.value


def check_the_lease(holder: TetherClient, other: TetherClient) -> None:
    """While ``holder`` holds the lease, ``other`` (authorised) is refused "controlled by
    NAME" for every command, but its stop works; after the release ``other`` gets control,
    and after ``other``'s lease lapses ``holder`` gets it back."""
    with holder.control() as grant:  # renewed in the background while the block runs
        assert grant.holder == holder.name
        assert holder.info().control_holder == holder.name
        refused_by(other.acquire_control, holder.name)
        refused_by(lambda: other.set_mode("teach"), holder.name)
        refused_by(lambda: other.start_skill({"type": "hold_at_pose"}), holder.name)
        refused_by(lambda: other.gripper_move(0.05), holder.name)
        assert not other.release_control()  # only the holder gives it back
        with other.events() as events:
            stream_twist(other, [0.0, 0.03, 0.0, 0.0, 0.0, 0.0], seconds=0.3)
            rejected = wait_event(
                events,
                lambda e: (
                    e.kind == "REJECTED"
                    and e.source == "cmd/twist"
                    and e.details.get("client") == other.name
                ),
            )
        assert rejected.details["field"] == "client"
        assert f"controlled by {holder.name}" in rejected.message
        assert holder.state().mode == "hold"  # none of other's twists moved the arm
        # A stop from the other client works while the lease is held.
        skill = holder.start_skill({"type": "hold_at_pose", "id": "leased-hold"})
        assert holder.state().mode == "skill"
        assert other.stop_confirmed("anyone may stop") == "hold"
        assert holder.skill_status(skill).status == "aborted"
        refused_by(other.acquire_control, holder.name)  # the stop took nothing from it
    # Released: the other client takes control, and the first is refused in turn.
    assert holder.info().control_holder == ""
    assert other.acquire_control().holder == other.name
    refused_by(lambda: holder.set_mode("hold"), other.name)
    # The other client goes silent: its lease lapses, and the first takes control again.
    lapse_s = other.info().lease_lapse_ms * 1e-3
    time.sleep(lapse_s + 0.2)
    assert holder.info().control_holder == ""
    grant = holder.acquire_control()
    assert grant.holder == holder.name and not grant.renewed
    assert holder.set_mode("hold") == "hold"
    assert holder.release_control()
