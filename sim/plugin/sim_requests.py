"""What the sim's services (``sim.plugin.sim_services``) ask of the devices, as data.

Each request is a frozen dataclass of plain values, run where the devices are
(``controller.daemon.loop_process.OffLoop``): in the loop process when the loop has a
process of its own, on the service's thread otherwise. What changes the world runs on the
loop thread, between two ticks, through ``ControlLoop.call``; the lease check runs there
with it, so no ``control/acquire`` slips in between. Replies are plain values: the services
build the protobuf. Like the loop process, this module imports no zenoh, protobuf or MCAP.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from controller.daemon.loop import LoopError
from controller.daemon.loop_process import OffLoop
from controller.daemon.modes import Mode
from drivers.arm import ControlMode
from sim.appearance.look import AppearanceOptions
from sim.control import SimulationControl
from sim.plugin.daemon import LOOP_TIMEOUT_S, SCENE_TIMEOUT_S

if TYPE_CHECKING:
    from controller.daemon.loop import ControlLoop
    from controller.daemon.loop_process import LoopHost


def _sim(host: LoopHost) -> SimulationControl:
    sim = getattr(host.plugin, "sim", None)
    if not isinstance(sim, SimulationControl):
        raise LoopError("this daemon's backend is not the sim", "backend")
    return sim


def _check_start(sim: SimulationControl, start: str) -> None:
    if start == "free" and not sim.has_mechanism:
        raise LoopError(f"scene {sim.scene_name!r} has no mechanism", "start")


@dataclass(frozen=True)
class ResetScene(OffLoop):
    """Reset the scene (``seed``: its draw; the hand on the grasp, or ``start`` free);
    returns (scene, the resync's mark)."""

    client: str
    seed: int | None
    start: str

    def run(self, host: LoopHost) -> tuple[str, int]:
        sim = _sim(host)
        _check_start(sim, self.start)

        def reset(loop: ControlLoop) -> tuple[str, int]:
            loop.lease.command(self.client)
            sim.reset_simulation(self.seed, self.start)
            return sim.scene_name, loop.resync("simulation reset")

        result: tuple[str, int] = host.loop.call(reset, LOOP_TIMEOUT_S)
        return result


def _rebuilt(loop: ControlLoop, rebuild: Any, field: str, reason: str) -> Any:
    """Run ``rebuild()`` (it reloads the world's model) with control stopped around it, and
    hold at the new state after; a ValueError it raises is refused as ``field``. Returns
    (its result, the resync's mark)."""
    arm = loop.arm
    if loop.mode is not Mode.STOPPED:
        arm.stop_control()
    try:
        result = rebuild()
    except ValueError as exc:
        raise LoopError(str(exc), field) from None
    finally:
        if loop.mode is not Mode.STOPPED:
            arm.start_control(ControlMode.TORQUE)
        mark = loop.resync(reason)
    return result, mark


@dataclass(frozen=True)
class LoadScene(OffLoop):
    """Load ``scene`` (drawn from ``seed``); returns (scene, the resync's mark)."""

    client: str
    scene: str
    seed: int | None

    def run(self, host: LoopHost) -> tuple[str, int]:
        sim = _sim(host)

        def load(loop: ControlLoop) -> tuple[str, int]:
            loop.lease.command(self.client)
            _, mark = _rebuilt(
                loop, lambda: sim.load_scene(self.scene, self.seed), "scene", "scene loaded"
            )
            return sim.scene_name, mark

        result: tuple[str, int] = host.loop.call(load, SCENE_TIMEOUT_S)
        return result


@dataclass(frozen=True)
class ApplyAppearance(OffLoop):
    """Rebuild the scene wearing the look of ``options``; returns (what the reply says of
    the look, the resync's mark)."""

    client: str
    options: AppearanceOptions

    def run(self, host: LoopHost) -> tuple[dict[str, Any], int]:
        sim = _sim(host)

        def apply(loop: ControlLoop) -> tuple[dict[str, Any], int]:
            loop.lease.command(self.client)
            look, mark = _rebuilt(
                loop, lambda: sim.apply_appearance(self.options), "parts", "appearance changed"
            )
            return {
                "randomized": look is not None,
                "parts": list(look.parts) if look is not None else [],
                "distractors": len(look.distractors) if look is not None else 0,
                "applied": look.summary() if look is not None else {},
            }, mark

        result: tuple[dict[str, Any], int] = host.loop.call(apply, SCENE_TIMEOUT_S)
        return result


@dataclass(frozen=True)
class Demonstrate(OffLoop):
    """On one loop tick: reset the scene from ``seed`` (``start``), switch to teach mode,
    tare the F/T sensor and let the simulated person of ``style`` take the handle for
    ``task``. Returns (scene, the resync's mark). The recording is not started here: the
    service starts it before the first state of the new world is published
    (``before_next_world``)."""

    client: str
    seed: int | None
    start: str
    style: str
    task: str

    def run(self, host: LoopHost) -> tuple[str, int]:
        sim, sensor = _sim(host), host.devices.force_torque
        _check_start(sim, self.start)

        def demonstrate(loop: ControlLoop) -> tuple[str, int]:
            loop.lease.command(self.client)
            sim.reset_simulation(self.seed, self.start)
            mark = loop.resync("simulation reset for a demonstration")
            loop.request_mode(Mode.TEACH)
            if sensor is not None:
                sensor.bias(1)  # just reset: nothing touches the hand but the grasped knob
            damping = loop.teach_damping().tolist()
            try:
                sim.start_demonstrator(self.style, self.seed, damping, self.task)
            except ValueError as exc:
                raise LoopError(str(exc), "style") from None
            return sim.scene_name, mark

        result: tuple[str, int] = host.loop.call(demonstrate, SCENE_TIMEOUT_S)
        return result


@dataclass(frozen=True)
class DemonstratorStatus(OffLoop):
    """The simulated demonstrator's status (``SimulationControl.demonstrator_status``)."""

    def run(self, host: LoopHost) -> dict[str, object]:
        return _sim(host).demonstrator_status()


@dataclass(frozen=True)
class MoveMechanism(OffLoop):
    """Move the mechanism across the table on the loop thread, between ticks (the robot's
    command goes on); returns the grasp's new position [m]."""

    client: str
    dx_m: float
    dy_m: float
    dyaw_rad: float

    def run(self, host: LoopHost) -> list[float]:
        sim = _sim(host)

        def move(loop: ControlLoop) -> list[float]:
            loop.lease.command(self.client)
            try:
                return sim.move_mechanism(self.dx_m, self.dy_m, self.dyaw_rad)
            except ValueError as exc:  # no mechanism, or the hand on it
                raise LoopError(str(exc), "move") from None

        result: list[float] = host.loop.call(move, LOOP_TIMEOUT_S)
        return result


@dataclass(frozen=True)
class SceneSnapshot(OffLoop):
    """The scene camera's picture, rendered in a process of its own while the loop runs on;
    returns (sim time [s], rgb8 image (height, width, 3))."""

    width: int
    height: int

    def run(self, host: LoopHost) -> tuple[float, Any]:
        try:
            return _sim(host).scene_snapshot(self.width, self.height)
        except ValueError as exc:
            raise LoopError(str(exc), "width") from None


@dataclass(frozen=True)
class GroundTruth(OffLoop):
    """The scene's ground truth (for experiments judging success; a policy never reads it)."""

    def run(self, host: LoopHost) -> dict[str, object]:
        return _sim(host).ground_truth()
