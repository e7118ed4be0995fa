"""Decoding and checking the streamed commands (``cmd/twist``, ``cmd/stop``), and
``StreamedCommands``, the loop's command source over zenoh subscribers.

Everything a client sends is checked before anything of it is applied: a payload that is not
the message (its encoding, its bytes, a field unknown to this protocol), a missing client name
or stamp, a wrong length, a NaN, a speed above the daemon's limit or a deadline out of range
raises CommandError naming the field, and the loop publishes a REJECTED event instead.
The decoding happens on the I/O side of the daemon; the loop sees ``ports.ReceivedTwist``. The
checks never raise anything else, whatever the values: a command can never count as an
internal error of the loop.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, TypeVar

import numpy as np
import zenoh

from controller.daemon.ports import ReceivedStop, ReceivedTwist, Refusal, TwistTarget
from controller.daemon.requests import CLIENT_NAME
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import WireError, parse

M = TypeVar("M", pb.TwistCommand, pb.StopCommand)

#: Deadline used when a command leaves it 0 [s], and the longest a client may ask for [s].
DEFAULT_DEADLINE_S = 0.100
MAX_DEADLINE_S = 1.0
#: The largest command the loop parses [bytes]: a twist or a stop is well under 200 bytes,
#: and a megabyte one would stall the 1 kHz tick for ~0.1 s just in the parsing.
MAX_COMMAND_BYTES = 4096


class CommandError(WireError):
    """A command was rejected; ``field`` names the offending part."""


def _message(cls: type[M], payload: bytes, encoding: zenoh.Encoding | None) -> M:
    if len(payload) > MAX_COMMAND_BYTES:  # refused before parsing: it may run on the loop
        raise CommandError("payload", f"{len(payload)} bytes; at most {MAX_COMMAND_BYTES}")
    try:
        return parse(cls, payload, encoding)
    except WireError as exc:
        raise CommandError(exc.field, exc.reason) from None


def decode_twist(
    payload: bytes,
    encoding: zenoh.Encoding | None,
    max_linear_m_per_s: float,
    max_angular_rad_per_s: float,
    default_deadline_s: float = DEFAULT_DEADLINE_S,
) -> TwistTarget:
    """Decode and check a ``TwistCommand``; raises CommandError."""
    msg = _message(pb.TwistCommand, payload, encoding)
    if not CLIENT_NAME.fullmatch(msg.client):
        raise CommandError("client", f"{msg.client[:100]!r} is not a name {CLIENT_NAME.pattern}")
    if msg.seq < 1:
        raise CommandError("seq", "must be at least 1 and increase within the stream")
    if not msg.HasField("stamp"):
        raise CommandError("stamp", "missing: the time of sending on the daemon's clock")
    if len(msg.twist) != 6:
        raise CommandError("twist", f"expected 6 values [vx vy vz wx wy wz], got {len(msg.twist)}")
    values = list(msg.twist)
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise CommandError(f"twist[{i}]", f"not finite ({v})")
    # hypot, not a sum of squares: 1e308 squared overflows (a finite value must still be
    # judged, not raise).
    linear = math.hypot(*values[:3])
    angular = math.hypot(*values[3:])
    if linear > max_linear_m_per_s:
        raise CommandError(
            "twist[0:3]", f"speed {linear:.3g} m/s above the limit {max_linear_m_per_s:g} m/s"
        )
    if angular > max_angular_rad_per_s:
        raise CommandError(
            "twist[3:6]",
            f"angular speed {angular:.3g} rad/s above the limit {max_angular_rad_per_s:g} rad/s",
        )
    deadline_ms = msg.deadline_ms
    if not math.isfinite(deadline_ms) or deadline_ms < 0.0 or deadline_ms > MAX_DEADLINE_S * 1e3:
        raise CommandError(
            "deadline_ms", f"{deadline_ms} outside [0, {MAX_DEADLINE_S * 1e3:g}] (0 = default)"
        )
    deadline_s = deadline_ms * 1e-3 if deadline_ms > 0.0 else default_deadline_s
    stamp_ns = msg.stamp.seconds * 1_000_000_000 + msg.stamp.nanos
    return TwistTarget(msg.client, int(msg.seq), np.array(values), deadline_s, stamp_ns)


def decode_stop(payload: bytes, encoding: zenoh.Encoding | None) -> str:
    """The reason of a ``StopCommand``; raises CommandError for a payload that is not one."""
    msg = _message(pb.StopCommand, payload, encoding)
    reason = msg.reason
    if len(reason) > 500:
        raise CommandError("reason", f"{len(reason)} characters; at most 500")
    return reason


class Subscription(Protocol):
    """A pull-mode zenoh subscriber (``try_recv`` returns a sample, with ``payload``,
    ``encoding`` and ``key_expr``, or None)."""

    def try_recv(self) -> Any: ...


class StreamedCommands:
    """The loop's ``ports.CommandSource`` over two pull-mode subscribers: each sample is
    decoded and checked as it is taken.

    Args:
        twist_sub, stop_sub: Subscribers of ``cmd/twist`` (``cmd/twist/*`` with TLS) and
            ``cmd/stop``.
        max_linear_m_per_s, max_angular_rad_per_s: The speed limits a twist is checked by.
        default_deadline_s: A twist's deadline when it leaves it 0 [s].
    """

    def __init__(
        self,
        twist_sub: Subscription,
        stop_sub: Subscription,
        max_linear_m_per_s: float,
        max_angular_rad_per_s: float,
        default_deadline_s: float = DEFAULT_DEADLINE_S,
    ) -> None:
        self._twist_sub, self._stop_sub = twist_sub, stop_sub
        self._limits = (max_linear_m_per_s, max_angular_rad_per_s, default_deadline_s)

    def next_stop(self) -> ReceivedStop | None:
        sample = self._stop_sub.try_recv()
        return None if sample is None else received_stop(sample)

    def next_twist(self) -> ReceivedTwist | None:
        sample = self._twist_sub.try_recv()
        return None if sample is None else received_twist(sample, *self._limits)


def received_stop(sample: Any) -> ReceivedStop:
    """A ``cmd/stop`` zenoh sample, decoded."""
    payload = sample.payload.to_bytes()
    try:
        return ReceivedStop(decode_stop(payload, sample.encoding), None, payload)
    except CommandError as exc:
        return ReceivedStop("", Refusal(exc.field, exc.reason), payload)
    except Exception as exc:  # a bug of ours: the command is refused alone
        return ReceivedStop("", _internal(exc), payload)


def received_twist(
    sample: Any,
    max_linear_m_per_s: float,
    max_angular_rad_per_s: float,
    default_deadline_s: float = DEFAULT_DEADLINE_S,
) -> ReceivedTwist:
    """A ``cmd/twist`` zenoh sample, decoded and checked against the limits."""
    payload = sample.payload.to_bytes()
    sender = str(getattr(sample, "key_expr", "")).rpartition("/")[2]
    limits = (max_linear_m_per_s, max_angular_rad_per_s, default_deadline_s)
    try:
        target = decode_twist(payload, sample.encoding, *limits)
    except CommandError as exc:
        return ReceivedTwist(None, Refusal(exc.field, exc.reason), sender, payload)
    except Exception as exc:  # a bug of ours: the command is refused alone
        return ReceivedTwist(None, _internal(exc), sender, payload)
    return ReceivedTwist(target, None, sender, payload)


def _internal(exc: Exception) -> Refusal:
    return Refusal("payload", f"not applied: internal error {exc!r}")
