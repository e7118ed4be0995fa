"""The ``srv/*`` services: each takes a ``Request`` and answers a ``Reply``.

``controller.daemon.dispatch`` checks each query, routes it to its service's lane and answers
it; the handlers here read their fields and act. Anything that touches the arm's control runs
on the loop thread through ``ControlLoop.call``, with a bounded wait: a request the loop has
not taken by then is withdrawn, never applied late.

Services (payload fields in brackets, ``?`` optional) and their lanes:

=================  ============================================================== =======
info               robot, devices, keys, limits, skills, mode, recordings, clients quick
time               the daemon's wall clock [ns] and device clock [s]               quick
stats              loop timing, latency, memory [reset?]                           quick
mode               switch mode [mode: idle|teach|hold|twist]                       quick
stop               end any motion and hold [reason?]                               stop
skill/start        [skill: {type, id?, timeout_s?, max_force_n?, params?}]         quick
skill/abort        [id?]                                                           quick
skill/status       [id?]                                                           quick
gripper            [action: homing|move|grasp|stop, width_m, speed_m_per_s?,      gripper
                   force_n?, epsilon_inner_m?, epsilon_outer_m?, timeout_s?]
record/start       [name, topics?, metadata?, overwrite?]                          quick
record/stop        [name?, metadata?, at_time_s?]  (metadata known only at the     slow
                   end; stop at a device time, at most MAX_STOP_AHEAD_S ahead)
record/status      running recordings, and the files in the folder                 quick
record/fetch       [name, offset?, length?] a piece of a finished recording        quick
ft/bias            [samples?]                                                      slow
sim/reset          [seed?]                      (sim backends only)                quick
sim/scene          [scene?, seed?]              (sim backends only)                slow
                   both answer ``state_seq``: the states after it show the new world
sim/demonstrate    [style, seed?, name, topics?, metadata?]  reset, teach, record   slow
sim/demonstrator   status of the simulated demonstrator (active, done, opened)     quick
sim/ground_truth                                (sim only; never for policies)     quick
=================  ============================================================== =======

Recordings take a name in the daemon's recordings folder, never a path
(``controller.daemon.recording_files``).
"""

from __future__ import annotations

import os
import queue
import resource
import threading
import time
from concurrent.futures import Future
from pathlib import Path
from typing import TYPE_CHECKING, Any

import zenoh

from controller.daemon.dispatch import Dispatcher, Lane, Service
from controller.daemon.events import Kind
from controller.daemon.gripper import GripperCommand
from controller.daemon.loop import ControlLoop, LoopError
from controller.daemon.modes import REQUESTABLE_MODES, Mode
from controller.daemon.recording_files import MAX_PIECE_BYTES
from controller.daemon.requests import Fields, RequestError
from controller.daemon.skills.base import SkillSpecError
from controller.daemon.skills.registry import build_skill
from controller.protocol.topics import TOPIC_TYPES, resolve_topics
from drivers.arm import ControlMode

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon

#: How long a service waits for the loop to take its request [s].
LOOP_TIMEOUT_S = 5.0
#: Scene loads compile a model and restart the renderer.
SCENE_TIMEOUT_S = 60.0
#: How far ahead of the device clock a recording may be stopped [s], and how long (wall
#: clock) a stop waits for that time before it gives up and leaves the recording running [s].
MAX_STOP_AHEAD_S = 30.0
RECORD_STOP_TIMEOUT_S = 45.0
#: The gripper's lane: one worker may wait out a move while another takes a stop.
GRIPPER_LANE = Lane(workers=2, in_flight=4)


def rss_mb() -> dict[str, float]:
    """Resident memory of this process now and at its peak [MiB]."""
    current = 0.0
    try:
        with open("/proc/self/statm") as f:
            current = int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux
    return {"rss_mb": round(current, 1), "peak_rss_mb": round(peak, 1)}


def _metadata_records(metadata: dict[str, Any]) -> dict[str, dict[str, str]]:
    """A request's ``metadata`` field as MCAP metadata records (name -> strings)."""
    records: dict[str, dict[str, str]] = {}
    for name, record in metadata.items():
        if not isinstance(record, dict):
            raise RequestError(f"metadata.{name}", "expected an object of strings")
        records[str(name)] = {str(k): str(v) for k, v in record.items()}
    return records


