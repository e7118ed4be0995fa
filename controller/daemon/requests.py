"""Checking a service request: the ``Request`` message, then its fields (``payload_json``).

``decode_request`` checks the message as every payload is checked (``controller.protocol.wire``)
and asks for its fields as a JSON object: a request without them is no request (random or cut
bytes often parse as an empty message). Each service reads its fields through ``Fields``, which
raises RequestError naming the field for a missing, mistyped or out-of-range value, and
``finish()`` rejects fields the service does not know, so a typo never passes silently.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import zenoh

from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import WireError, parse

_MISSING = object()
#: Largest request payload a service reads [bytes].
MAX_PAYLOAD_BYTES = 1 << 20


class RequestError(ValueError):
    """A request was rejected; nothing of it was applied. ``field`` names the bad part."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}" if field else reason)
        self.field = field
        self.reason = reason


def decode_request(
    payload: bytes | None, encoding: zenoh.Encoding | None
) -> tuple[str, dict[str, Any]]:
    """(client, fields) of a ``Request`` payload; raises RequestError naming what is wrong."""
    if payload is not None and len(payload) > MAX_PAYLOAD_BYTES:
        raise RequestError("payload", f"{len(payload)} bytes; at most {MAX_PAYLOAD_BYTES}")
    try:
        msg = parse(pb.Request, payload or b"", encoding)
    except WireError as exc:
        raise RequestError(exc.field, exc.reason) from None
    if not msg.payload_json:
        raise RequestError("payload_json", 'missing: the fields as a JSON object ("{}" for none)')
    try:
        fields = json.loads(msg.payload_json)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise RequestError("payload_json", f"not JSON ({exc})") from None
    if not isinstance(fields, dict):
        raise RequestError("payload_json", f"expected a JSON object, got {type(fields).__name__}")
    return msg.client, fields


class Fields:
    """Typed access to a request's fields. ``prefix`` names nested objects in errors."""

    def __init__(self, data: Mapping[str, Any], prefix: str = "") -> None:
        if not isinstance(data, Mapping):
            raise RequestError(
                prefix or "payload", f"expected an object, got {type(data).__name__}"
            )
        self._data = data
        self._prefix = prefix
        self._read: set[str] = set()

    def _name(self, key: str) -> str:
        return f"{self._prefix}.{key}" if self._prefix else key

    def _get(self, key: str, default: Any) -> Any:
        self._read.add(key)
        value = self._data.get(key, _MISSING)
        if value is _MISSING or value is None:
            if default is _MISSING:
                raise RequestError(self._name(key), "missing")
            return default
        return value

    def has(self, key: str) -> bool:
        return self._data.get(key) is not None

    def string(self, key: str, default: Any = _MISSING, max_length: int = 4096) -> Any:
        value = self._get(key, default)
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, str):
            raise RequestError(self._name(key), f"expected a string, got {type(value).__name__}")
        if len(value) > max_length:
            raise RequestError(self._name(key), f"{len(value)} characters; at most {max_length}")
        return value

    def choice(self, key: str, choices: Sequence[str], default: Any = _MISSING) -> Any:
        value = self.string(key, default)
        if value is default and default is not _MISSING:
            return value
        if value not in choices:
            raise RequestError(self._name(key), f"{value!r} is not one of {', '.join(choices)}")
        return value

    def number(
        self, key: str, low: float, high: float, unit: str = "", default: Any = _MISSING
    ) -> Any:
        value = self._get(key, default)
        if value is default and default is not _MISSING:
            return value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise RequestError(self._name(key), f"expected a number, got {type(value).__name__}")
        out = float(value)
        if not math.isfinite(out):
            raise RequestError(self._name(key), f"not finite ({out})")
        if not low <= out <= high:
            raise RequestError(
                self._name(key), f"{out:g} {unit} outside [{low:g}, {high:g}]".strip()
            )
        return out

    def integer(self, key: str, low: int, high: int, default: Any = _MISSING) -> Any:
        value = self._get(key, default)
        if value is default and default is not _MISSING:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            raise RequestError(self._name(key), f"expected an integer, got {value!r}")
        if not low <= value <= high:
            raise RequestError(self._name(key), f"{value} outside [{low}, {high}]")
        return value

    def boolean(self, key: str, default: Any = _MISSING) -> Any:
        value = self._get(key, default)
        if not isinstance(value, bool):
            raise RequestError(self._name(key), f"expected true or false, got {value!r}")
        return value

    def vector(self, key: str, size: int, bound: float = 1e6, default: Any = _MISSING) -> Any:
        """A list of ``size`` finite numbers with |value| <= ``bound``."""
        value = self._get(key, default)
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, list) or len(value) != size:
            raise RequestError(self._name(key), f"expected a list of {size} numbers, got {value!r}")
        out = []
        for i, v in enumerate(value):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise RequestError(f"{self._name(key)}[{i}]", f"not a finite number ({v!r})")
            if abs(v) > bound:
                raise RequestError(
                    f"{self._name(key)}[{i}]", f"{v:g} outside [-{bound:g}, {bound:g}]"
                )
            out.append(float(v))
        return out

    def strings(self, key: str, default: Any = _MISSING, max_items: int = 64) -> Any:
        value = self._get(key, default)
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, list) or len(value) > max_items:
            raise RequestError(self._name(key), f"expected a list of at most {max_items} strings")
        for i, v in enumerate(value):
            if not isinstance(v, str):
                raise RequestError(f"{self._name(key)}[{i}]", f"expected a string, got {v!r}")
        return list(value)

    def mapping(self, key: str, default: Any = _MISSING) -> Any:
        value = self._get(key, default)
        if value is default and default is not _MISSING:
            return value
        if not isinstance(value, dict):
            raise RequestError(self._name(key), f"expected an object, got {type(value).__name__}")
        return value

    def nested(self, key: str, default: Any = _MISSING) -> Fields | None:
        value = self.mapping(key, default)
        return None if value is None else Fields(value, self._name(key))

    def finish(self) -> None:
        """Reject fields that were never read: unknown to this service."""
        unknown = sorted(set(self._data) - self._read)
        if unknown:
            known = ", ".join(sorted(self._read)) or "none"
            raise RequestError(self._name(unknown[0]), f"unknown field; valid: {known}")
