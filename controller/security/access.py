"""What each identity of a lab may do, as zenoh access-control rules for the daemon's session.

A lab's ``access.toml`` lists identities (certificate common names) and their rights::

    [identities]
    alice = ["command"]        # move the robot: cmd/*, every srv/*; observe too
    vision-pc = ["observe"]    # subscribe to every topic; the read-only services

Every listed identity may stop the robot (``cmd/stop``, ``srv/stop``); an identity that is
not listed, or a peer without a certificate from the lab's CA, may do nothing: the rules
deny by default. zenoh applies them to every message that crosses the daemon's links, so a
refused put or query never reaches the daemon's code.

Each identity's rules name its own keys: with TLS a client queries ``srv/<service>/<name>``
and streams on ``cmd/twist/<name>``, and only the certificate ``name`` may use keys ending
in ``name``. So the daemon reads who sends from the key, and zenoh vouches for it (zenoh
hands the daemon no peer certificate): the command lease names certificates, not claims
(docs/security.md, "Who is who").
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import tomli_w

from controller.security.certs import check_name

RIGHTS = ("observe", "command")
ACCESS_FILE = "access.toml"
#: The daemon's services an observer may query: they read, and change nothing (a backend
#: plug-in names its own).
READ_ONLY = ("info", "time", "stats", "skill/status", "record/status", "record/fetch")
_DECLARE = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]
_ALL = [
    "put",
    "reply",
    "query",
    "declare_subscriber",
    "declare_queryable",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
]


def load_access(lab: Path) -> dict[str, frozenset[str]]:
    """Identity -> rights, from the lab's access list; raises ValueError naming the file."""
    path = lab / ACCESS_FILE
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(
            f"{path}: no access list, so nobody may do anything; "
            "`tether certs issue NAME --right command` adds one"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    identities = doc.get("identities", {})
    if not isinstance(identities, dict) or set(doc) - {"identities"}:
        raise ValueError(f"{path}: expected one [identities] table of name = [rights]")
    access: dict[str, frozenset[str]] = {}
    for name, rights in identities.items():
        check_name(name)
        if not isinstance(rights, list) or not set(rights) <= set(RIGHTS):
            raise ValueError(f"{path}: identities.{name}: rights are a list of {', '.join(RIGHTS)}")
        access[name] = frozenset(rights)
    return access


def grant(lab: Path, name: str, rights: list[str]) -> None:
    """Give ``name`` ``rights`` in the lab's access list (replacing what it had)."""
    check_name(name)
    unknown = set(rights) - set(RIGHTS)
    if unknown:
        raise ValueError(
            f"--right: {', '.join(sorted(unknown))} unknown; rights: {', '.join(RIGHTS)}"
        )
    path = lab / ACCESS_FILE
    access = {k: sorted(v) for k, v in load_access(lab).items()} if path.exists() else {}
    access[name] = sorted(set(rights))
    path.write_text(tomli_w.dumps({"identities": access}))


def acl_config(
    prefix: str, access: Mapping[str, frozenset[str]], read_only: Sequence[str] = ()
) -> dict[str, Any]:
    """zenoh's ``access_control`` section for a daemon whose keys are under ``prefix``;
    ``read_only`` are a plug-in's services that observers may query too. Rule ids are
    ``<right>/<identity>`` for the rules that name an identity's own keys."""
    everything = [f"{prefix}/**", f"{prefix}/@alive/**"]
    rules: list[dict[str, Any]] = [
        # What the daemon sends and declares, to whoever may see it at all.
        _rule("to-clients", "egress", _ALL, everything),
        _rule("observe", "ingress", _DECLARE, everything),
        _rule("be-seen", "ingress", ["liveliness_token"], [f"{prefix}/@alive/client/*"]),
    ]
    subjects = [{"id": name, "cert_common_names": [name]} for name in sorted(access)]
    policies = []
    for name, rights in sorted(access.items()):
        srv = f"{prefix}/srv"
        rules.append(
            _rule(
                f"stop/{name}",
                "ingress",
                ["put", "query"],
                [f"{prefix}/cmd/stop", f"{srv}/stop/{name}"],
            )
        )
        chosen = ["to-clients", "be-seen", f"stop/{name}"]
        if rights & {"observe", "command"}:
            read = [f"{srv}/{service}/{name}" for service in (*READ_ONLY, *read_only)]
            rules.append(_rule(f"read/{name}", "ingress", ["query"], read))
            chosen += ["observe", f"read/{name}"]
        if "command" in rights:
            own = [f"{prefix}/cmd/twist/{name}", f"{srv}/**/{name}"]
            rules.append(_rule(f"command/{name}", "ingress", ["put", "query"], own))
            chosen.append(f"command/{name}")
        policies.append({"id": name, "rules": chosen, "subjects": [name]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def _rule(rule_id: str, flow: str, messages: list[str], keys: list[str]) -> dict[str, Any]:
    return {
        "id": rule_id,
        "permission": "allow",
        "flows": [flow],
        "messages": messages,
        "key_exprs": keys,
    }
