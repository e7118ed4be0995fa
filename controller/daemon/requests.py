"""Checking a service request, each failure with an error that names its field.

``decode_request`` checks the message before a handler sees it: its encoding, version, bytes
and fields (``controller.protocol.wire``), and its ``client``. Every request names its client
in its last field (15), so a request cut short, or an empty or random payload that happens
to parse, is refused rather than run with defaults. The value checks below cover what
protobuf cannot: ranges, finiteness, choices, lengths. Every failure is a RequestError:
nothing of the request is applied.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any, TypeVar

import zenoh
from google.protobuf.message import Message

from controller.protocol.wire import WireError, parse

M = TypeVar("M", bound=Message)
#: Largest request a service reads [bytes].
MAX_REQUEST_BYTES = 1 << 20
#: What a client may call itself.
CLIENT_NAME = re.compile(r"[A-Za-z0-9_-]{1,96}")


class RequestError(ValueError):
    """A request was rejected; nothing of it was applied. ``field`` names the bad part."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}" if field else reason)
        self.field = field
        self.reason = reason


def decode_request(cls: type[M], payload: bytes, encoding: zenoh.Encoding | None) -> M:
    """The checked request of ``payload``; raises RequestError naming what is wrong."""
    if len(payload) > MAX_REQUEST_BYTES:
        raise RequestError("payload", f"{len(payload)} bytes; at most {MAX_REQUEST_BYTES}")
    try:
        request = parse(cls, payload, encoding)
    except WireError as exc:
        raise RequestError(exc.field, exc.reason) from None
    client = getattr(request, "client", "")
    if not client:
        raise RequestError(
            "client",
            "missing: every request names its client (field 15), which a request cut short "
            "loses first",
        )
    if not CLIENT_NAME.fullmatch(client):
        raise RequestError("client", f"{client[:100]!r} is not a name {CLIENT_NAME.pattern}")
    return request


def given(msg: Message, name: str, default: Any) -> Any:
    """The value of the ``optional`` field ``name``, or ``default`` when it is absent."""
    return getattr(msg, name) if msg.HasField(name) else default


def number(value: float, field: str, low: float, high: float, unit: str = "") -> float:
    """``value`` if finite and within [low, high]."""
    if not math.isfinite(value):
        raise RequestError(field, f"not finite ({value})")
    if not low <= value <= high:
        raise RequestError(field, f"{value:g} {unit} outside [{low:g}, {high:g}]".strip())
    return float(value)


def integer(value: int, field: str, low: int, high: int) -> int:
    if not low <= value <= high:
        raise RequestError(field, f"{value} outside [{low}, {high}]")
    return int(value)


def choice(value: str, field: str, choices: Sequence[str]) -> str:
    if value not in choices:
        shown = value[:64] or "empty"
        raise RequestError(field, f"{shown!r} is not one of {', '.join(choices)}")
    return value


def text(value: str, field: str, max_length: int) -> str:
    if len(value) > max_length:
        raise RequestError(field, f"{len(value)} characters; at most {max_length}")
    return value
