"""What a client sends can never stop the loop: bad payloads, bad values, dead clients."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import zenoh

from controller.client import DaemonNotFoundError, RequestRejectedError, TetherClient
from controller.protocol import tether_pb2 as pb
from controller.protocol.services import SERVICES as SERVICES_OF_THE_CORE
from controller.protocol.wire import encoding_of
from controller.transport import TransportConfig
from sim.plugin.client import SimClient
from sim.plugin.services import SIM_SERVICES
from tests.integration.conftest import (
    put_until_event,
    settle,
    stream_twist,
    wait_event,
    wait_for,
)
from tether.daemon_process import DaemonProcess, free_endpoint

GARBAGE = [b"\xff\xfe\xfd garbage", b"\x0a\xff\xff\xff\xff\x0f", b"", b'{"mode": "hold"}']
TWIST = encoding_of(pb.TwistCommand)
STOP = encoding_of(pb.StopCommand)
#: Every service the sim daemon offers: its request and reply.
SERVICES = SERVICES_OF_THE_CORE | SIM_SERVICES
#: A request's field 15, ``client = "t"``, as bytes: the same in every request message.
NAMED = b"\x7a\x01t"
#: Services that need fields, so a request naming only its client must be rejected.
NEED_FIELDS = {
    "mode": "mode",
    "skill/start": "skill_json",
    "gripper": "action",
    "record/start": "name",
    "record/fetch": "name",
    "sim/demonstrate": "style",
}


def _alive_and_controlling(client: TetherClient, daemon: DaemonProcess) -> None:
    assert daemon.alive
    first = client.state()
    time.sleep(0.05)
    second = client.state()
    assert second.seq > first.seq and second.time_s > first.time_s
    assert second.mode in ("hold", "twist", "skill")


@pytest.mark.parametrize("payload", GARBAGE)
def test_malformed_commands_are_rejected_and_the_loop_keeps_running(
    robot: TetherClient, daemon: DaemonProcess, payload: bytes
) -> None:
    with robot.events() as events:
        event = put_until_event(
            robot,
            events,
            robot.keys.cmd_twist,
            payload,
            lambda e: e.kind == "REJECTED" and e.source == "cmd/twist",
            encoding=TWIST,
        )
        assert event.details["field"] in ("payload", "client", "#1", "#7", "#15")
        robot.session.put(robot.keys.cmd_stop, b"\xff\xfe garbage \x80", encoding=STOP)
        wait_event(events, lambda e: e.kind == "REJECTED" and e.source == "cmd/stop")
    assert robot.state().mode == "hold"  # a garbled stop still stops
    _alive_and_controlling(robot, daemon)


@pytest.mark.parametrize("service", sorted(set(SERVICES) - {"world/reset", "operator/done"}))
def test_malformed_queries_get_an_error_reply_and_the_loop_keeps_running(
    robot: TetherClient, daemon: DaemonProcess, service: str
) -> None:
    request, reply = SERVICES[service]
    encoding = encoding_of(request)
    cases = [
        (b"\xff\xfe\xfd not a request", encoding, "payload"),
        (b"", zenoh.Encoding("zenoh/bytes"), "encoding"),
        (b"", None, "encoding"),
        (b"", encoding_of(pb.TwistCommand), "encoding"),
        (b"", encoding, "client"),  # empty: no client, which a cut loses first
        (NAMED + b"\xc0\x3e\x01", encoding, "#1000"),  # field 1000, unknown to every request
    ]
    with robot.events() as events:
        for payload, given, field in cases:
            with pytest.raises(RequestRejectedError) as refused:
                robot.call_raw(service, payload, given, reply)
            assert refused.value.field == field, (payload, given)
        if service in NEED_FIELDS:
            with pytest.raises(RequestRejectedError) as empty:
                robot.call(service, request(), reply)
            assert empty.value.field == NEED_FIELDS[service]
        wait_event(events, lambda e: e.kind == "REJECTED" and e.source == f"srv/{service}")
    _alive_and_controlling(robot, daemon)


@pytest.mark.parametrize(
    ("twist", "deadline_ms", "field"),
    [
        ([math.nan, 0, 0, 0, 0, 0], 100, "twist[0]"),
        ([0, 0, math.inf, 0, 0, 0], 100, "twist[2]"),
        ([0.0] * 5, 100, "twist"),
        ([2.0, 0, 0, 0, 0, 0], 100, "twist[0:3]"),
        ([0, 0, 0, 0, 0, 9.0], 100, "twist[3:6]"),
        ([0.01, 0, 0, 0, 0, 0], 5000, "deadline_ms"),
        ([0.01, 0, 0, 0, 0, 0], -1, "deadline_ms"),
    ],
)
def test_bad_twists_are_rejected_and_nothing_moves(
    robot: TetherClient, twist: list[float], deadline_ms: float, field: str
) -> None:
    before = settle(robot).position_m
    with robot.events() as events:
        msg = pb.TwistCommand(seq=1, twist=twist, deadline_ms=deadline_ms, client="outsider")
        msg.stamp.FromNanoseconds(time.time_ns())
        event = put_until_event(
            robot,
            events,
            robot.keys.cmd_twist,
            msg.SerializeToString(),
            lambda e: e.kind == "REJECTED" and e.source == "cmd/twist",
            encoding=TWIST,
        )
    assert event.details["field"] == field
    time.sleep(0.1)
    state = robot.state()
    assert state.mode == "hold"
    assert np.linalg.norm(state.position_m - before) < 5e-4


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"skill": {"type": "no_such_skill"}}, "skill.type"),
        (
            {"skill": {"type": "move_to_pose", "params": {"offset_m": [0.0, math.nan, 0.0]}}},
            "skill.params.offset_m[1]",
        ),
        (
            {"skill": {"type": "move_to_pose", "params": {"position_m": [3.0, 0.0, 0.3]}}},
            "skill.params.position_m",
        ),
        (
            {"skill": {"type": "move_to_pose", "params": {"offset_m": [0, 0, 0], "speed": 1}}},
            "skill.params.speed",
        ),
        ({"skill": {"type": "move_to_pose", "timeout_s": -1}}, "skill.timeout_s"),
        (
            {"skill": {"type": "hold_at_pose", "params": {"offset_m": [0.2, 0.0, 0.0]}}},
            "skill.params.offset_m",
        ),
        ({"skill": "move_to_pose"}, "skill_json"),
    ],
)
def test_bad_skills_are_rejected_with_the_field_named(
    robot: TetherClient, fields: dict[str, object], field: str
) -> None:
    before = settle(robot).position_m
    with robot.events() as events:
        with pytest.raises(RequestRejectedError) as rejected:
            request = pb.SkillStartRequest(skill_json=json.dumps(fields["skill"]))
            robot.call("skill/start", request, pb.SkillStartReply)
        wait_event(events, lambda e: e.kind == "REJECTED" and e.source == "srv/skill/start")
    assert rejected.value.field == field
    assert robot.state().mode == "hold"
    assert np.linalg.norm(robot.state().position_m - before) < 5e-4


def test_unknown_services_and_values_are_rejected(robot: TetherClient, sim: SimClient) -> None:
    with pytest.raises(RequestRejectedError, match="no service"):
        robot.call("no/such/service", pb.InfoRequest(), pb.InfoReply)
    with pytest.raises(RequestRejectedError) as bad_mode:
        robot.set_mode("flying")
    assert bad_mode.value.field == "mode"
    with pytest.raises(RequestRejectedError) as bad_width:
        robot.gripper(pb.GripperRequest(action="move", width_m=0.5))
    assert bad_width.value.field == "width_m"
    with pytest.raises(RequestRejectedError) as not_json:
        robot.call("skill/start", pb.SkillStartRequest(skill_json="{"), pb.SkillStartReply)
    assert not_json.value.field == "skill_json"
    with pytest.raises(RequestRejectedError) as bad_scene:
        sim.load_scene("no_such_scene")
    assert bad_scene.value.field == "scene"
    assert sim.scene() == "empty"


def test_a_flood_of_garbage_neither_stalls_the_loop_nor_floods_events(
    robot: TetherClient, daemon: DaemonProcess
) -> None:
    with robot.events() as events:
        publisher = robot.session.declare_publisher(robot.keys.cmd_twist, encoding=TWIST)
        for _ in range(5000):
            publisher.put(b"\xff\xfe\xfd")
        publisher.undeclare()
        time.sleep(0.5)
        rejected = [e for e in events.drain() if e.kind == "REJECTED"]
    assert 1 <= len(rejected) <= 40  # rate-limited per source
    _alive_and_controlling(robot, daemon)
    assert robot.stats().ticks > 0


STREAMER = textwrap.dedent(
    """
    import sys, time
    from controller.client import TetherClient
    from controller.transport import TransportConfig
    client = TetherClient(transport=TransportConfig(connect=(sys.argv[1],)), name="doomed")
    with client.twist_streamer() as streamer:
        print("streaming", flush=True)
        while True:
            streamer.send([0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
            time.sleep(0.005)
    """
)


def test_sigkill_of_a_streaming_client_leaves_the_robot_holding_and_a_new_client_works(
    robot: TetherClient, daemon: DaemonProcess
) -> None:
    doomed = subprocess.Popen(
        [sys.executable, "-c", STREAMER, daemon.endpoint], stdout=subprocess.PIPE, text=True
    )
    try:
        assert doomed.stdout is not None and doomed.stdout.readline().strip() == "streaming"
        wait_for(lambda: robot.state().mode == "twist", 5.0, "the client's twist takes over")
        wait_for(lambda: bool(np.linalg.norm(robot.state().ee_twist[:3]) > 0.01), 5.0, "moving")
        with robot.events() as events:
            doomed.send_signal(signal.SIGKILL)
            doomed.wait(5)
            wait_event(events, lambda e: e.kind == "WATCHDOG", timeout_s=5.0)
    finally:
        if doomed.poll() is None:
            doomed.kill()
    assert robot.state().mode == "hold"
    rest = settle(robot)
    time.sleep(0.2)
    assert np.linalg.norm(robot.state().position_m - rest.position_m) < 5e-4
    # A second client connects and drives the robot.
    with TetherClient(transport=daemon.transport, name="second") as second:
        start = second.state().position_m.copy()
        stream_twist(second, [0.0, 0.02, 0.0, 0.0, 0.0, 0.0], seconds=0.5)
        wait_for(lambda: second.state().mode == "hold", 5.0)
        moved = settle(second).position_m - start
    assert moved[1] > 0.005


def test_a_client_without_a_daemon_gets_a_clear_error() -> None:
    with pytest.raises(DaemonNotFoundError, match="is `tether controller` running"):
        TetherClient(transport=TransportConfig(connect=(free_endpoint(),)), connect_timeout_s=0.5)


def test_replies_are_protobuf_even_for_a_raw_zenoh_query(client: TetherClient) -> None:
    request = pb.InfoRequest(client="raw").SerializeToString()
    replies = list(
        client.session.get(
            client.keys.srv("info"),
            payload=request,
            encoding=encoding_of(pb.InfoRequest),
            timeout=5.0,
        )
    )
    assert len(replies) == 1 and replies[0].ok is not None
    assert replies[0].ok.encoding == encoding_of(pb.InfoReply)
    answer = pb.InfoReply.FromString(replies[0].ok.payload.to_bytes())
    assert answer.robot == "panda" and answer.protocol == "tether.v1"
    assert isinstance(replies[0].ok.key_expr, zenoh.KeyExpr)
    bare = list(client.session.get(client.keys.srv("info"), timeout=5.0))  # no payload at all
    assert len(bare) == 1 and bare[0].err is not None
    assert bare[0].err.encoding == encoding_of(pb.Error)
    assert pb.Error.FromString(bare[0].err.payload.to_bytes()).field == "encoding"


@pytest.mark.parametrize("key", ["srv/skill/*", "srv/**", "srv/re$*", "srv"])
def test_a_wildcard_query_gets_an_error_reply(client: TetherClient, key: str) -> None:
    """An error replied on srv/error did not match a wildcard query such as srv/skill/*, so
    that query got no reply at all."""
    replies = list(client.session.get(f"{client.keys.prefix}/{key}", timeout=5.0))
    assert len(replies) == 1
    error = replies[0].err
    assert error is not None and error.encoding == encoding_of(pb.Error)
    answer = pb.Error.FromString(error.payload.to_bytes())
    assert answer.field == "key" and "not a service key" in answer.reason
