"""Every wire decoder, fuzzed: what arrives on ``cmd/*`` and ``srv/*`` either decodes into a
checked value or is refused with the decoder's own error naming the field (docs/protocol.md,
"Messages and their encodings"); never another exception.

Payloads: random bytes, valid messages cut short or with bytes flipped, messages of another
type, extreme floats (NaN, inf, 1e308, -0.0) in every field, huge repeated fields; encodings:
right, missing, another message's, another protocol version's, random text.
"""

from __future__ import annotations

import math

import pytest
import zenoh
from google.protobuf.message import Message
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controller.daemon.commands import (
    MAX_DEADLINE_S,
    CommandError,
    decode_stop,
    decode_twist,
)
from controller.daemon.requests import CLIENT_NAME, RequestError, decode_request
from controller.protocol import tether_pb2 as pb
from controller.protocol.services import SERVICES
from controller.protocol.wire import WireError, encoding_of, parse
from sim.plugin.services import SIM_SERVICES
from tests.fuzz.strategies import ALL_MESSAGES, FLOATS, fill, huge, payloads, wrong_encodings

FUZZ = settings(
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
#: Every service the sim daemon answers: its request message.
REQUESTS: dict[str, type[Message]] = {
    name: request for name, (request, _) in (SERVICES | SIM_SERVICES).items()
}
MAX_LINEAR, MAX_ANGULAR = 0.5, 1.5


def _named(error: WireError | RequestError) -> None:
    """A refusal names what was wrong: a field and a reason."""
    assert error.field, error
    assert error.reason, error
    assert str(error)


@st.composite
def twists(draw: st.DrawFn) -> tuple[bytes, zenoh.Encoding | None]:
    """Mostly well-formed twists with fuzzed values, then any payload."""
    if draw(st.booleans()):
        msg = pb.TwistCommand(
            client=draw(st.sampled_from(["fuzz", "", "a b", "x" * 97])),
            seq=draw(st.sampled_from([0, 1, 2**64 - 1])),
            twist=draw(st.lists(FLOATS, min_size=5, max_size=7)),
            deadline_ms=draw(FLOATS),
        )
        if draw(st.booleans()):
            msg.stamp.seconds = draw(st.integers(-(2**63), 2**63 - 1))
            msg.stamp.nanos = draw(st.integers(-(2**31), 2**31 - 1))
        return msg.SerializeToString(), encoding_of(pb.TwistCommand)
    return draw(payloads(pb.TwistCommand)), draw(wrong_encodings(pb.TwistCommand))


@FUZZ
@given(twists())
def test_a_twist_decodes_checked_or_is_refused_naming_the_field(
    case: tuple[bytes, zenoh.Encoding | None],
) -> None:
    payload, encoding = case
    try:
        target = decode_twist(payload, encoding, MAX_LINEAR, MAX_ANGULAR)
    except CommandError as error:
        _named(error)
        return
    assert CLIENT_NAME.fullmatch(target.client) and target.seq >= 1
    assert target.twist.shape == (6,) and all(math.isfinite(v) for v in target.twist)
    assert math.hypot(*target.twist[:3]) <= MAX_LINEAR
    assert math.hypot(*target.twist[3:]) <= MAX_ANGULAR
    assert 0.0 < target.deadline_s <= MAX_DEADLINE_S


@FUZZ
@given(payloads(pb.StopCommand), wrong_encodings(pb.StopCommand))
def test_a_stop_decodes_or_is_refused_naming_the_field(
    payload: bytes, encoding: zenoh.Encoding | None
) -> None:
    try:
        reason = decode_stop(payload, encoding)
    except CommandError as error:
        _named(error)
        return
    assert isinstance(reason, str) and len(reason) <= 500


@pytest.mark.parametrize("service", sorted(REQUESTS))
@settings(FUZZ, max_examples=150)
@given(data=st.data())
def test_every_request_decodes_checked_or_is_refused_naming_the_field(
    service: str, data: st.DataObject
) -> None:
    cls = REQUESTS[service]
    payload = data.draw(payloads(cls), "payload")
    encoding = data.draw(wrong_encodings(cls), "encoding")
    try:
        request = decode_request(cls, payload, encoding)
    except RequestError as error:
        _named(error)
        return
    assert isinstance(request, cls)
    assert CLIENT_NAME.fullmatch(request.client)  # type: ignore[attr-defined]


@pytest.mark.parametrize("cls", ALL_MESSAGES, ids=lambda c: c.DESCRIPTOR.name)
@settings(FUZZ, max_examples=60)
@given(data=st.data())
def test_every_message_parses_or_is_refused_naming_the_part(
    cls: type[Message], data: st.DataObject
) -> None:
    """``wire.parse`` is what the client reads the daemon's replies and topics with, too."""
    payload = data.draw(payloads(cls), "payload")
    encoding = data.draw(wrong_encodings(cls), "encoding")
    try:
        msg = parse(cls, payload, encoding)
    except WireError as error:
        _named(error)
        return
    assert isinstance(msg, cls)


@FUZZ
@given(st.sampled_from(ALL_MESSAGES).flatmap(fill))
def test_a_message_of_ours_round_trips_whatever_its_values(msg: Message) -> None:
    """Extreme values survive the wire as they were (NaN stays NaN): what a decoder judges is
    what the client sent."""
    again = parse(type(msg), msg.SerializeToString(), encoding_of(type(msg)))
    assert again.SerializeToString(deterministic=True) == msg.SerializeToString(deterministic=True)


@pytest.mark.parametrize("kind", ["twist", "stop"])
def test_a_huge_command_is_refused_before_it_is_parsed(kind: str) -> None:
    with pytest.raises(CommandError) as refused:
        if kind == "twist":
            payload = huge(pb.TwistCommand, (1 << 20) // 8 + 1)  # 131 073 doubles: 1 MiB
            decode_twist(payload, encoding_of(pb.TwistCommand), MAX_LINEAR, MAX_ANGULAR)
        else:
            decode_stop(huge(pb.StopCommand, 1 << 20), encoding_of(pb.StopCommand))
    assert refused.value.field == "payload"
