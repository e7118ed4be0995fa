"""Models of the documents Tether reads (pydantic): the building blocks, and ``validate``.

A document is a ``Model`` (a pydantic model: unknown keys are errors, values are frozen), or,
for values the 1 kHz loop reads, a plain frozen dataclass whose annotations carry the
constraints and whose config forbids unknown keys (``@with_config(FORBID)``). Such a value
stays a plain object: pydantic runs when a document is read, never per tick.

Numbers are strict (``true`` and ``"1.5"`` are not numbers) and finite; units are in the field
names, or given to ``limits``. ``validate`` checks a document and raises the SpecError (sub)class
it is given, naming the field; ``validated`` does the same for a function's parameters (a
backend's constructor). Both convert pydantic's errors in ``drivers.spec_error``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Annotated, Any, ClassVar, TypeVar, cast

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainValidator,
    Strict,
    TypeAdapter,
    ValidationError,
    validate_call,
)

from drivers.spec_error import SpecError, from_validation_error

T = TypeVar("T")
F = TypeVar("F", bound=Callable[..., Any])

#: The config of a dataclass that documents are read into: unknown keys are errors.
FORBID = ConfigDict(extra="forbid")


class Model(BaseModel):
    """A document or a part of one: unknown keys are errors, and it is immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    #: What its keys are called in an "unknown ..." message.
    key_noun: ClassVar[str] = "parameter"


def _integral(value: object) -> object:
    """30.0 -> 30 (a JSON writer may write integers as floats); anything else as it is."""
    return int(value) if isinstance(value, float) and value.is_integer() else value


#: A finite number; an integer is accepted, a bool or a string is not.
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
#: An integer; not a bool, a float or a string.
Integer = Annotated[int, Strict()]
#: An integer, also when written as a float with no fraction (30.0).
WholeNumber = Annotated[int, BeforeValidator(_integral), Strict()]
Flag = Annotated[bool, Strict()]
Text = Annotated[str, Strict()]
#: A finite number above zero.
Positive = Annotated[Finite, Field(gt=0)]
#: A whole number above zero.
Count = Annotated[WholeNumber, Field(gt=0)]


def limits(lo: float | None = None, hi: float | None = None, unit: str = "", doc: str = "") -> Any:
    """Metadata of a bounded number: ``Annotated[Finite, limits(0.0, 1.0, "m", "what")]``
    (bounds inclusive; ``unit`` and ``doc`` appear in the messages)."""
    return Field(ge=lo, le=hi, description=doc or None, json_schema_extra={"unit": unit})


def float_array(
    value: object, shape: tuple[int, ...], error: type[SpecError] = SpecError
) -> NDArray[np.float64]:
    """``value`` (nested lists or an array) as a finite float array of ``shape``; ``error``
    names the first bad element (``[2]``, ``[0][3]``) or, for the wrong shape, none."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise error("", f"expected numbers of shape {shape}, got {value!r}") from None
    if arr.shape != shape:
        raise error("", f"expected shape {shape}, got {arr.shape}")
    bad = np.argwhere(~np.isfinite(arr))
    if len(bad):
        index = tuple(int(i) for i in bad[0])
        raise error("".join(f"[{i}]" for i in index), f"{arr[index]} is not finite")
    return arr


def array_of(shape: tuple[int, ...]) -> PlainValidator:
    """Metadata of a parameter read with ``float_array``: ``Annotated[ArrayLike,
    array_of((3,))]`` (the function then gets the array)."""
    return PlainValidator(functools.partial(float_array, shape=shape))


@functools.cache
def _adapter(schema: Hashable) -> TypeAdapter[Any]:
    return TypeAdapter(cast(type, schema))


def validate(
    schema: type[T],
    doc: object,
    error: type[SpecError] = SpecError,
    *,
    source: str | Path | None = None,
    root: str = "",
    name: str = "",
) -> T:
    """``doc`` read into ``schema`` (a Model or a dataclass). ``error`` names the first bad
    field under ``root`` (``name`` if the whole document is wrong) and the file ``source``."""
    try:
        return cast(T, _adapter(cast(Hashable, schema)).validate_python(doc))
    except ValidationError as exc:
        raise from_validation_error(exc, schema, error, source, root, name) from None


_CALL = ConfigDict(validate_default=True)


def validated(error: type[SpecError]) -> Callable[[F], F]:
    """Check a function's arguments against its annotations (``Annotated[Finite, limits(...)]``,
    defaults included) before it runs; a bad one raises ``error`` naming the parameter."""

    def decorate(fn: F) -> F:
        checked = validate_call(config=_CALL)(fn)

        @functools.wraps(fn)
        def call(*args: Any, **kwargs: Any) -> Any:
            try:
                return checked(*args, **kwargs)
            except ValidationError as exc:
                raise from_validation_error(exc, fn, error) from None

        return cast(F, call)

    return decorate
