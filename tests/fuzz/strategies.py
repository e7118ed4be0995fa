"""Hypothesis strategies shared by the fuzz tests: protobuf messages filled field by field from
their descriptors, payloads derived from them (cut, flipped, of another type, huge), wrong
encodings, and documents mutated from valid ones.

``tether bench fuzz`` sends payloads of the same kinds to a running daemon, drawn with plain
``random`` (hypothesis is a test dependency only); the message list and ``huge`` are its."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

import zenoh
from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message
from hypothesis import strategies as st

from controller.protocol.wire import encoding_of
from tether.bench.fuzz import ALL_MESSAGES, INT_RANGES, huge

#: Floats a decoder must judge, not trip over.
EXTREME = [
    math.nan,
    -math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    1.7976931348623157e308,
    5e-324,
    -0.0,
    0.0,
    1.0,
]
EXTREME_FLOATS = st.sampled_from(EXTREME)
FLOATS = st.one_of(EXTREME_FLOATS, st.floats(allow_nan=True, allow_infinity=True))
FLOATS32 = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 3.4e38, -0.0, 0.0]),
    st.floats(width=32, allow_nan=True, allow_infinity=True),
)
#: Text a field may hold: names that pass, near misses, long and odd strings.
TEXT = st.one_of(
    st.sampled_from(["", "t", "pytest", "a b", "../x", "x" * 97, "demo.mcap", "hold", "-"]),
    st.text(max_size=40),
    st.text(alphabet="abc-_.", min_size=90, max_size=600),
)


def _scalar(field: Any) -> st.SearchStrategy[Any]:
    kind = field.type
    if kind == FieldDescriptor.TYPE_DOUBLE:
        return FLOATS
    if kind == FieldDescriptor.TYPE_FLOAT:
        return FLOATS32
    if kind == FieldDescriptor.TYPE_BOOL:
        return st.booleans()
    if kind == FieldDescriptor.TYPE_STRING:
        return TEXT
    if kind == FieldDescriptor.TYPE_BYTES:
        return st.binary(max_size=64)
    low, high = INT_RANGES[kind]
    edges = st.sampled_from(sorted({low, high, -1 if low < 0 else 0, 0, 1}))
    return st.one_of(edges, st.integers(low, high))


@st.composite
def fill(draw: st.DrawFn, cls: type[Message], depth: int = 0) -> Message:
    """A message of ``cls`` with a random subset of its fields set to random values."""
    msg = cls()
    _fill(draw, msg, depth)
    return msg


def _fill(draw: st.DrawFn, msg: Message, depth: int) -> None:
    for field in msg.DESCRIPTOR.fields:
        if not draw(st.booleans()):
            continue
        kind = field.message_type
        target = getattr(msg, field.name)
        if kind is not None and kind.GetOptions().map_entry:
            _fill_map(draw, target, kind, depth)
        elif kind is not None:
            if depth >= 3:
                continue
            if field.is_repeated:
                for _ in range(draw(st.integers(0, 3))):
                    _fill(draw, target.add(), depth + 1)
            else:
                _fill(draw, target, depth + 1)
                target.SetInParent()
        elif field.is_repeated:
            target.extend(draw(st.lists(_scalar(field), max_size=8)))
        else:
            setattr(msg, field.name, draw(_scalar(field)))


def _fill_map(draw: st.DrawFn, target: Any, entry: Any, depth: int) -> None:
    key_field, value_field = entry.fields_by_name["key"], entry.fields_by_name["value"]
    for _ in range(draw(st.integers(0, 3))):
        key = draw(_scalar(key_field))
        if value_field.message_type is None:
            target[key] = draw(_scalar(value_field))
        elif depth < 3:
            _fill(draw, target[key], depth + 1)


@st.composite
def payloads(draw: st.DrawFn, cls: type[Message]) -> bytes:
    """Bytes a client might put where a ``cls`` is expected: one of ``cls`` (whole, cut short,
    with bytes flipped), one of another message, random bytes, or a huge one."""
    how = draw(st.sampled_from(["valid", "cut", "flip", "other", "random", "huge"]))
    if how == "random":
        return draw(st.binary(max_size=512))
    if how == "huge":
        # 131 073 doubles: one past the 1 MiB a request may have
        return huge(cls, draw(st.sampled_from([1000, 100_000, (1 << 20) // 8 + 1])))
    source = cls if how != "other" else draw(st.sampled_from(ALL_MESSAGES))
    data = draw(fill(source)).SerializeToString()
    if how == "cut" and data:
        data = data[: draw(st.integers(0, len(data) - 1))]
    elif how == "flip" and data:
        raw = bytearray(data)
        for _ in range(draw(st.integers(1, 4))):
            raw[draw(st.integers(0, len(raw) - 1))] ^= draw(st.integers(1, 255))
        data = bytes(raw)
    return data


def wrong_encodings(cls: type[Message]) -> st.SearchStrategy[zenoh.Encoding | None]:
    """Mostly the right encoding of ``cls``; else none, another message's, another protocol
    version's, or random text."""
    name = cls.DESCRIPTOR.full_name
    return st.one_of(
        st.just(encoding_of(cls)),
        st.just(encoding_of(cls)),
        st.just(encoding_of(cls)),
        st.none(),
        st.sampled_from(ALL_MESSAGES).map(encoding_of),
        st.sampled_from(
            [
                f"application/protobuf;{name.replace('tether.v1', 'tether.v2')}",
                "application/protobuf",
                "application/json",
                "zenoh/bytes",
                f"application/protobuf;{name}.",
                f"application/protobuf;{name};x",
            ]
        ).map(zenoh.Encoding),
        st.text(max_size=60).map(zenoh.Encoding),
    )


