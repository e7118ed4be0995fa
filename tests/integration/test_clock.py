"""A client's clock offset: none on the daemon's host, Cristian's estimate elsewhere."""

from __future__ import annotations

from typing import Any

import pytest

import controller.client as client_module
from controller.client import CLOCK_PROBES, TetherClient
from controller.clock import clock_id
from controller.protocol import tether_pb2 as pb
from tether.daemon_process import DaemonProcess


def _counting_time_calls(client: TetherClient, monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    replies: list[Any] = []
    call = client.call

    def counted(service: str, *args: Any, **kwargs: Any) -> Any:
        reply = call(service, *args, **kwargs)
        if service == "time":
            replies.append(reply)
        return reply

    monkeypatch.setattr(client, "call", counted)
    return replies


def test_a_client_on_the_daemon_s_host_shares_its_clock(
    daemon: DaemonProcess, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert clock_id(), "a Linux host has a boot id"
    with TetherClient(transport=daemon.transport, name="clock-here") as client:
        replies = _counting_time_calls(client, monkeypatch)
        assert client.clock_offset_ns() == 0
        assert len(replies) == 1  # one answer names the clock: no estimate to refine
        assert replies[0].clock_id == clock_id()


def test_a_client_with_another_clock_estimates_its_offset(
    daemon: DaemonProcess, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(client_module, "clock_id", lambda: "another-host")
    with TetherClient(transport=daemon.transport, name="clock-elsewhere") as client:
        replies = _counting_time_calls(client, monkeypatch)
        offset = client.clock_offset_ns()
        assert len(replies) == CLOCK_PROBES
        assert all(isinstance(r, pb.TimeReply) for r in replies)
        # One clock in truth, so the estimate is within the round trips (well under 50 ms).
        assert abs(offset) < 50_000_000
