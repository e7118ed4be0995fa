"""The sim's ``srv/sim/*`` services (``sim/plugin/sim.proto``): reset, scene, appearance, the
simulated demonstrator and ground truth, for ``sim.plugin.daemon.SimPlugin``. Ground truth
is for experiments judging success; a policy never reads it.
"""

from __future__ import annotations

import math
import secrets
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from controller.daemon.dispatch import Service
from controller.daemon.loop import ControlLoop
from controller.daemon.modes import Mode
from controller.daemon.requests import RequestError, choice, given
from controller.protocol import tether_pb2 as pb
from drivers.arm import ControlMode
from drivers.schema import validate
from drivers.spec_error import SpecError
from sim.appearance.look import AppearanceOptions
from sim.control import START_POSES
from sim.mechanisms.placement import MAX_SHIFT_M, MAX_TURN_RAD
from sim.plugin import sim_pb2 as spb
from sim.plugin.daemon import LOOP_TIMEOUT_S, MAX_SEED, SCENE_TIMEOUT_S, SimPlugin
from sim.plugin.services import SIM_SERVICES

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon


def sim_services(daemon: Daemon, plugin: SimPlugin) -> Mapping[str, Service]:
    services = _SimServices(daemon, plugin)
    handlers = {
        "sim/reset": (services.reset, "quick"),
        "sim/scene": (services.scene, "slow"),
        "sim/demonstrate": (services.demonstrate, "slow"),
        "sim/demonstrator": (services.demonstrator, "quick"),
        "sim/ground_truth": (services.ground_truth, "quick"),
        "sim/appearance": (services.appearance, "slow"),
        "sim/move": (services.move, "quick"),
        "sim/snapshot": (services.snapshot, "slow"),
    }
    return {
        name: Service(handler, SIM_SERVICES[name][0], lane)  # type: ignore[arg-type]
        for name, (handler, lane) in handlers.items()
    }


