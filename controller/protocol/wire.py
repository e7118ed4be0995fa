"""Typed payloads on zenoh: every message says what it is, and a receiver checks before it parses.

Protobuf bytes do not carry their type: a ``Request`` put on ``cmd/twist`` parses as a
``TwistCommand`` (its JSON string reads as packed doubles), and random bytes often parse as an
empty message. So every payload travels with the zenoh encoding
``application/protobuf;<full message name>``, e.g. ``application/protobuf;tether.v1.TwistCommand``,
whose schema names the protocol version too (docs/protocol.md). ``parse`` checks, in order:

1. the encoding is protobuf with the expected schema (a ``tether.v2`` message is refused with
   the version named, anything else with the encoding it had);
2. the bytes parse as that message;
3. no field of it, at any depth, is unknown to this version (what a wrong type, a newer
   client or random bytes leave behind).

Each failure raises ``WireError`` naming the part that was wrong; nothing has been applied.
"""

from __future__ import annotations

from typing import Any, TypeVar

import zenoh
from google.protobuf.message import DecodeError, Message
from google.protobuf.unknown_fields import UnknownFieldSet

#: The protocol this code speaks: the package of every tether message.
PROTOCOL = "tether.v1"
_PROTOBUF = "application/protobuf"
M = TypeVar("M", bound=Message)


class WireError(ValueError):
    """A payload is not the message its key carries; ``field`` names what was wrong."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


_ENCODINGS: dict[str, zenoh.Encoding] = {}


def encoding_of(cls: type[Message]) -> zenoh.Encoding:
    """The zenoh encoding that messages of ``cls`` travel with (made once per type)."""
    name = cls.DESCRIPTOR.full_name
    encoding = _ENCODINGS.get(name)
    if encoding is None:
        encoding = _ENCODINGS[name] = zenoh.Encoding(f"{_PROTOBUF};{name}")
    return encoding


def check_encoding(cls: type[Message], encoding: zenoh.Encoding | None) -> None:
    """Raise WireError unless ``encoding`` is the one of ``cls``."""
    if encoding == encoding_of(cls):
        return
    expected = cls.DESCRIPTOR.full_name
    text = str(encoding) if encoding is not None else ""
    schema = text.partition(";")[2]
    package = expected.rpartition(".")[0]
    if schema.startswith("tether.") and schema.rpartition(".")[0] != package:
        raise WireError(
            "encoding",
            f"protocol {schema.rpartition('.')[0]} is not spoken here ({package} is; "
            f"expected {_PROTOBUF};{expected})",
        )
    raise WireError(
        "encoding", f"{text or 'none'}; expected {_PROTOBUF};{expected} (docs/protocol.md)"
    )


def parse(cls: type[M], payload: bytes, encoding: zenoh.Encoding | None) -> M:
    """The checked message of ``payload``; raises WireError (see the module docstring)."""
    check_encoding(cls, encoding)
    try:
        msg = cls.FromString(payload)
    except (DecodeError, RuntimeError, ValueError) as exc:
        raise WireError("payload", f"not a {cls.DESCRIPTOR.full_name} ({exc})") from None
    unknown = unknown_field(msg)
    if unknown:
        raise WireError(
            unknown, f"unknown to {cls.DESCRIPTOR.full_name}: a wrong type or a newer protocol"
        )
    return msg


def unknown_field(msg: Message, prefix: str = "") -> str:
    """The path of the first field of ``msg`` (nested ones included) that its schema does
    not know, e.g. ``"#1"`` or ``"stamp.#7"``; empty when there is none."""
    unknown = UnknownFieldSet(msg)
    if len(unknown):
        return f"{prefix}#{unknown[0].field_number}"
    children: Any
    for descriptor, value in msg.ListFields():
        kind = descriptor.message_type
        if kind is None:
            continue
        if kind.GetOptions().map_entry:  # a map: only message values can hold unknowns
            if kind.fields_by_name["value"].message_type is None:
                continue
            children = list(value.values())
        else:
            children = value if descriptor.is_repeated else (value,)
        for child in children:
            found = unknown_field(child, f"{prefix}{descriptor.name}.")
            if found:
                return found
    return ""
