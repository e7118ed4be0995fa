"""A daemon topic knows whether anyone takes its messages as subscribers come and go on
another session; while it has some, from zenoh's matching listener, without asking zenoh
on every tick."""

from __future__ import annotations

import socket

import pytest

from controller.daemon import publishers
from controller.daemon.publishers import Topic
from controller.daemon.recorder import Recordings
from controller.protocol import tether_pb2 as pb
from controller.transport import TransportConfig
from tests.integration.conftest import wait_for

KEY = "tether-test/matching/state"


def _free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def test_a_topic_is_wanted_while_a_remote_subscriber_is_there(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    endpoint = _free_endpoint()
    with (
        TransportConfig(listen=(endpoint,)).open("daemon") as daemon,
        TransportConfig(connect=(endpoint,)).open("client") as client,
    ):
        topic = Topic(daemon, KEY, pb.ArmState, Recordings())
        try:
            assert not topic.wanted and not topic.has_subscribers
            subscriber = client.declare_subscriber(KEY, lambda sample: None)
            wait_for(lambda: topic.has_subscribers, 5.0, "the subscriber seen")
            asked: list[object] = []

            def ask(publisher: object) -> bool:
                asked.append(publisher)
                return False

            with monkeypatch.context() as patch:
                patch.setattr(publishers, "matched", ask)
                wait_for(lambda: topic.wanted, 5.0, "the listener told")  # zenoh answers no
                asked.clear()
                assert all(topic.wanted for _ in range(100)) and asked == []
            subscriber.undeclare()
            wait_for(lambda: not topic.has_subscribers, 5.0, "the subscriber gone")
            assert not topic.wanted
        finally:
            topic.undeclare()
