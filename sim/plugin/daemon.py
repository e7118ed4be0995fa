"""The sim backend's daemon plug-in: one world for the sim devices, and the ``srv/sim/*``
services (``sim.plugin.sim_services``): reset, scene, appearance, the simulated demonstrator
and ground truth.

The daemon's core knows none of this (``controller.daemon.plugins``): it finds this plug-in by
the backend's name in the entry-point group ``tether.daemon_plugins``. This module itself
imports nothing of the wire, so the loop process can open the sim's devices with it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from controller.daemon.plugins import DaemonPlugin, Options
from sim.control import SimulationControl
from sim.world import Pace

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon
    from controller.daemon.devices import Devices
    from controller.daemon.dispatch import Service
    from controller.daemon.loop import ControlLoop

#: Scene loads compile a model and restart the renderer [s].
SCENE_TIMEOUT_S = 60.0
LOOP_TIMEOUT_S = 5.0
MAX_SEED = 2**63 - 1
#: The options and their defaults.
DEFAULTS: dict[str, Any] = {"scene": "empty", "pace": "realtime", "seed": 0, "camera_hz": 15.0}


class SimPlugin(DaemonPlugin):
    can_reset_world = True
    real_devices = False
    read_only_services = ("sim/demonstrator", "sim/ground_truth")

    def __init__(self) -> None:
        self._sim: SimulationControl | None = None
        self._options: dict[str, Any] = dict(DEFAULTS)

    # -- options and devices --------------------------------------------------------------------
    def check_options(self, options: Options) -> dict[str, Any]:
        unknown = sorted(set(options) - set(DEFAULTS))
        if unknown:
            raise ValueError(
                f"options: the sim takes {', '.join(DEFAULTS)}; not {', '.join(unknown)}"
            )
        out: dict[str, Any] = DEFAULTS | dict(options)
        out["scene"] = str(out["scene"])
        if out["pace"] not in {p.value for p in Pace}:
            raise ValueError(f"pace: {out['pace']!r} is not realtime or fast")
        try:
            out["seed"] = None if out["seed"] is None else int(out["seed"])
            out["camera_hz"] = float(out["camera_hz"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"options: {exc}") from None
        if not 0.0 < out["camera_hz"] <= 30.0:
            raise ValueError(f"camera_hz: {out['camera_hz']} outside (0, 30]")
        self._options = out
        return out

    def device_options(self, kind: str, options: Mapping[str, Any], robot: str) -> dict[str, Any]:
        world = f"daemon-{robot}"  # one world, shared by every sim device of this daemon
        if kind == "arm":
            return {
                "world": world,
                "scene": options["scene"],
                "pace": options["pace"],
                "seed": options["seed"],
            }
        if kind == "camera":
            return {"world": world, "rate_hz": options["camera_hz"]}
        return {"world": world}

    def attach(self, devices: Devices) -> None:
        arm = devices.arm
        if not isinstance(arm, SimulationControl):
            raise TypeError(f"the sim plug-in needs the sim arm, not {type(arm).__name__}")
        self._sim = arm

    @property
    def sim(self) -> SimulationControl:
        assert self._sim is not None, "the plug-in is not attached"
        return self._sim

    def info(self) -> dict[str, str]:
        return {
            "scene": self.sim.scene_name,
            "pace": str(self._options["pace"]),
            "seed": str(self._options["seed"]),
        }

    def recording_metadata(self) -> dict[str, str]:
        return self.info()

    def reset_world(self, loop: ControlLoop) -> str:
        self.sim.reset_simulation(None)
        return f"the sim reset {self.sim.scene_name}"

    # -- services ---------------------------------------------------------------------------------
    def services(self, daemon: Daemon) -> Mapping[str, Service]:
        # Imported here: the services speak protobuf over zenoh, and the devices' half of
        # this plug-in also runs in the loop process, which loads neither.
        from sim.plugin.sim_services import sim_services  # noqa: PLC0415

        return sim_services(daemon, self)
