"""Checking streamed commands and service requests before anything is applied."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
import zenoh

from controller.daemon.commands import CommandError, decode_stop, decode_twist
from controller.daemon.requests import (
    MAX_REQUEST_BYTES,
    RequestError,
    choice,
    decode_request,
    given,
    integer,
    number,
    text,
)
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import encoding_of

TWIST = encoding_of(pb.TwistCommand)
STOP = encoding_of(pb.StopCommand)
MODE = encoding_of(pb.ModeRequest)


def _twist(twist: list[float], deadline_ms: float = 0.0, seq: int = 3, client: str = "me") -> bytes:
    msg = pb.TwistCommand(seq=seq, twist=twist, deadline_ms=deadline_ms, client=client)
    msg.stamp.FromNanoseconds(123_456_789_000)
    return msg.SerializeToString()


def test_a_good_twist_decodes_with_its_client_deadline_and_stamp() -> None:
    target = decode_twist(_twist([0.1, 0, 0, 0, 0, 0.2], 50.0), TWIST, 0.5, 1.0)
    assert target.client == "me" and target.seq == 3
    assert np.array_equal(target.twist, [0.1, 0, 0, 0, 0, 0.2])
    assert target.deadline_s == pytest.approx(0.05)
    assert target.stamp_ns == 123_456_789_000
    assert decode_twist(_twist([0.0] * 6), TWIST, 0.5, 1.0, 0.1).deadline_s == 0.1  # 0: default


def test_a_huge_finite_twist_is_rejected_not_raised() -> None:
    """1e308 passed the finiteness check, and squaring it raised OverflowError outside the
    command checks: 20 of them in a second ended the daemon's loop."""
    for value in (1e308, -1e308, 1e200):
        with pytest.raises(CommandError) as error:
            decode_twist(_twist([value, value, 0, 0, 0, 0]), TWIST, 0.5, 1.0)
        assert error.value.field == "twist[0:3]"
        with pytest.raises(CommandError) as error:
            decode_twist(_twist([0, 0, 0, 0, 0, value]), TWIST, 0.5, 1.0)
        assert error.value.field == "twist[3:6]"


def test_a_request_put_on_cmd_twist_is_not_a_twist() -> None:
    """A request whose second field is a 48-byte string parses as six packed doubles of a
    TwistCommand: its type is checked by the encoding, and by the fields it does not know."""
    request = pb.RecordStartRequest(name="abc", topics=["x" * 48]).SerializeToString()
    with pytest.raises(CommandError) as by_encoding:
        decode_twist(request, encoding_of(pb.RecordStartRequest), 0.5, 1.0)
    assert by_encoding.value.field == "encoding" and "RecordStartRequest" in str(by_encoding.value)
    with pytest.raises(CommandError) as by_fields:
        decode_twist(request, TWIST, 0.5, 1.0)  # even when it lies about its type
    assert by_fields.value.field == "#1"


@pytest.mark.parametrize(
    ("encoding", "reason"),
    [
        (None, "none"),
        (zenoh.Encoding("zenoh/bytes"), "zenoh/bytes"),
        (zenoh.Encoding("application/protobuf;tether.v2.TwistCommand"), "tether.v2 is not"),
        (zenoh.Encoding("application/json"), "application/json"),
    ],
)
def test_a_payload_with_another_encoding_is_named(
    encoding: zenoh.Encoding | None, reason: str
) -> None:
    with pytest.raises(CommandError, match=reason) as error:
        decode_twist(_twist([0.0] * 6), encoding, 0.5, 1.0)
    assert error.value.field == "encoding"


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b"\xff\xff\xff", "payload"),
        (_twist([0.0] * 5), "twist"),
        (_twist([0.0] * 7), "twist"),
        (_twist([0, math.nan, 0, 0, 0, 0]), "twist[1]"),
        (_twist([0, 0, 0, 0, -math.inf, 0]), "twist[4]"),
        (_twist([0.4, 0.4, 0, 0, 0, 0]), "twist[0:3]"),
        (_twist([0, 0, 0, 0, 0, 1.1]), "twist[3:6]"),
        (_twist([0.0] * 6, -1.0), "deadline_ms"),
        (_twist([0.0] * 6, 1001.0), "deadline_ms"),
        (_twist([0.0] * 6, math.nan), "deadline_ms"),
        (_twist([0.0] * 6, seq=0), "seq"),
        (_twist([0.0] * 6, client=""), "client"),
        (_twist([0.0] * 6, client="a b"), "client"),
        (pb.TwistCommand(seq=1, twist=[0.0] * 6, client="me").SerializeToString(), "stamp"),
        (_twist([0.0] * 6) + b"\x78\x01", "#15"),
    ],
)
def test_bad_twists_name_their_field(payload: bytes, field: str) -> None:
    with pytest.raises(CommandError) as error:
        decode_twist(payload, TWIST, 0.5, 1.0)
    assert error.value.field == field


