"""Decoding and checking the streamed commands (``cmd/twist``, ``cmd/stop``).

Everything a client sends is checked before anything of it is applied: a payload that is not
the message (its encoding, its bytes, a field unknown to this protocol), a missing client name
or stamp, a wrong length, a NaN, a speed above the daemon's limit or a deadline out of range
raises CommandError naming the field, and the loop publishes a REJECTED event instead. The
checks never raise anything else, whatever the values: a command can never count as an
internal error of the loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import zenoh
from numpy.typing import NDArray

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


@dataclass(frozen=True, slots=True)
class TwistTarget:
    """A checked twist command.

    Attributes:
        client: Who streams it.
        seq: The client's sequence number (>= 1).
        twist: (6,) [m/s, rad/s] in the base frame.
        deadline_s: How long it stays good after its stamp [s].
        stamp_ns: Time of sending on the daemon's wall clock [ns].
    """

    client: str
    seq: int
    twist: NDArray[np.float64]
    deadline_s: float
    stamp_ns: int


def _message(cls: type[M], payload: bytes, encoding: zenoh.Encoding | None) -> M:
    if len(payload) > MAX_COMMAND_BYTES:  # refused before parsing: this runs on the loop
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
