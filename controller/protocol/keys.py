"""Key expressions under ``tether/<robot>/`` (docs/protocol.md, Keys)."""

from __future__ import annotations

import re
from dataclasses import dataclass

_ROBOT_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


@dataclass(frozen=True)
class Keys:
    """All keys of one robot. ``robot`` may hold letters, digits, ``_`` and ``-``."""

    robot: str = "panda"

    def __post_init__(self) -> None:
        if not _ROBOT_NAME.match(self.robot):
            raise ValueError(f"robot: {self.robot!r} must match {_ROBOT_NAME.pattern}")

    @property
    def prefix(self) -> str:
        return f"tether/{self.robot}"

    @property
    def state(self) -> str:
        return f"{self.prefix}/state"

    @property
    def wrench(self) -> str:
        return f"{self.prefix}/wrench"

    @property
    def gripper(self) -> str:
        return f"{self.prefix}/gripper"

    @property
    def events(self) -> str:
        return f"{self.prefix}/events"

    def camera(self, name: str = "wrist", stream: str = "color") -> str:
        """``stream`` is ``color``, ``depth`` or ``info``."""
        if stream not in {"color", "depth", "info"}:
            raise ValueError(f"stream: {stream!r} is not color, depth or info")
        return f"{self.prefix}/camera/{name}/{stream}"

    @property
    def cmd_twist(self) -> str:
        return f"{self.prefix}/cmd/twist"

    @property
    def cmd_stop(self) -> str:
        return f"{self.prefix}/cmd/stop"

    def srv(self, name: str) -> str:
        """A queryable, e.g. ``srv("mode")`` or ``srv("skill/start")``."""
        return f"{self.prefix}/srv/{name}"

    @property
    def alive_daemon(self) -> str:
        return f"{self.prefix}/@alive/daemon"

    def alive_client(self, client: str) -> str:
        return f"{self.prefix}/@alive/client/{client}"
