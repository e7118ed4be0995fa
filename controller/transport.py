"""Zenoh sessions for the daemon and its clients.

By default both are zenoh peers on loopback with multicast scouting and gossip off: the daemon
listens on ``DEFAULT_ENDPOINT`` and clients connect to it without listening at all, so nothing
leaves the machine and nothing on the LAN is discovered by accident. To reach another host (the
daemon on the robot PC, vision elsewhere), pass a zenoh JSON5 config file, or listen/connect
endpoints (e.g. ``tcp/192.168.1.10:7447``, or ``tls/...`` once TLS is configured in the file).

A config file changes what it names and nothing else: where it is silent about the mode,
scouting or endpoints, these safe defaults hold, not zenoh's own (multicast scouting on,
listening on every interface). ``listen``, ``connect`` and ``multicast_scouting``, when given,
override the file.

``TETHER_ZENOH_ENDPOINT`` moves the default endpoint for both sides (tests use it to run a
daemon of their own beside a user's).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import json5
import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
ENDPOINT_ENV = "TETHER_ZENOH_ENDPOINT"


def default_endpoint() -> str:
    return os.environ.get(ENDPOINT_ENV, DEFAULT_ENDPOINT)


@dataclass(frozen=True)
class TlsSettings:
    """Mutual TLS on zenoh's ``tls/`` links: this side's identity, the lab's CA, and (for the
    daemon) the access-control rules keyed by certificate identity (``controller.security``).

    Attributes:
        ca: The lab CA's certificate (PEM): peers must present a certificate it signed.
        certificate, key: This side's certificate and private key (PEM).
        access_control: zenoh's ``access_control`` section (the daemon's; deny by default).
    """

    ca: Path
    certificate: Path
    key: Path
    access_control: Mapping[str, Any] | None = None

    def apply(self, config: zenoh.Config) -> None:
        tls = {
            "root_ca_certificate": str(self.ca),
            "enable_mtls": True,
            "listen_private_key": str(self.key),
            "listen_certificate": str(self.certificate),
            "connect_private_key": str(self.key),
            "connect_certificate": str(self.certificate),
            "verify_name_on_connect": True,
        }
        config.insert_json5("transport/link/tls", json.dumps(tls))
        if self.access_control is not None:
            config.insert_json5("access_control", json.dumps(dict(self.access_control)))


@dataclass(frozen=True)
class TransportConfig:
    """How a process joins the zenoh network.

    Attributes:
        config_file: A zenoh JSON5 config; what it sets applies unless the fields below
            override it, and the safe defaults hold where it is silent.
        listen: Endpoints to listen on (default: the daemon listens on the default
            endpoint, a client on none).
        connect: Endpoints to connect to (default: a client connects to the default
            endpoint, the daemon to none).
        multicast_scouting: Discover peers on the LAN by UDP multicast (None: as the file
            says, else off).
        tls: Mutual TLS and access control, for ``tls/`` endpoints (docs/security.md).
    """

    config_file: Path | None = None
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool | None = None
    tls: TlsSettings | None = None

    @classmethod
    def from_args(
        cls,
        config_file: str | Path | None = None,
        listen: Sequence[str] | None = None,
        connect: Sequence[str] | None = None,
        multicast_scouting: bool | None = None,
    ) -> TransportConfig:
        path = None if config_file is None else Path(config_file)
        if path is not None:
            _read_config_file(path)  # a missing or broken file is named now, not at open
        return cls(path, tuple(listen or ()), tuple(connect or ()), multicast_scouting)

    def zenoh_config(self, role: str) -> zenoh.Config:
        """The zenoh config for ``role`` ``"daemon"`` (listens) or ``"client"`` (connects)."""
        if role not in {"daemon", "client"}:
            raise ValueError(f"role: {role!r} is not 'daemon' or 'client'")
        explicit: Mapping[str, Any] = {}
        if self.config_file is not None:
            explicit = _read_config_file(self.config_file)
            config = zenoh.Config.from_file(str(self.config_file))
        else:
            config = zenoh.Config()
        defaults = {
            "mode": "peer",
            "scouting/multicast/enabled": False,
            "scouting/gossip/enabled": False,
            "listen/endpoints": [default_endpoint()] if role == "daemon" else [],
            "connect/endpoints": [default_endpoint()] if role == "client" else [],
        }
        for key, value in defaults.items():
            if not _sets(explicit, key):
                config.insert_json5(key, json.dumps(value))
        overrides: dict[str, object] = {}
        if self.multicast_scouting is not None:
            overrides["scouting/multicast/enabled"] = self.multicast_scouting
        if self.listen:
            overrides["listen/endpoints"] = list(self.listen)
        if self.connect:
            overrides["connect/endpoints"] = list(self.connect)
        for key, value in overrides.items():
            config.insert_json5(key, json.dumps(value))
        if self.tls is not None:
            self.tls.apply(config)
        return config

    def endpoints(self, role: str) -> list[str]:
        """Where ``role`` listens (the daemon) or connects (a client)."""
        config = self.zenoh_config(role)
        kind = "listen" if role == "daemon" else "connect"
        return list(json.loads(config.get_json(f"{kind}/endpoints")))

    def where(self, role: str) -> str:
        """The endpoints ``role`` uses, in words."""
        own = self.listen if role == "daemon" else self.connect
        if own:
            return ", ".join(own)
        if self.config_file is not None:
            return f"the endpoints of {self.config_file}"
        return default_endpoint()

    def open(self, role: str) -> zenoh.Session:
        """Open a session. Raises ConnectionError naming the endpoints if zenoh refuses."""
        config = self.zenoh_config(role)
        try:
            return zenoh.open(config)
        except zenoh.ZError as exc:
            raise ConnectionError(
                f"zenoh could not open a {role} session ({self.where(role)}): {exc}"
            ) from None

    def describe(self, role: str = "daemon") -> dict[str, object]:
        """The settings ``role`` opens with: the file, the endpoints, multicast scouting."""
        config = self.zenoh_config(role)
        return {
            "config_file": None if self.config_file is None else str(self.config_file),
            "listen": json.loads(config.get_json("listen/endpoints")),
            "connect": json.loads(config.get_json("connect/endpoints")),
            "multicast_scouting": json.loads(config.get_json("scouting/multicast/enabled")),
            "tls": self.tls is not None,
        }


def _read_config_file(path: Path) -> Mapping[str, Any]:
    """The settings a zenoh JSON5 file makes; raises ValueError naming the file."""
    try:
        doc = json5.loads(path.read_text())
    except OSError as exc:
        raise ValueError(f"--zenoh-config: cannot read {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ValueError(f"--zenoh-config: {path} is not JSON5: {exc}") from None
    if not isinstance(doc, dict):
        raise ValueError(f"--zenoh-config: {path} holds no object of settings")
    return doc


def _sets(doc: Mapping[str, Any], key: str) -> bool:
    """Whether ``doc`` sets ``key`` (``a/b/c``, zenoh's path into nested objects)."""
    node: Any = doc
    for part in key.split("/"):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True
