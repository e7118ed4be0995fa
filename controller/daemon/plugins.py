"""Backend plug-ins: what a device backend adds to the daemon beyond its devices.

The daemon's core speaks of arms, sensors, modes, skills and recordings, and of nothing a
particular backend brings. A backend that has more to offer (the simulation: one world shared
by its devices, scenes, a simulated demonstrator, ground truth) plugs it in through the
entry-point group ``tether.daemon_plugins``, named after the backend, as python-can's vendor
interfaces plug in. A plug-in may:

- check the backend's options and turn them into each device's constructor arguments;
- add services under ``srv/`` (the sim's ``sim/*``), with their own messages;
- say what ``srv/info`` reports of it (``backend_info``) and what a recording's metadata
  records of it;
- reset the world for ``srv/world/reset`` (without one, an operator is asked to).

A backend without a plug-in gets ``DaemonPlugin``, which adds nothing and takes no options.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon
    from controller.daemon.devices import Devices
    from controller.daemon.dispatch import Service
    from controller.daemon.loop import ControlLoop

GROUP = "tether.daemon_plugins"
#: Backend option values, as a config file or the command line gives them.
Options = Mapping[str, str | int | float | bool | None]


class DaemonPlugin:
    """What a backend adds; this base adds nothing. Subclasses override what they offer."""

    #: Whether ``reset_world`` puts the world back by itself.
    can_reset_world = False
    #: Whether the devices are real hardware: then the daemon listens beyond loopback only
    #: with mutual TLS (docs/security.md).
    real_devices = True
    #: The plug-in's services that only read (an observer may query them: docs/security.md).
    read_only_services: tuple[str, ...] = ()

    def check_options(self, options: Options) -> dict[str, Any]:
        """The backend's options, checked and with their defaults; raises ValueError naming
        an unknown or bad option."""
        if options:
            raise ValueError(f"options: this backend takes none (got {', '.join(options)})")
        return {}

    def device_options(self, kind: str, options: Mapping[str, Any], robot: str) -> dict[str, Any]:
        """Constructor arguments of the ``kind`` device from the checked ``options``."""
        return {}

    def attach(self, devices: Devices) -> None:
        """The devices are open (called once, before any service runs)."""

    def services(self, daemon: Daemon) -> Mapping[str, Service]:
        """Services to add under ``srv/``, by name (they must not be the daemon's own)."""
        return {}

    def info(self) -> dict[str, str]:
        """What ``srv/info`` reports of the backend (``backend_info``)."""
        return {}

    def recording_metadata(self) -> dict[str, str]:
        """What each recording's ``tether.recording`` metadata records of the backend."""
        return {}

    def reset_world(self, loop: ControlLoop) -> str:
        """Put the world back as it started (loop thread); returns what was done."""
        raise NotImplementedError


def load_plugin(backend: str) -> DaemonPlugin:
    """The plug-in registered for ``backend``, or the base (which adds nothing)."""
    for entry in entry_points(group=GROUP):
        if entry.name == backend:
            plugin = entry.load()()
            if not isinstance(plugin, DaemonPlugin):
                raise TypeError(f"{GROUP} {backend}: {entry.value} is not a DaemonPlugin")
            return plugin
    return DaemonPlugin()
