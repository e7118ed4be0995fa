"""Mechanism spec files: TOML with a ``type`` and that type's parameters.

    type = "latch_lock"
    description = "RA-L lock 1"
    slot_width_m = 0.009
    [pose]
    x_m = 0.5

Named instances live in ``sim/mechanisms/specs/<name>.toml``. Anything else is a user's
file, accepted wherever a scene name is.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Literal

from pydantic import ConfigDict

from drivers.schema import Model, Text, validate
from drivers.spec_error import SpecError, read_toml
from sim.mechanisms.base import Mechanism
from sim.mechanisms.cabinet import Cabinet, CabinetParams
from sim.mechanisms.chain_lock import ChainLock, ChainLockParams
from sim.mechanisms.drawer_handle import DrawerHandle, DrawerHandleParams
from sim.mechanisms.latch_lock import LatchLock, LatchLockParams

SPECS_DIR = Path(__file__).resolve().parent / "specs"

MechanismType = Literal["latch_lock", "drawer_handle", "chain_lock", "cabinet"]
#: type name -> (parameter dataclass, builder(name, params) -> Mechanism)
TYPES: dict[MechanismType, tuple[type, Callable[[str, Any], Mechanism]]] = {
    "latch_lock": (LatchLockParams, LatchLock),
    "drawer_handle": (DrawerHandleParams, DrawerHandle),
    "chain_lock": (ChainLockParams, ChainLock),
    "cabinet": (CabinetParams, Cabinet),
}


class MechanismSpecError(SpecError):
    """A mechanism spec is wrong: ``field`` names the parameter, ``source`` the file."""

    object_word = "a table"


class SpecHeader(Model):
    """What every spec file has besides its type's parameters (the rest of the table)."""

    model_config = ConfigDict(extra="allow", frozen=True)
    key_noun: ClassVar[str] = "key"

    type: MechanismType
    description: Text = ""
    name: Text | None = None


#: Scene names that pick one compartment of a spec: suffix -> the ``target`` it sets.
CABINET_SCENES = {
    "cabinet_drawer": "drawer",
    "cabinet_door": "door",
    "cabinet_handle_drawer": "handle_drawer",
}


@dataclass(frozen=True)
class MechanismSpec:
    """A parsed, validated spec: its name, type, parameters and where it came from."""

    name: str
    type: MechanismType
    params: Any
    source: Path
    description: str = ""

    def build(self) -> Mechanism:
        return TYPES[self.type][1](self.name, self.params)


def named_instances() -> list[str]:
    """Every named mechanism scene (the spec files shipped here, and the cabinet's parts)."""
    names = sorted(p.stem for p in SPECS_DIR.glob("*.toml"))
    return sorted({*names, *CABINET_SCENES} - {"cabinet"})


def parse_spec(
    table: Mapping[str, object], name: str, source: Path, overrides: Mapping[str, object] | None
) -> MechanismSpec:
    """Validate a spec's top-level table (plus ``overrides``) and read its parameters."""
    body = {**table, **(overrides or {})}
    header = validate(SpecHeader, body, MechanismSpecError, source=source)
    rest = {k: v for k, v in body.items() if k not in SpecHeader.model_fields}
    params: Any = validate(TYPES[header.type][0], rest, MechanismSpecError, source=source)
    return MechanismSpec(header.name or name, header.type, params, source, header.description)


def load_spec(scene: str | Path) -> MechanismSpec:
    """The spec of a named instance (``latch_lock_1``, ``cabinet_door``) or of a TOML file.
    Raises MechanismSpecError (a ValueError) naming the scene or the offending parameter."""
    text = str(scene)
    overrides: dict[str, object] = {}
    if text in CABINET_SCENES:
        overrides["target"] = CABINET_SCENES[text]
        path = SPECS_DIR / "cabinet.toml"
    elif (SPECS_DIR / f"{text}.toml").is_file() and "/" not in text:
        path = SPECS_DIR / f"{text}.toml"
    else:
        path = Path(text)
        if path.suffix != ".toml" or not path.is_file():
            raise MechanismSpecError(
                "",
                f"unknown scene {text!r}; valid: empty, {', '.join(named_instances())} "
                "or a .toml spec file",
            )
    table = read_toml(path, MechanismSpecError)
    name = text if path.parent == SPECS_DIR else path.stem
    return parse_spec(table, name, path, overrides)
