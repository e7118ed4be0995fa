"""How a mechanism type declares its parameters.

A type's parameters are a frozen dataclass that forbids unknown keys (``@with_config(FORBID)``)
whose fields are bounded numbers, ``Annotated[Finite, limits(lo, hi, unit, doc)]`` (see
``drivers.schema``); nested dataclass fields are tables (``[pose]``), and missing keys take their
defaults. A spec file's table is read into it by pydantic (``spec.parse_spec``), and a bad key
is a MechanismSpecError naming it (``slot_width_m``, ``pose.yaw_deg``). Checks that involve
several parameters (a slot narrower than its pin) live in each type's ``__post_init__``, which
raises a SpecError naming the parameter. The values stay plain dataclasses.
"""

from __future__ import annotations

import dataclasses


def describe(params: object) -> dict[str, object]:
    """Parameters as a plain nested dict (for ``tether scenes`` and metadata)."""
    return dataclasses.asdict(params)  # type: ignore[call-overload, no-any-return]
