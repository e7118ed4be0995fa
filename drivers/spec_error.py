"""The one error for a bad document (robot.toml, a skill description, a policy, a mechanism
spec), and its conversion from pydantic's ValidationError.

``SpecError.field`` is the path of the first bad value (``eces[1].force``, ``gains.K_m``,
``force_torque.port``; "" for the document as a whole), ``reason`` says what is wrong with it,
and ``source`` names the file it came from, if any. It lives in drivers/, the bottom layer,
because every layer reads documents and drivers/ itself reads robot.toml.

``from_validation_error`` is the only place that turns pydantic's errors into words. It walks
the model along the error's location to find what the message needs: the valid keys of a
table, a field's unit and bounds, the choices of a ``Literal``.
"""

from __future__ import annotations

import dataclasses
import inspect
import tomllib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Self, TypeVar

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo


class SpecError(ValueError):
    """A document is wrong: ``field`` names the bad value, ``reason`` says why, and
    ``source`` is the file it came from (None if it did not come from a file)."""

    #: What an object is called in the messages: "an object" (JSON), "a table" (TOML).
    object_word = "an object"

    def __init__(self, field: str, reason: str, source: str | Path | None = None) -> None:
        super().__init__(field, reason, source)
        self.field = field
        self.reason = reason
        self.source = source

    def __str__(self) -> str:
        parts = [str(p) for p in (self.source, self.field) if p]
        return ": ".join([*parts, self.reason])

    def within(self, prefix: str) -> Self:
        """The same error, its field inside ``prefix`` (``params`` + ``offset_m``)."""
        return type(self)(join(prefix, self.field), self.reason, self.source)


E = TypeVar("E", bound=SpecError)