# -- documents ----------------------------------------------------------------------------------

#: Values a mutation puts in place of a document's value.
WRONG_VALUES: list[Any] = [
    None,
    True,
    False,
    0,
    -1,
    1,
    2**63,
    -(2**64),
    10**400,
    math.nan,
    math.inf,
    -math.inf,
    1e308,
    -1e308,
    -0.0,
    0.5,
    "",
    "x",
    "1.5",
    "nan",
    [],
    [0.0],
    [math.nan, 0.0, 0.0],
    [1e308, 1e308, 1e308],
    ["a", "b", "c"],
    {},
    {"x": 1},
    [[0.0] * 4] * 4,
]


def paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every location in a nested dict/list document (the root excluded)."""
    found: list[tuple[Any, ...]] = []
    items: Sequence[tuple[Any, Any]]
    if isinstance(doc, dict):
        items = list(doc.items())
    elif isinstance(doc, list):
        items = list(enumerate(doc))
    else:
        return found
    for key, value in items:
        here = (*prefix, key)
        found.append(here)
        found.extend(paths(value, here))
    return found


def _parent(doc: Any, path: tuple[Any, ...]) -> Any:
    for step in path[:-1]:
        doc = doc[step]
    return doc


@st.composite
def mutated(draw: st.DrawFn, valid: Any) -> Any:
    """``valid`` with one to three mutations: a key dropped, a value replaced by a wrong one
    (another type, NaN, out of range), a number scaled, an unknown key added, or nothing."""
    doc = copy.deepcopy(valid)
    for _ in range(draw(st.integers(1, 3))):
        where = paths(doc)
        if not where:
            break
        path = draw(st.sampled_from(where))
        parent = _parent(doc, path)
        key = path[-1]
        how = draw(st.sampled_from(["drop", "replace", "scale", "add", "keep"]))
        value = parent[key]
        if how == "drop":
            del parent[key]
        elif how == "replace":
            parent[key] = draw(st.one_of(_wrong(), FLOATS, TEXT))
        elif how == "scale" and isinstance(value, int | float) and not isinstance(value, bool):
            factor = draw(st.sampled_from([-1.0, 0.0, 1e-9, 10.0, 1e6, 1e300]))
            try:
                parent[key] = value * factor
            except OverflowError:  # an int past any float: it stays as it is
                pass
        elif how == "add" and isinstance(value, dict):
            value[draw(st.sampled_from(["colour", "gain", "x_m", "type", "params"]))] = draw(
                _wrong()
            )
        elif how == "add" and isinstance(value, list):
            value.append(draw(_wrong()))
    return doc


def _wrong() -> st.SearchStrategy[Any]:
    """One of ``WRONG_VALUES``, a copy of its own (a mutation may change it in place)."""
    return st.sampled_from(WRONG_VALUES).map(copy.deepcopy)
