"""Policies as data: a hybrid automaton of ECEs in a JSON file the daemon runs as a skill.

The document is the skill description the daemon receives (``skill`` names the skill
type); ``source`` records where it was learned from. Loading checks every field and names
the first bad one (and the file), unknown keys included: a misspelt ``gains`` would
otherwise run the policy with the default gains without a word.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controller.ece.execution import EceGains
from controller.ece.pfo import PfoConfig
from controller.ece.spec import EceSpecError, parse_eces, parse_params
from learning.ece import Ece

FORMAT = "tether.policy"
VERSION = 1
#: The top-level keys of a policy document.
KEYS = ("format", "version", "skill", "eces", "gains", "pfo", "source")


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

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_json(), indent=2) + "\n")


PolicyError = EceSpecError


class PolicyFileError(PolicyError):
    """A policy file is wrong: ``path`` names the file, ``field`` its first bad field ("" if
    the file is not a JSON document at all)."""

    def __init__(self, path: Path, field: str, reason: str) -> None:
        super().__init__(field, reason)
        self.path = path

    def __str__(self) -> str:
        where = f"{self.path}: {self.field}" if self.field else str(self.path)
        return f"{where}: {self.reason}"


def policy_from_json(doc: Any) -> Policy:
    """Parse and validate a policy document; EceSpecError names the first bad field."""
    if not isinstance(doc, dict):
        raise PolicyError("policy", "expected a JSON object")
    if doc.get("format") != FORMAT:
        raise PolicyError("format", f"expected {FORMAT!r}, got {doc.get('format')!r}")
    if doc.get("version") != VERSION:  # before the keys: another version may have others
        raise PolicyError("version", f"expected {VERSION}, got {doc.get('version')!r}")
    unknown = sorted(set(doc) - set(KEYS))
    if unknown:
        raise PolicyError(unknown[0], f"unknown key; valid: {', '.join(sorted(KEYS))}")
    if doc.get("skill") != "hybrid_automaton":
        raise PolicyError("skill", f"expected 'hybrid_automaton', got {doc.get('skill')!r}")
    eces = [Ece(e.motion, e.force, e.end) for e in parse_eces(doc.get("eces"))]
    source = doc.get("source", {})
    if not isinstance(source, dict):
        raise PolicyError("source", "expected an object")
    gains = parse_params(EceGains, doc.get("gains"), "gains")
    return Policy(eces, gains, parse_params(PfoConfig, doc.get("pfo"), "pfo"), source)


def load_policy(path: str | Path) -> Policy:
    """Read a policy file; PolicyFileError names the file and what is wrong with it."""
    path = Path(path)
    try:
        doc = json.loads(path.read_bytes())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PolicyFileError(path, "", f"not JSON ({exc})") from None
    try:
        return policy_from_json(doc)
    except EceSpecError as exc:
        raise PolicyFileError(path, exc.field, exc.reason) from None
