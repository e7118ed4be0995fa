"""Policies as data: a hybrid automaton of ECEs in a JSON file the daemon runs as a skill.

The document (``PolicyDocument``) is the skill description the daemon receives (``skill``
names the skill type); ``source`` records where it was learned from. Loading checks every
field and names the first bad one (and the file), unknown keys included: a misspelt ``gains``
would otherwise run the policy with the default gains without a word.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from controller.ece.execution import EceGains
from controller.ece.pfo import PfoConfig
from controller.ece.spec import EceList, EceSpecError
from drivers.schema import Model, validate
from drivers.spatial import so3_log
from learning.ece import Ece

FORMAT = "tether.policy"
VERSION = 1


class PolicyDocument(Model):
    """A policy file. ``format`` and ``version`` come first: another version may have other
    keys, and its error should be the version."""

    key_noun: ClassVar[str] = "key"

    format: Literal["tether.policy"]
    version: Literal[1]
    skill: Literal["hybrid_automaton"]
    eces: EceList
    gains: EceGains = Field(default_factory=EceGains)
    pfo: PfoConfig = Field(default_factory=PfoConfig)
    source: dict[str, Any] = Field(default_factory=dict, description="where it was learned")


@dataclass(frozen=True)
class Policy:
    """A hybrid automaton: ECEs in order, with the controller parameters to run them."""

    eces: list[Ece]
    gains: EceGains = field(default_factory=EceGains)
    pfo: PfoConfig = field(default_factory=PfoConfig)
    source: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "skill": "hybrid_automaton",
            "eces": [ece.to_json() for ece in self.eces],
            "gains": self.gains.to_json(),
            "pfo": self.pfo.to_json(),
            "source": self.source,
        }

    def turned(self, rotation: NDArray[np.float64]) -> Policy:
        """The policy with every m̂ and f̂ turned by ``rotation`` (3, 3, base frame): the
        same policy for the mechanism turned so, its directions being the base frame's.
        The source says by how much (``turned_deg``)."""
        r = np.asarray(rotation, dtype=np.float64)
        angle = float(np.degrees(np.linalg.norm(so3_log(r))))
        eces = [replace(e, motion=r @ e.motion, force=r @ e.force) for e in self.eces]
        return replace(self, eces=eces, source={**self.source, "turned_deg": round(angle, 2)})

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json(), indent=2) + "\n")


PolicyError = EceSpecError


class PolicyFileError(PolicyError):
    """A policy file is wrong: ``path`` names the file, ``field`` its first bad field ("" if
    the file is not a JSON document at all)."""

    @property
    def path(self) -> Path:
        return Path(str(self.source))


def policy_from_json(doc: Any) -> Policy:
    """Parse and validate a policy document; EceSpecError names the first bad field."""
    policy = validate(PolicyDocument, doc, PolicyError, name="policy")
    eces = [
        Ece(spec.motion, spec.force, spec.end, spec.travel_m, spec.approach_m)
        for spec in (e.spec() for e in policy.eces)
    ]
    return Policy(eces, policy.gains, policy.pfo, dict(policy.source))


def load_policy(path: str | Path) -> Policy:
    """Read a policy file; PolicyFileError names the file and what is wrong with it."""
    path = Path(path)
    try:
        doc = json.loads(path.read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PolicyFileError("", f"not JSON ({exc})", path) from None
    except RecursionError:  # arrays or objects nested thousands deep
        raise PolicyFileError("", "not a policy: JSON nested too deeply", path) from None
    try:
        return policy_from_json(doc)
    except EceSpecError as exc:
        raise PolicyFileError(exc.field, exc.reason, path) from None
