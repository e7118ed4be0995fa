"""The sim's ``srv/sim/*`` services (``sim/plugin/sim.proto``): reset, scene, appearance, the
simulated demonstrator and ground truth, for ``sim.plugin.daemon.SimPlugin``. Ground truth
is for experiments judging success; a policy never reads it.
"""

from __future__ import annotations

import math
import secrets
import threading
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from controller.daemon.dispatch import Service
from controller.daemon.requests import RequestError, choice, given
from controller.protocol import tether_pb2 as pb
from drivers.schema import validate
from drivers.spec_error import SpecError
from sim.appearance.look import AppearanceOptions
from sim.control import START_POSES
from sim.mechanisms.placement import MAX_SHIFT_M, MAX_TURN_RAD
from sim.plugin import sim_pb2 as spb
from sim.plugin.daemon import MAX_SEED, SCENE_TIMEOUT_S, SimPlugin
from sim.plugin.services import SIM_SERVICES
from sim.plugin.sim_requests import (
    ApplyAppearance,
    Demonstrate,
    DemonstratorStatus,
    GroundTruth,
    LoadScene,
    MoveMechanism,
    ResetScene,
    SceneSnapshot,
)

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon

#: How long a demonstration's recording may take to start once the scene is reset [s].
RECORDING_START_S = 5.0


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
    """The handlers: each checks its request here, asks the devices with a request of
    ``sim.plugin.sim_requests`` (``Daemon.off_loop``: in the loop process, or beside the loop
    of this one) and builds the reply."""

    def __init__(self, daemon: Daemon, plugin: SimPlugin) -> None:
        self.daemon = daemon
        self.plugin = plugin
        self._demo_events_sent = 0

    def _seed(self, request: Any) -> int | None:
        seed: int | None = given(request, "seed", None)
        if seed is not None and not 0 <= seed <= MAX_SEED:
            raise RequestError("seed", f"{seed} outside [0, {MAX_SEED}]")
        return seed

    def _state_seq(self, mark: int) -> int:
        """The ``seq`` after which every state shows the new world (``resync``'s mark)."""
        return self.daemon.loop.published_by(mark)

    def reset(self, request: spb.ResetRequest) -> spb.SceneReply:
        seed = self._seed(request)
        start = choice(request.start or "grasp", "start", START_POSES)
        scene, mark = self.daemon.off_loop(ResetScene(request.client, seed, start))
        return spb.SceneReply(scene=scene, seed=seed, state_seq=self._state_seq(mark))

    def scene(self, request: spb.SceneRequest) -> spb.SceneReply:
        scene, seed = given(request, "scene", None), self._seed(request)
        if scene is None:
            return spb.SceneReply(scene=self.daemon.description()["backend_info"]["scene"])
        request_ = LoadScene(request.client, scene, seed)
        loaded, mark = self.daemon.off_loop(request_, SCENE_TIMEOUT_S)
        return spb.SceneReply(scene=loaded, seed=seed, state_seq=self._state_seq(mark))

    def demonstrate(self, request: spb.DemonstrateRequest) -> spb.DemonstrateReply:
        """A kinesthetic demonstration by the simulated person, recorded: on one loop tick,
        reset the scene (with ``seed``), switch to teach mode, tare the F/T sensor and let
        the demonstrator take the handle; the recording starts before the first state of the
        reset scene goes out. Everything after follows from the seed, so a seeded
        demonstration is the same every time."""
        style = choice(request.style, "style", ("expert", "forceful"))
        task = choice(request.task or "open", "task", ("open", "grasp"))
        seed = self._seed(request)
        start = "free" if task == "grasp" else "grasp"
        metadata = {k: pb.MetadataRecord(entries=v.entries) for k, v in request.metadata.items()}
        recording = self.daemon.services.recording
        path, channels, records = recording.prepare(
            request.client, request.name, list(request.topics), metadata, request.overwrite
        )
        started: list[Any] = []
        ready = threading.Event()

        def start_recording() -> None:
            try:
                started.append(recording.start(path, channels, records))
            except Exception as exc:  # told to the client below, never into the pump
                started.append(exc)
            ready.set()

        cancel = self.daemon.loop.before_next_world(start_recording)
        try:
            scene, mark = self.daemon.off_loop(
                Demonstrate(request.client, seed, start, style, task), SCENE_TIMEOUT_S
            )
        except BaseException:
            if not cancel():  # the reset happened, and so did the recording's start
                ready.wait(RECORDING_START_S)
                self.daemon.recordings.stop(str(path))
            raise
        self._demo_events_sent = 0
        if not ready.wait(RECORDING_START_S):
            raise RequestError("name", "the recording did not start with the reset scene")
        if isinstance(started[0], Exception):
            raise started[0]
        return spb.DemonstrateReply(
            name=started[0].name,
            path=started[0].path,
            topics=started[0].topics,
            style=style,
            seed=seed,
            scene=scene,
            state_seq=self._state_seq(mark),
        )

    def demonstrator(self, request: spb.DemonstratorRequest) -> spb.DemonstratorReply:
        """The demonstrator's status; its new events go out on ``events`` (and so into the
        recording), stamped with the sim time at which they happened."""
        status = self.daemon.off_loop(DemonstratorStatus())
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
        move = MoveMechanism(
            request.client, request.dx_m, request.dy_m, math.radians(request.dyaw_deg)
        )
        return spb.MoveReply(grasp_position_m=self.daemon.off_loop(move))

    def snapshot(self, request: spb.SnapshotRequest) -> spb.SnapshotReply:
        """The scene camera's picture (``SimulationControl.scene_snapshot``), rendered in a
        process of its own while the loop runs on."""
        width, height = (request.width, request.height) if request.width else (320, 240)
        time_s, image = self.daemon.off_loop(SceneSnapshot(width, height), SCENE_TIMEOUT_S)
        return spb.SnapshotReply(width=width, height=height, rgb8=image.tobytes(), time_s=time_s)

    def ground_truth(self, request: spb.GroundTruthRequest) -> spb.GroundTruthReply:
        truth: dict[str, Any] = self.daemon.off_loop(GroundTruth())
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
        look, mark = self.daemon.off_loop(ApplyAppearance(request.client, options), SCENE_TIMEOUT_S)
        return spb.AppearanceReply(seed=options.seed, state_seq=self._state_seq(mark), **look)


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
