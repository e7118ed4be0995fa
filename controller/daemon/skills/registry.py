"""Skill types by name, python-can style: ``name -> "module:Class"``, imported on demand.

Built-in skills are listed here; others (the RA-L ECE and hybrid automaton skills, a user's
own) register through the entry-point group ``tether.skill`` or ``register_skill``.

A skill description (JSON object, ``SkillDescription``) has the fields::

    type        registered name (required)
    id          the client's name for this run; the daemon makes one up if absent
    timeout_s   device time after which the skill fails (default 60 s)
    max_force_n contact force limit while it runs, at most the daemon's (default: the daemon's)
    params      the type's own fields (checked by its ``from_params``)
"""

from __future__ import annotations

import functools
import importlib
import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Annotated, Any, ClassVar, cast

from pydantic import Field

from controller.daemon.skills.base import Skill, SkillSpecError
from controller.daemon.skills.params import vector
from drivers.schema import Finite, Model, Text, limits, validate

BUILTIN_SKILLS: dict[str, str] = {
    "hold_at_pose": "controller.daemon.skills.hold_at_pose:HoldAtPose",
    "move_to_pose": "controller.daemon.skills.move_to_pose:MoveToPose",
    "track_trajectory": "controller.daemon.skills.track_trajectory:TrackTrajectory",
    "ece": "controller.ece.skills:EceSkill",
    "hybrid_automaton": "controller.ece.skills:HybridAutomatonSkill",
}
ENTRY_POINT_GROUP = "tether.skill"
DEFAULT_TIMEOUT_S = 60.0
MAX_TIMEOUT_S = 24 * 3600.0
#: How deeply composite skills may nest.
MAX_DEPTH = 8
_registered: dict[str, type[Skill]] = {}
_counter = itertools.count(1)


def register_skill(cls: type[Skill]) -> type[Skill]:
    """Register a skill class under its ``type_name`` (usable as a decorator)."""
    if not cls.type_name:
        raise ValueError(f"{cls.__name__} has no type_name")
    _registered[cls.type_name] = cls
    return cls


@functools.cache
def _entry_point_skills() -> dict[str, str]:
    # Looked up once: importlib.metadata builds reference cycles on every call, and the daemon
    # runs with the cyclic collector off.
    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def skill_types() -> dict[str, str]:
    """Every known skill type: name -> "module:Class" (or the registered class)."""
    found = _entry_point_skills()
    registered = {name: f"{cls.__module__}:{cls.__qualname__}" for name, cls in _registered.items()}
    return found | registered | BUILTIN_SKILLS


def skill_class(name: str) -> type[Skill]:
    if name in _registered:
        return _registered[name]
    table = skill_types()
    if name not in table:
        raise SkillSpecError("type", f"unknown skill {name!r}; known: {', '.join(sorted(table))}")
    module_name, _, class_name = table[name].partition(":")
    try:
        cls = getattr(importlib.import_module(module_name), class_name)
    except (ImportError, AttributeError) as exc:
        raise SkillSpecError(
            "type", f"skill {name!r} ({table[name]}) failed to load: {exc}"
        ) from exc
    if not (isinstance(cls, type) and issubclass(cls, Skill)):
        raise SkillSpecError("type", f"{table[name]} is not a Skill")
    return cls


_TYPE = Field(description='a skill type, e.g. "move_to_pose"')


class SkillDescription(Model):
    """What a client uploads to run a skill."""

    key_noun: ClassVar[str] = "field"

    type: Text = _TYPE
    id: Annotated[Text, Field(pattern=r"^[A-Za-z0-9_.:-]{1,64}$")] | None = None
    timeout_s: Annotated[Finite, limits(0.001, MAX_TIMEOUT_S, "s")] = DEFAULT_TIMEOUT_S
    max_force_n: Annotated[Finite, limits(0.0, 1e4, "N")] | None = None
    #: The posture the arm's redundancy is pulled toward while the skill runs (the null-space
    #: spring of eq. 5; inside the arm's joint limits); None: the posture the loop last
    #: settled from (its start, a recovery, a reset of the world).
    posture_rad: Annotated[list[Finite], vector(7, "rad")] | None = None
    params: dict[str, Any] = Field(default_factory=dict)


class ChildSkill(Model):
    """A skill inside a composite skill's params."""

    key_noun: ClassVar[str] = "field"

    type: Text = _TYPE
    params: dict[str, Any] = Field(default_factory=dict)


@dataclass(frozen=True)
class SkillPlan:
    """A built skill and the run settings the daemon enforces around it."""

    id: str
    type_name: str
    skill: Skill
    timeout_s: float
    max_force_n: float | None
    spec: Mapping[str, Any]
    posture_rad: tuple[float, ...] | None = None


def build_skill(spec: object) -> SkillPlan:
    """Check a skill description and build it. Raises SkillSpecError naming the bad field."""
    doc = validate(SkillDescription, spec, SkillSpecError, name="skill")
    skill = _build(doc.type, doc.params, depth=0)
    skill_id = doc.id or f"{doc.type}-{next(_counter)}"
    posture = None if doc.posture_rad is None else tuple(doc.posture_rad)
    return SkillPlan(
        skill_id,
        doc.type,
        skill,
        doc.timeout_s,
        doc.max_force_n,
        cast(Mapping[str, Any], spec),
        posture,
    )


def _build(name: str, params: Mapping[str, Any], depth: int) -> Skill:
    if depth > MAX_DEPTH:
        raise SkillSpecError("params", f"skills nest deeper than {MAX_DEPTH}")
    cls = skill_class(name)

    def build_child(child: Mapping[str, Any]) -> Skill:
        try:
            doc = validate(ChildSkill, child, SkillSpecError)
        except SkillSpecError as exc:
            raise SkillSpecError("params", f"a child skill: {exc}") from None
        return _build(doc.type, doc.params, depth + 1)

    try:
        return cls.from_params(params, build_child)
    except SkillSpecError as exc:
        raise (exc if exc.field.startswith("params") else exc.within("params")) from None
    except (TypeError, ValueError, KeyError) as exc:
        raise SkillSpecError("params", f"{type(exc).__name__}: {exc}") from None