class _SimServices:
    def __init__(self, daemon: Daemon, plugin: SimPlugin) -> None:
        self.daemon = daemon
        self.plugin = plugin
        assert isinstance(daemon.loop, ControlLoop)  # offered with the loop in process only
        self.loop: ControlLoop = daemon.loop
        self._demo_events_sent = 0

    def _seed(self, request: Any) -> int | None:
        seed: int | None = given(request, "seed", None)
        if seed is not None and not 0 <= seed <= MAX_SEED:
            raise RequestError("seed", f"{seed} outside [0, {MAX_SEED}]")
        return seed

    def _start(self, start: str) -> str:
        start = choice(start or "grasp", "start", START_POSES)
        if start == "free" and not self.plugin.sim.has_mechanism:
            raise RequestError("start", f"scene {self.plugin.sim.scene_name!r} has no mechanism")
        return start

    def reset(self, request: spb.ResetRequest) -> spb.SceneReply:
        seed, sim = self._seed(request), self.plugin.sim
        start = self._start(request.start)

        def reset(loop: ControlLoop) -> spb.SceneReply:
            loop.lease.command(request.client)
            sim.reset_simulation(seed, start)
            state_seq = loop.resync("simulation reset")
            return spb.SceneReply(scene=sim.scene_name, seed=seed, state_seq=state_seq)

        reply: spb.SceneReply = self.loop.call(reset, LOOP_TIMEOUT_S)
        return reply

    def scene(self, request: spb.SceneRequest) -> spb.SceneReply:
        scene, seed, sim = given(request, "scene", None), self._seed(request), self.plugin.sim
        if scene is None:
            return spb.SceneReply(scene=sim.scene_name)

        def load(loop: ControlLoop) -> spb.SceneReply:
            loop.lease.command(request.client)
            arm = loop.arm
            if loop.mode is not Mode.STOPPED:
                arm.stop_control()
            try:
                sim.load_scene(scene, seed)
            except ValueError as exc:
                raise RequestError("scene", str(exc)) from None
            finally:
                if loop.mode is not Mode.STOPPED:
                    arm.start_control(ControlMode.TORQUE)
                state_seq = loop.resync("scene loaded")
            return spb.SceneReply(scene=sim.scene_name, seed=seed, state_seq=state_seq)

        reply: spb.SceneReply = self.loop.call(load, SCENE_TIMEOUT_S)
        return reply

    def demonstrate(self, request: spb.DemonstrateRequest) -> spb.DemonstrateReply:
        """A kinesthetic demonstration by the simulated person, recorded: on one loop tick,
        reset the scene (with ``seed``), switch to teach mode, tare the F/T sensor, start
        the recording and let the demonstrator take the handle. Everything after follows
        from the seed, so a seeded demonstration is the same every time."""
        style = choice(request.style, "style", ("expert", "forceful"))
        task = choice(request.task or "open", "task", ("open", "grasp"))
        seed, sim = self._seed(request), self.plugin.sim
        start = self._start("free" if task == "grasp" else "grasp")
        metadata = {k: pb.MetadataRecord(entries=v.entries) for k, v in request.metadata.items()}
        recording = self.daemon.services.recording
        path, channels, records = recording.prepare(
            request.client, request.name, list(request.topics), metadata, request.overwrite
        )
        sensor = self.daemon.devices.force_torque

        def demonstrate(loop: ControlLoop) -> spb.DemonstrateReply:
            loop.lease.command(request.client)
            sim.reset_simulation(seed, start)
            state_seq = loop.resync("simulation reset for a demonstration")
            loop.request_mode(Mode.TEACH)
            if sensor is not None:
                sensor.bias(1)  # just reset: nothing touches the hand but the grasped knob
            started = recording.start(path, channels, records)
            self._demo_events_sent = 0
            try:
                sim.start_demonstrator(style, seed, loop.teach_damping().tolist(), task)
            except ValueError as exc:
                self.daemon.recordings.stop(str(path))
                raise RequestError("style", str(exc)) from None
            return spb.DemonstrateReply(
                name=started.name,
                path=started.path,
                topics=started.topics,
                style=style,
                seed=seed,
                scene=sim.scene_name,
                state_seq=state_seq,
            )

        reply: spb.DemonstrateReply = self.loop.call(demonstrate, SCENE_TIMEOUT_S)
        return reply

    def demonstrator(self, request: spb.DemonstratorRequest) -> spb.DemonstratorReply:
        """The demonstrator's status; its new events go out on ``events`` (and so into the
        recording), stamped with the sim time at which they happened."""
        status = self.plugin.sim.demonstrator_status()
        events = status.get("events", [])
        assert isinstance(events, list)
        for event in events[self._demo_events_sent :]:
            self.daemon.events.publish(
                pb.Event.Kind.INFO,
                "demonstrator",
                str(event["message"]),
                {"phase": event["phase"]},
                time_s=float(event["time_s"]),
            )
        self._demo_events_sent = len(events)
        return spb.DemonstratorReply(
            active=bool(status["active"]),
            done=bool(status["done"]),
            opened=bool(status["opened"]),
            events=[
                spb.DemonstratorEvent(
                    time_s=float(e["time_s"]), phase=str(e["phase"]), message=str(e["message"])
                )
                for e in events
            ],
        )

    def move(self, request: spb.MoveRequest) -> spb.MoveReply:
        """Move the mechanism across the table (``SimulationControl.move_mechanism``), on
        the loop's thread between ticks; the robot's command goes on."""
        limits = {
            "dx_m": (request.dx_m, MAX_SHIFT_M),
            "dy_m": (request.dy_m, MAX_SHIFT_M),
            "dyaw_deg": (request.dyaw_deg, math.degrees(MAX_TURN_RAD)),
        }
        for name, (value, limit) in limits.items():
            if not math.isfinite(value) or abs(value) > limit:
                raise RequestError(name, f"{value} is not a finite move within ±{limit:g}")
        sim = self.plugin.sim

        def move(loop: ControlLoop) -> spb.MoveReply:
            loop.lease.command(request.client)
            try:
                grasp = sim.move_mechanism(
                    request.dx_m, request.dy_m, math.radians(request.dyaw_deg)
                )
            except ValueError as exc:  # no mechanism, or the hand on it
                raise RequestError("move", str(exc)) from None
            return spb.MoveReply(grasp_position_m=grasp)

        reply: spb.MoveReply = self.loop.call(move, LOOP_TIMEOUT_S)
        return reply

    def snapshot(self, request: spb.SnapshotRequest) -> spb.SnapshotReply:
        """The scene camera's picture (``SimulationControl.scene_snapshot``), rendered in a
        process of its own while the loop runs on."""
        width, height = (request.width, request.height) if request.width else (320, 240)
        try:
            time_s, image = self.plugin.sim.scene_snapshot(width, height)
        except ValueError as exc:
            raise RequestError("width", str(exc)) from None
        return spb.SnapshotReply(width=width, height=height, rgb8=image.tobytes(), time_s=time_s)

    def ground_truth(self, request: spb.GroundTruthRequest) -> spb.GroundTruthReply:
        truth: dict[str, Any] = self.plugin.sim.ground_truth()
        frame = truth.get("grasp_frame") or []
        return spb.GroundTruthReply(
            scene=str(truth["scene"]),
            time_s=float(truth["time_s"]),
            mechanism=str(truth.get("mechanism", "")),
            type=str(truth.get("type", "")),
            joints={str(k): float(v) for k, v in dict(truth.get("joints") or {}).items()},
            is_open=bool(truth.get("is_open", False)),
            grasp_frame=[float(v) for row in frame for v in row],
            grasped=bool(truth.get("grasped", False)),
            fingers_on_knob=int(truth.get("fingers_on_knob", 0)),
        )

    def appearance(self, request: spb.AppearanceRequest) -> spb.AppearanceReply:
        """Rebuild the scene wearing a look drawn from ``seed`` (or its own), on one loop
        call: control stops, the world reloads keeping its state, and the loop holds the
        arm where it is (``SimulationControl.apply_appearance``)."""
        seed = self._seed(request)
        options = _appearance_options(request, secrets.randbits(63) if seed is None else seed)
        sim = self.plugin.sim

        def apply(loop: ControlLoop) -> spb.AppearanceReply:
            loop.lease.command(request.client)
            arm = loop.arm
            if loop.mode is not Mode.STOPPED:
                arm.stop_control()
            try:
                look = sim.apply_appearance(options)
            except ValueError as exc:  # a knob asked of a scene without one
                raise RequestError("parts", str(exc)) from None
            finally:
                if loop.mode is not Mode.STOPPED:
                    arm.start_control(ControlMode.TORQUE)
                state_seq = loop.resync("appearance changed")
            return spb.AppearanceReply(
                seed=options.seed,
                randomized=look is not None,
                parts=list(look.parts) if look is not None else [],
                distractors=len(look.distractors) if look is not None else 0,
                applied=look.summary() if look is not None else {},
                state_seq=state_seq,
            )

        reply: spb.AppearanceReply = self.loop.call(apply, SCENE_TIMEOUT_S)
        return reply


def _appearance_options(request: spb.AppearanceRequest, seed: int) -> AppearanceOptions:
    """The request's options, checked; a RequestError names the bad field."""
    if not request.randomize and (request.distractors or request.parts):
        field = "distractors" if request.distractors else "parts"
        raise RequestError(field, "only with randomize (the scene's own look has none)")
    document: dict[str, Any] = {
        "seed": seed,
        "randomize": request.randomize,
        "distractors": request.distractors,
    }
    if request.parts:
        document["parts"] = tuple(request.parts)
    try:
        return validate(AppearanceOptions, document)
    except SpecError as exc:
        raise RequestError(exc.field, exc.reason) from None