class Services:
    """Args: daemon: the running daemon (devices, loop, recordings, config)."""

    def __init__(self, daemon: Daemon, session: zenoh.Session) -> None:
        self.daemon = daemon
        self.loop: ControlLoop = daemon.loop
        self._demo_lock = threading.Lock()
        self._demo_events_sent = 0
        services: dict[str, Service] = {
            "info": Service(self.info),
            "time": Service(self.time),
            "stats": Service(self.stats),
            "mode": Service(self.mode),
            "stop": Service(self.stop, "stop"),
            "skill/start": Service(self.skill_start),
            "skill/abort": Service(self.skill_abort),
            "skill/status": Service(self.skill_status),
            "gripper": Service(self.gripper, "gripper"),
            "record/start": Service(self.record_start),
            "record/stop": Service(self.record_stop, "slow"),
            "record/status": Service(self.record_status),
            "record/fetch": Service(self.record_fetch),
            "ft/bias": Service(self.ft_bias, "slow"),
        }
        if daemon.devices.simulation is not None:
            services |= {
                "sim/reset": Service(self.sim_reset),
                "sim/scene": Service(self.sim_scene, "slow"),
                "sim/ground_truth": Service(self.sim_ground_truth),
                "sim/demonstrate": Service(self.sim_demonstrate, "slow"),
                "sim/demonstrator": Service(self.sim_demonstrator),
            }
        self._dispatcher = Dispatcher(
            session,
            daemon.config.keys.srv(""),
            services,
            daemon.events,
            extra_lanes={"gripper": GRIPPER_LANE},
        )

    @property
    def names(self) -> list[str]:
        return self._dispatcher.names

    def close(self) -> None:
        self._dispatcher.close()

    # -- information --------------------------------------------------------------------------
    def info(self, client: str, f: Fields) -> dict[str, Any]:
        f.finish()
        return self.daemon.info()

    def time(self, client: str, f: Fields) -> dict[str, Any]:
        """The clocks now: a client on another host estimates its offset from the wall clock
        (half the round trip is the error), and stamps its twists in the daemon's clock."""
        f.finish()
        return {"wall_ns": time.time_ns(), "device_time_s": self.loop.now_s}

    def stats(self, client: str, f: Fields) -> dict[str, Any]:
        reset = f.boolean("reset", False)
        f.finish()
        report = self.loop.timing.report() | rss_mb()
        report["recordings"] = self.daemon.recordings.status()
        report["published"] = self.daemon.publication_counts()
        report["events"] = self.daemon.events.published
        report["cycle_collections"] = [
            {"freed": n, "ms": round(s * 1e3, 3)} for n, s in self.daemon.collections
        ]
        if reset:
            self.loop.call(lambda loop: loop.timing.reset(), LOOP_TIMEOUT_S)
        return report

    # -- motion ---------------------------------------------------------------------------------
    def mode(self, client: str, f: Fields) -> dict[str, Any]:
        mode = Mode(f.choice("mode", [m.value for m in REQUESTABLE_MODES]))
        f.finish()
        return dict(self.loop.call(lambda loop: loop.request_mode(mode), LOOP_TIMEOUT_S))

    def stop(self, client: str, f: Fields) -> dict[str, Any]:
        reason = f.string("reason", "", max_length=500)
        f.finish()
        who = f" by {client}" if client else ""

        def stop(loop: ControlLoop) -> dict[str, Any]:
            loop.stop_motion(f"stop{who}" + (f": {reason}" if reason else ""))
            return {"mode": loop.mode.value}

        return dict(self.loop.call(stop, LOOP_TIMEOUT_S, urgent=True))

    def skill_start(self, client: str, f: Fields) -> dict[str, Any]:
        spec = f.mapping("skill")
        f.finish()
        try:
            plan = build_skill(spec)
        except SkillSpecError as exc:
            raise SkillSpecError(f"skill.{exc.field}", exc.reason) from None

        try:
            return dict(self.loop.call(lambda loop: loop.start_skill(plan), LOOP_TIMEOUT_S))
        except LoopError as exc:
            if exc.origin == "SkillSpecError":  # the skill's own start() refused its params
                raise SkillSpecError(f"skill.params.{exc.field}", exc.reason) from None
            raise

    def skill_abort(self, client: str, f: Fields) -> dict[str, Any]:
        skill_id = f.string("id", None, max_length=64)
        f.finish()
        return dict(self.loop.call(lambda loop: loop.abort_skill(skill_id), LOOP_TIMEOUT_S))

    def skill_status(self, client: str, f: Fields) -> dict[str, Any]:
        skill_id = f.string("id", None, max_length=64)
        f.finish()
        status = self.loop.call(lambda loop: loop.runner.status(skill_id), LOOP_TIMEOUT_S)
        if status is None:
            raise RequestError(
                "id", f"no skill {skill_id!r} ran" if skill_id else "no skill ran yet"
            )
        return dict(status)

    # -- gripper --------------------------------------------------------------------------------
    def gripper(self, client: str, f: Fields) -> dict[str, Any]:
        service = self.daemon.gripper
        if service is None:
            raise RequestError("service", "this robot has no gripper")
        limits = service.gripper.limits
        action = f.choice("action", ["homing", "move", "grasp", "stop"])
        if action == "stop":
            f.finish()
            service.stop_motion()
            return {"ok": True, "state": service.state_dict()}
        command = GripperCommand(action)
        if action in ("move", "grasp"):
            command = GripperCommand(
                action,
                width_m=f.number("width_m", 0.0, limits.max_width_m, "m"),
                speed_m_per_s=f.number(
                    "speed_m_per_s", 1e-4, limits.max_speed_m_per_s, "m/s", default=0.05
                ),
            )
        if action == "grasp":
            command = GripperCommand(
                action,
                command.width_m,
                command.speed_m_per_s,
                force_n=f.number("force_n", 0.0, limits.max_force_n, "N", default=20.0),
                epsilon_inner_m=f.number(
                    "epsilon_inner_m", 0.0, limits.max_width_m, "m", default=0.005
                ),
                epsilon_outer_m=f.number(
                    "epsilon_outer_m", 0.0, limits.max_width_m, "m", default=0.005
                ),
            )
        timeout = f.number("timeout_s", 0.1, 60.0, "s", default=10.0)
        f.finish()
        command = GripperCommand(
            command.action,
            command.width_m,
            command.speed_m_per_s,
            command.force_n,
            command.epsilon_inner_m,
            command.epsilon_outer_m,
            timeout,
        )
        finished = threading.Event()
        outcome: dict[str, Any] = {}

        def done(ok: bool, state: dict[str, Any], error: str) -> None:
            outcome.update(ok=ok, state=state, error=error)
            finished.set()

        try:
            service.submit(command, done)
        except queue.Full:
            raise RequestError("action", "the gripper is busy: four commands are waiting") from None
        if not finished.wait(timeout + 5.0):
            raise RequestError(
                "timeout_s", f"the gripper did not finish within {timeout + 5.0:g} s"
            )
        if outcome["error"]:
            raise RequestError("action", outcome["error"])
        return {"ok": bool(outcome["ok"]), "state": outcome["state"]}

    # -- recording ------------------------------------------------------------------------------
    def _recording_request(
        self, client: str, f: Fields
    ) -> tuple[Path, dict[str, Any], dict[str, dict[str, str]]]:
        """Path, channels and metadata of a recording request, checked (nothing started)."""
        path = self.daemon.recording_folder.path(f.string("name", max_length=200))
        topics = f.strings("topics", None)
        metadata = f.mapping("metadata", {})
        overwrite = f.boolean("overwrite", False)
        keys = self.daemon.config.keys
        try:
            channels = resolve_topics(keys, topics)
        except ValueError as exc:
            raise RequestError("topics", str(exc).removeprefix("topics: ")) from None
        if path.exists() and not overwrite:
            raise RequestError("name", f"{path.name} exists; pass overwrite to replace it")
        records = {"tether.recording": self.daemon.recording_metadata(client)}
        records.update(_metadata_records(metadata))
        return path, channels, records

    def _start_recording(
        self, path: Path, channels: dict[str, Any], records: dict[str, dict[str, str]]
    ) -> dict[str, Any]:
        try:
            recorder = self.daemon.recordings.start(path, channels, records)
        except OSError as exc:
            raise RequestError("name", f"cannot write {path}: {exc.strerror or exc}") from None
        except ValueError as exc:
            raise RequestError("name", str(exc).removeprefix("path: ")) from None
        self.daemon.events.publish(
            Kind.INFO, "recorder", f"recording to {path}", {"path": str(path)}
        )
        return {"name": path.name, "path": str(recorder.path), "topics": sorted(recorder.keys)}

    def record_start(self, client: str, f: Fields) -> dict[str, Any]:
        request = self._recording_request(client, f)
        f.finish()
        return self._start_recording(*request)

    def record_stop(self, client: str, f: Fields) -> dict[str, Any]:
        name = f.string("name", None, max_length=200)
        metadata = f.mapping("metadata", {})
        at_time = f.number("at_time_s", 0.0, 1e9, default=None)
        f.finish()
        records = _metadata_records(metadata)
        path = None if name is None else str(self.daemon.recording_folder.path(name))
        if at_time is not None and at_time > self.loop.now_s + MAX_STOP_AHEAD_S:
            raise RequestError(
                "at_time_s",
                f"{at_time:g} s is more than {MAX_STOP_AHEAD_S:g} s past the device clock "
                f"({self.loop.now_s:.3f} s)",
            )
        try:
            if at_time is None:
                summary = self.daemon.recordings.stop(path, records)
            else:  # stop on the device clock: what is recorded does not hang on this request
                summary = self._detach_at(path, float(at_time)).close(metadata=records)
        except ValueError as exc:
            raise RequestError("name", str(exc).removeprefix("path: ")) from None
        self.daemon.events.publish(
            Kind.INFO, "recorder", f"recorded {summary.path}", summary.as_dict()
        )
        return summary.as_dict()

    def _detach_at(self, path: str | None, time_s: float) -> Any:
        """The recording at ``path``, taken off the topics on the first tick at or after
        device time ``time_s``. If that tick does not come within RECORD_STOP_TIMEOUT_S (the
        arm on its brakes, say), the stop is withdrawn and the recording goes on."""
        taken: Future[Any] = Future()

        def detach(loop: ControlLoop) -> None:
            if not taken.set_running_or_notify_cancel():
                return  # withdrawn: the request timed out
            try:
                taken.set_result(self.daemon.recordings.detach(path))
            except ValueError as exc:
                taken.set_exception(exc)

        self.loop.call(lambda loop: loop.at_time(time_s, detach), LOOP_TIMEOUT_S)
        try:
            return taken.result(RECORD_STOP_TIMEOUT_S)
        except TimeoutError:
            if not taken.cancel():  # it was taken off just now
                return taken.result()
            raise RequestError(
                "at_time_s",
                f"device time {time_s:g} s not reached within {RECORD_STOP_TIMEOUT_S:g} s "
                f"(now {self.loop.now_s:.3f} s); the recording goes on",
            ) from None

    def record_status(self, client: str, f: Fields) -> dict[str, Any]:
        f.finish()
        folder = self.daemon.recording_folder
        return {
            "recordings": self.daemon.recordings.status(),
            "folder": str(folder.root),
            "files": folder.listing(),
            "topics": list(TOPIC_TYPES),
        }

    def record_fetch(self, client: str, f: Fields) -> dict[str, Any]:
        """A piece of a finished recording (the reply's ``data``)."""
        name = f.string("name", max_length=200)
        offset = f.integer("offset", 0, 1 << 50, default=0)
        length = f.integer("length", 1, MAX_PIECE_BYTES, default=MAX_PIECE_BYTES)
        f.finish()
        path = self.daemon.recording_folder.path(name)
        if self.daemon.recordings.is_recording(str(path)):
            raise RequestError("name", f"{name} is still being recorded; stop it first")
        data, size = self.daemon.recording_folder.piece(name, offset, length)
        return {"name": name, "offset": offset, "size": size, "_data": data}

    # -- sensors --------------------------------------------------------------------------------
    def ft_bias(self, client: str, f: Fields) -> dict[str, Any]:
        sensor = self.daemon.devices.force_torque
        if sensor is None:
            raise RequestError("service", "this robot has no F/T sensor")
        samples = f.integer("samples", 1, 10_000, default=100)
        f.finish()
        sensor.bias(samples)
        sample = sensor.read(timeout_s=0.5)
        return {
            "samples": samples,
            "force_n": sample.force_n.tolist(),
            "torque_nm": sample.torque_nm.tolist(),
        }

    # -- simulation -------------------------------------------------------------------------------
    def sim_reset(self, client: str, f: Fields) -> dict[str, Any]:
        seed = f.integer("seed", 0, 2**63 - 1, default=None)
        f.finish()
        sim = self.daemon.devices.simulation
        assert sim is not None

        def reset(loop: ControlLoop) -> dict[str, Any]:
            sim.reset_simulation(seed)
            state_seq = loop.after_world_change()
            return {"scene": sim.scene_name, "seed": seed, "state_seq": state_seq}

        return dict(self.loop.call(reset, LOOP_TIMEOUT_S))

    def sim_scene(self, client: str, f: Fields) -> dict[str, Any]:
        scene = f.string("scene", None)
        seed = f.integer("seed", 0, 2**63 - 1, default=None)
        f.finish()
        sim = self.daemon.devices.simulation
        assert sim is not None
        if scene is None:
            return {"scene": sim.scene_name}

        def load(loop: ControlLoop) -> dict[str, Any]:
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
                state_seq = loop.after_world_change()
            return {"scene": sim.scene_name, "seed": seed, "state_seq": state_seq}

        return dict(self.loop.call(load, SCENE_TIMEOUT_S))

    def sim_demonstrate(self, client: str, f: Fields) -> dict[str, Any]:
        """A kinesthetic demonstration by the simulated person, recorded: on one loop tick,
        reset the scene (with ``seed``), switch to teach mode, tare the F/T sensor, start
        the recording and let the demonstrator take the handle. Everything after follows
        from the seed, so a seeded demonstration is the same every time."""
        style = f.choice("style", ("expert", "forceful"))
        seed = f.integer("seed", 0, 2**63 - 1, default=None)
        path, channels, records = self._recording_request(client, f)
        f.finish()
        sim = self.daemon.devices.simulation
        sensor = self.daemon.devices.force_torque
        assert sim is not None

        def demonstrate(loop: ControlLoop) -> dict[str, Any]:
            sim.reset_simulation(seed)
            state_seq = loop.after_world_change()
            loop.request_mode(Mode.TEACH)
            if sensor is not None:
                sensor.bias(1)  # just reset: nothing touches the hand but the grasped knob
            answer = self._start_recording(path, channels, records)
            self._demo_events_sent = 0
            try:
                sim.start_demonstrator(style, seed, loop.teach_damping().tolist())
            except ValueError as exc:
                self.daemon.recordings.stop(str(path))
                raise RequestError("style", str(exc)) from None
            return {
                **answer,
                "style": style,
                "seed": seed,
                "scene": sim.scene_name,
                "state_seq": state_seq,
            }

        return dict(self.loop.call(demonstrate, SCENE_TIMEOUT_S))

    def sim_demonstrator(self, client: str, f: Fields) -> dict[str, Any]:
        """The demonstrator's status; its new events go out on ``events`` (and so into the
        recording), stamped with the sim time at which they happened."""
        f.finish()
        sim = self.daemon.devices.simulation
        assert sim is not None
        status = dict(sim.demonstrator_status())
        events = status.get("events", [])
        assert isinstance(events, list)
        with self._demo_lock:
            for event in events[self._demo_events_sent :]:
                self.daemon.events.publish(
                    Kind.INFO,
                    "demonstrator",
                    str(event["message"]),
                    {"phase": event["phase"]},
                    time_s=float(event["time_s"]),
                )
            self._demo_events_sent = len(events)
        return status

    def sim_ground_truth(self, client: str, f: Fields) -> dict[str, Any]:
        f.finish()
        sim = self.daemon.devices.simulation
        assert sim is not None
        return dict(sim.ground_truth())