def test_stop_reasons_decode_and_garbage_is_named() -> None:
    assert decode_stop(pb.StopCommand(reason="done").SerializeToString(), STOP) == "done"
    assert decode_stop(b"", STOP) == ""
    with pytest.raises(CommandError, match="payload"):
        decode_stop(b"\xff\xfe", STOP)
    with pytest.raises(CommandError, match="reason"):
        decode_stop(pb.StopCommand(reason="x" * 501).SerializeToString(), STOP)
    with pytest.raises(CommandError, match="encoding"):
        decode_stop(b"", TWIST)


def _mode(mode: str = "hold", client: str = "me") -> bytes:
    return pb.ModeRequest(mode=mode, client=client).SerializeToString()


def test_requests_decode_to_their_message() -> None:
    request = decode_request(pb.ModeRequest, _mode(), MODE)
    assert request.mode == "hold" and request.client == "me"
    for payload, encoding, field in [
        (b"\xff\xfe", MODE, "payload"),
        (_mode(), TWIST, "encoding"),
        (_mode(), None, "encoding"),
        (_mode(), zenoh.Encoding("application/protobuf;tether.v2.ModeRequest"), "encoding"),
        (_mode() + b"\x90\x01\x01", MODE, "#18"),
        (_mode(client="two words"), MODE, "client"),
        (b"x" * (MAX_REQUEST_BYTES + 1), MODE, "payload"),
    ]:
        with pytest.raises(RequestError) as error:
            decode_request(pb.ModeRequest, payload, encoding)
        assert error.value.field == field


def test_an_empty_or_cut_request_is_no_request() -> None:
    """Random, truncated or empty payloads parsed as valid empty requests, and services with
    only optional fields ran on them (world resets, F/T re-tares, stops). A request names its
    client in its last field, which a cut loses first."""
    whole = pb.StopRequest(reason="enough", client="me").SerializeToString()
    for cut in range(len(whole)):
        with pytest.raises(RequestError):
            decode_request(pb.StopRequest, whole[:cut], encoding_of(pb.StopRequest))
    assert decode_request(pb.StopRequest, whole, encoding_of(pb.StopRequest)).reason == "enough"


def test_values_are_checked_with_their_field_named() -> None:
    assert number(0.04, "width_m", 0.0, 0.08, "m") == 0.04
    assert integer(3, "samples", 1, 10) == 3
    assert choice("hold", "mode", ["hold", "idle"]) == "hold"
    assert given(pb.SkillStatusRequest(), "id", "last") == "last"
    assert given(pb.SkillStatusRequest(id=""), "id", "last") == ""  # given, though empty
    bad: list[tuple[Callable[[], object], str]] = [
        (lambda: number(2.0, "x", 0, 1), "x"),
        (lambda: number(math.nan, "x", 0, 1), "x"),
        (lambda: integer(11, "n", 0, 10), "n"),
        (lambda: choice("z", "mode", ["a"]), "mode"),
        (lambda: text("x" * 501, "reason", 500), "reason"),
    ]
    for check, field in bad:
        with pytest.raises(RequestError) as error:
            check()
        assert error.value.field == field