def read_toml(path: Path, error: type[E]) -> dict[str, Any]:
    """The TOML document at ``path``; ``error`` naming the file if it cannot be read, is not
    UTF-8 or is not TOML."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise error("", f"cannot read: {exc.strerror or exc}", path) from None
    except UnicodeDecodeError as exc:
        raise error("", f"not UTF-8 text, as TOML must be ({exc})", path) from None
    except tomllib.TOMLDecodeError as exc:
        raise error("", f"not valid TOML: {exc}", path) from None


def join(prefix: str, field: str) -> str:
    """``prefix.field``, or ``prefix[3]`` for an index; either may be empty."""
    if not prefix or not field:
        return prefix or field
    return f"{prefix}{field}" if field.startswith("[") else f"{prefix}.{field}"


def from_validation_error(
    exc: ValidationError,
    schema: object,
    error: type[E],
    source: str | Path | None = None,
    root: str = "",
    name: str = "",
) -> E:
    """The first of ``exc``'s errors as ``error``, its field under ``root`` (``name`` if it is
    about the whole document). ``schema`` is what was validated: a model, a dataclass or a
    function (for its parameters)."""
    first = exc.errors(include_url=False)[0]
    slots = _walk(schema, first["loc"])
    path = "".join(s.step for s in slots[1:])
    reason, up = _reason(first, slots, error.object_word)
    if up:  # the error is about the container (a tuple too short)
        path = "".join(s.step for s in slots[1:-1])
    cause = first.get("ctx", {}).get("error")
    if isinstance(cause, SpecError):
        path, reason = join(path.lstrip("."), cause.field), cause.reason
    return error(join(root, path.lstrip(".") or name), reason, source)


# -- walking a schema along an error's location -------------------------------------------------


@dataclass
class _Slot:
    """What is known about one step of the location."""

    step: str  # ".name" or "[3]" ("" for the root and for union labels)
    bare: Any  # the type, Annotated and Optional stripped
    facts: dict[str, Any] = field(default_factory=dict)  # ge, le, unit, description, ...


def _strip(annotation: Any) -> tuple[Any, list[Any]]:
    meta: list[Any] = []
    while True:
        origin = typing.get_origin(annotation)
        if origin is typing.Annotated:
            meta += annotation.__metadata__
            annotation = annotation.__origin__
        elif origin in (typing.Union, types.UnionType):
            rest = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(rest) != 1:
                return annotation, meta
            annotation = rest[0]
        else:
            return annotation, meta


#: The constraints a message reports (pydantic keeps them as annotated-types objects,
#: each with an attribute of this name).
_CONSTRAINTS = ("ge", "le", "gt", "lt", "min_length", "max_length")


def _slot(step: str, annotation: Any, extra: list[Any], inherit: dict[str, Any]) -> _Slot:
    bare, meta = _strip(annotation)
    facts: dict[str, Any] = {"unit": inherit.get("unit", "")}
    for item in [*meta, *extra]:
        if isinstance(item, FieldInfo):
            if item.description:
                facts["description"] = item.description
            if isinstance(item.json_schema_extra, dict) and item.json_schema_extra.get("unit"):
                facts["unit"] = item.json_schema_extra["unit"]
            _constraints(item.metadata, facts)
        else:
            _constraints([item], facts)
    return _Slot(step, bare, facts)


def _constraints(items: list[Any], facts: dict[str, Any]) -> None:
    for item in items:
        for name in _CONSTRAINTS:
            if not isinstance(item, FieldInfo) and getattr(item, name, None) is not None:
                facts[name] = getattr(item, name)


def _fields(bare: Any) -> dict[str, tuple[Any, list[Any]]] | None:
    """name -> (annotation, extra metadata) of a model, dataclass or function; else None."""
    if isinstance(bare, type) and issubclass(bare, BaseModel):
        return {n: (f.annotation, [f]) for n, f in bare.model_fields.items()}
    if isinstance(bare, type) and dataclasses.is_dataclass(bare):
        hints = _hints(bare)
        return {f.name: (hints.get(f.name, Any), []) for f in dataclasses.fields(bare)}
    if inspect.isfunction(bare):
        hints = _hints(bare)
        names = [n for n in inspect.signature(bare).parameters if n not in ("self", "cls")]
        return {n: (hints.get(n, Any), []) for n in names}
    return None


def _hints(obj: object) -> dict[str, Any]:
    """Annotations with their metadata; none if they do not resolve (the message is then
    plainer, never wrong)."""
    try:
        return typing.get_type_hints(obj, include_extras=True)
    except (NameError, TypeError):
        return {}


def _walk(schema: object, loc: tuple[int | str, ...]) -> list[_Slot]:
    slots = [_slot("", schema, [], {})]
    for given in loc:
        here = slots[-1]
        part = given
        fields = _fields(here.bare)
        origin = typing.get_origin(here.bare)
        args = typing.get_args(here.bare)
        inherit = {"unit": here.facts.get("unit", "")}
        if fields is not None and isinstance(part, int) and inspect.isfunction(here.bare):
            params = list(inspect.signature(here.bare).parameters)  # positional: self is 0
            part = params[part] if part < len(params) else str(part)
        if fields is not None and isinstance(part, str):
            annotation, extra = fields.get(part, (Any, []))
            slots.append(_slot(f".{part}", annotation, extra, {}))
        elif isinstance(part, int) and origin in (list, tuple, set, frozenset):
            fixed = origin is tuple and Ellipsis not in args
            item = args[part] if fixed and part < len(args) else (args[0] if args else Any)
            slots.append(_slot(f"[{part}]", item, [], inherit))
        elif isinstance(part, str) and origin is dict:
            slots.append(_slot(f"[{part!r}]", args[1] if args else Any, [], inherit))
        elif isinstance(part, str) and origin in (typing.Union, types.UnionType):
            continue  # pydantic's label of a union member
        else:
            slots.append(_slot(f"[{part}]" if isinstance(part, int) else f".{part}", Any, [], {}))
    return slots


# -- the words ----------------------------------------------------------------------------------


def _num(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _choices(bare: Any) -> tuple[Any, ...]:
    return typing.get_args(bare) if typing.get_origin(bare) is Literal else ()


def _length(slot: _Slot, value: object) -> str:
    args = typing.get_args(slot.bare)
    fixed = typing.get_origin(slot.bare) is tuple and Ellipsis not in args
    lo, hi = slot.facts.get("min_length"), slot.facts.get("max_length")
    count = len(args) if fixed else (lo if lo is not None and lo == hi else None)
    if count is not None:
        item, _ = _strip(args[0] if args else Any)
        what = "numbers" if item in (float, int) else "items"
        return f"expected {count} {what} (shape ({count},)), got {value!r}"
    if lo == 1:
        return "expected a non-empty list"
    if lo is not None and isinstance(value, list | tuple) and len(value) < lo:
        return f"expected at least {lo} items, got {len(value)}"
    if hi is not None and isinstance(value, list | tuple) and len(value) > hi:
        return f"expected at most {hi} items, got {len(value)}"
    return "expected a list"


def _bound(kind: str, value: object, facts: dict[str, Any]) -> str:
    unit = f" {facts['unit']}" if facts.get("unit") else ""
    ge, le, gt, lt = (facts.get(k) for k in ("ge", "le", "gt", "lt"))
    if kind == "greater_than_equal":
        text = f"{_num(value)} is below the minimum {_num(ge)}{unit}"
    elif kind == "greater_than":
        above = "positive" if gt == 0 else f"above {_num(gt)}{unit}"
        text = f"{_num(value)} is not {above}"
    elif kind == "less_than_equal":
        text = f"{_num(value)} is above the maximum {_num(le)}{unit}"
    else:
        text = f"{_num(value)} is not below {_num(lt)}{unit}"
    if ge is not None and le is not None:
        text += f" (outside [{_num(ge)}, {_num(le)}]{unit})"
    return text


def _literal(choices: tuple[Any, ...], value: object, expected: str) -> str:
    if len(choices) == 1:
        return f"expected {choices[0]!r}, got {value!r}"
    return f"{value!r} is unknown; valid: {', '.join(map(str, choices)) or expected}"


#: Errors about the type of a value: the message, before the field's description.
_NOT_A = {
    "float_type": "{value!r} is not a number",
    "float_parsing": "{value!r} is not a number",
    "int_type": "{value!r} is not an integer",
    "int_parsing": "{value!r} is not an integer",
    "int_from_float": "{value!r} is not an integer",
    "bool_type": "{value!r} is not true or false",
    "bool_parsing": "{value!r} is not true or false",
    "string_type": "{value!r} is not a string",
    "string_too_short": "{value!r} is too short",
    "finite_number": "{value!r} is not finite",
}
_OBJECT = {
    "model_type",
    "model_attributes_type",
    "dict_type",
    "dataclass_type",
    "dataclass_args_type",
    "arguments_type",
}
_LENGTH = {"too_short", "too_long", "list_type", "tuple_type"}
_BOUND = {"greater_than_equal", "greater_than", "less_than_equal", "less_than"}
_MISSING = {"missing", "missing_argument", "missing_keyword_only_argument"}
_UNKNOWN = {"extra_forbidden", "unexpected_keyword_argument"}


def _reason(err: Any, slots: list[_Slot], object_word: str) -> tuple[str, bool]:
    """The reason for one pydantic error; True if it is about the slot's container."""
    kind, value, here = err["type"], err.get("input"), slots[-1]
    about = f" ({here.facts['description']})" if here.facts.get("description") else ""
    choices = _choices(here.bare)
    up = False
    if kind in _UNKNOWN:
        parent = slots[-2].bare if len(slots) > 1 else None
        names = ", ".join(sorted(_fields(parent) or {}))
        reason = f"unknown {getattr(parent, 'key_noun', 'parameter')}; valid: {names}"
    elif kind in _MISSING and here.step.startswith("[") and len(slots) > 1:
        reason, up = _length(slots[-2], value), True  # a fixed-length tuple given too few
    elif kind in _MISSING:
        valid = f"; valid: {', '.join(map(str, choices))}" if choices else ""
        reason = f"missing{valid}{about}"
    elif kind in _NOT_A:
        reason = _NOT_A[kind].format(value=value) + about
    elif kind in _BOUND:
        reason = _bound(kind, value, here.facts)
    elif kind in _LENGTH:
        reason = _length(here, value)
    elif kind in _OBJECT:
        reason = f"expected {object_word}"
    elif kind == "literal_error":
        reason = _literal(choices, value, err.get("ctx", {}).get("expected", ""))
    elif kind == "string_pattern_mismatch":
        reason = f"{value!r} must match {err['ctx']['pattern']}{about}"
    elif kind in ("value_error", "assertion_error"):
        reason = str(err["ctx"]["error"])
    else:
        reason = str(err["msg"])
    return reason, up
