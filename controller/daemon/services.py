"""The ``srv/*`` queryables: each takes a ``Request`` and answers a ``Reply``.

One pull-mode queryable on ``srv/**`` feeds a dispatcher thread, which hands each query to a
small worker pool (a gripper move or a scene load takes seconds and must not hold up a mode
switch). At most ``MAX_IN_FLIGHT`` queries are handled at once; beyond that the reply is
"busy", so a flood of queries costs bounded memory and threads. Anything that touches the
arm's control runs on the loop thread through ``ControlLoop.call``.

A malformed request, an unknown service or field, a bad value or a rejected skill gets
``Reply(ok=False, error, error_field)`` and a REJECTED event; nothing of it is applied.

Services (payload fields in brackets, ``?`` optional):

=================  ==============================================================
info               robot, devices, keys, limits, skills, mode, recordings, clients
stats              loop timing, latency, memory [reset?]
mode               switch mode [mode: idle|teach|hold|twist]
stop               end any motion and hold [reason?]
skill/start        [skill: {type, id?, timeout_s?, max_force_n?, params?}]
skill/abort        [id?]
skill/status       [id?]
gripper            [action: homing|move|grasp|stop, width_m, speed_m_per_s?, force_n?,
                   epsilon_inner_m?, epsilon_outer_m?, timeout_s?]; answers when done
record/start       [path, topics?, metadata?, overwrite?]
record/stop        [path?, metadata?, at_time_s?]  (metadata known only at the end; stop at
                   a device time)
record/status
ft/bias            [samples?]
sim/reset          [seed?]                      (sim backends only)
sim/scene          [scene?, seed?]              (sim backends only; no scene: the current)
                   both answer ``state_seq``: the states after it show the new world
sim/demonstrate    [style, seed?, path, topics?, metadata?]   reset, teach mode, record, demo
sim/demonstrator   status of the simulated demonstrator (active, done, opened, events)
sim/ground_truth                                (sim only; for experiments, never policies)
=================  ==============================================================
"""

from __future__ import annotations

import json
import os
import queue
import resource
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING, Any

import zenoh

from controller.daemon.events import Kind
from controller.daemon.gripper import GripperCommand
from controller.daemon.loop import ControlLoop, LoopError
from controller.daemon.modes import REQUESTABLE_MODES, Mode
from controller.daemon.requests import Fields, RequestError, decode_request
from controller.daemon.skills.base import SkillSpecError
from controller.daemon.skills.registry import build_skill
from controller.protocol import tether_pb2 as pb
from controller.protocol.topics import TOPIC_TYPES, resolve_topics
from drivers.arm import ControlMode
from drivers.errors import DriverError

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon

MAX_IN_FLIGHT = 16
WORKERS = 4
#: How long a service waits for the loop to take its request [s].
LOOP_TIMEOUT_S = 5.0
#: Scene loads compile a model and restart the renderer.
SCENE_TIMEOUT_S = 60.0

Handler = Callable[[str, Fields], dict[str, Any]]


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


#: How long a stop at a device time may wait for that time (fast pace or real time) [s].
RECORD_STOP_TIMEOUT_S = 120.0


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
        self._prefix = daemon.config.keys.srv("")
        self._demo_lock = threading.Lock()
        self._demo_events_sent = 0
        self._handlers: dict[str, Handler] = {
            "info": self.info,
            "stats": self.stats,
            "mode": self.mode,
            "stop": self.stop,
            "skill/start": self.skill_start,
            "skill/abort": self.skill_abort,
            "skill/status": self.skill_status,
            "gripper": self.gripper,
            "record/start": self.record_start,
            "record/stop": self.record_stop,
            "record/status": self.record_status,
            "ft/bias": self.ft_bias,
        }
        if daemon.devices.simulation is not None:
            self._handlers |= {
                "sim/reset": self.sim_reset,
                "sim/scene": self.sim_scene,
                "sim/ground_truth": self.sim_ground_truth,
                "sim/demonstrate": self.sim_demonstrate,
                "sim/demonstrator": self.sim_demonstrator,
            }
        self._queryable = session.declare_queryable(
            self._prefix + "**", zenoh.handlers.FifoChannel(64)
        )
        self._queries = self._queryable.handler  # block on the channel (see controller.streams)
        self._pool = ThreadPoolExecutor(WORKERS, thread_name_prefix="srv")
        self._slots = threading.BoundedSemaphore(MAX_IN_FLIGHT)
        self._thread = threading.Thread(target=self._dispatch, name="srv-dispatch", daemon=True)
        self._thread.start()

    @property
    def names(self) -> list[str]:
        return sorted(self._handlers)

    # -- dispatch ---------------------------------------------------------------------------
    def _dispatch(self) -> None:
        while True:
            try:
                query = self._queries.recv()
            except zenoh.ZError:  # the queryable was undeclared: shutting down
                return
            if not self._slots.acquire(blocking=False):
                self._reply(query, "", error=RequestError("", "busy: too many requests in flight"))
                continue
            try:
                self._pool.submit(self._handle, query)
            except RuntimeError:  # the pool is shut down
                self._slots.release()
                return

    def _handle(self, query: zenoh.Query) -> None:
        try:
            key = str(query.key_expr)
            name = key[len(self._prefix) :] if key.startswith(self._prefix) else ""
            if any(c in name for c in "*$") or not name:
                self._reply(query, key, error=RequestError("key", f"{key} is not a service key"))
                return
            handler = self._handlers.get(name)
            source = f"srv/{name}" if handler is not None else "srv/unknown"
            try:
                if handler is None:
                    raise RequestError(
                        "service", f"no service {name!r}; services: {', '.join(self.names)}"
                    )
                payload = query.payload.to_bytes() if query.payload is not None else b""
                client, data = decode_request(payload)
                fields = Fields(data)
                result = handler(client, fields)
            except (RequestError, SkillSpecError, LoopError, ValueError, TimeoutError) as exc:
                field = getattr(exc, "field", "")
                reason = getattr(exc, "reason", None) or str(exc) or type(exc).__name__
                self.daemon.events.reject(source, field, reason)
                self._reply(query, key, error=RequestError(field, reason))
                return
            except DriverError as exc:
                self._reply(query, key, error=RequestError(getattr(exc, "field", ""), str(exc)))
                return
            self._reply(query, key, result=result)
        except Exception as exc:  # a bug in one service must not take the dispatcher down
            self._reply(query, "", error=RequestError("", f"internal error: {exc!r}"))
        finally:
            self._slots.release()

    def _reply(
        self,
        query: zenoh.Query,
        key: str,
        result: dict[str, Any] | None = None,
        error: RequestError | None = None,
    ) -> None:
        if error is not None:
            reply = pb.Reply(ok=False, error=str(error), error_field=error.field)
        else:
            reply = pb.Reply(ok=True, payload_json=json.dumps(result or {}, default=_jsonable))
        concrete = key if key and not any(c in key for c in "*$") else self._prefix + "error"
        try:
            query.reply(concrete, reply.SerializeToString())
        except zenoh.ZError:
            pass  # the querier went away
        finally:
            query.drop()

    def close(self) -> None:
        self._queryable.undeclare()
        self._thread.join(2.0)
        self._pool.shutdown(wait=False, cancel_futures=True)

    # -- information --------------------------------------------------------------------------
    def info(self, client: str, f: Fields) -> dict[str, Any]:
        f.finish()
        return self.daemon.info()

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

        return dict(self.loop.call(stop, LOOP_TIMEOUT_S))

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
    def _resolve_path(self, text: str) -> Path:
        path = Path(text).expanduser()
        if not path.is_absolute():
            path = self.daemon.config.record_dir / path
        if path.suffix != ".mcap":
            raise RequestError("path", f"{text!r} must end in .mcap")
        return path.resolve()

    def _recording_request(
        self, client: str, f: Fields
    ) -> tuple[Path, Any, dict[str, dict[str, str]]]:
        """Path, channels and metadata of a recording request, checked (nothing started)."""
        path = self._resolve_path(f.string("path"))
        topics = f.strings("topics", None)
        metadata = f.mapping("metadata", {})
        overwrite = f.boolean("overwrite", False)
        keys = self.daemon.config.keys
        try:
            channels = resolve_topics(keys, topics)
        except ValueError as exc:
            raise RequestError("topics", str(exc).removeprefix("topics: ")) from None
        if path.exists() and not overwrite:
            raise RequestError("path", f"{path} exists; pass overwrite to replace it")
        records = {"tether.recording": self.daemon.recording_metadata(client)}
        records.update(_metadata_records(metadata))
        return path, channels, records

    def _start_recording(
        self, path: Path, channels: Any, records: dict[str, dict[str, str]]
    ) -> dict[str, Any]:
        try:
            recorder = self.daemon.recordings.start(path, channels, records)
        except OSError as exc:
            raise RequestError("path", f"cannot write {path}: {exc.strerror or exc}") from None
        self.daemon.events.publish(
            Kind.INFO, "recorder", f"recording to {path}", {"path": str(path)}
        )
        return {"path": str(recorder.path), "topics": sorted(recorder.keys)}

    def record_start(self, client: str, f: Fields) -> dict[str, Any]:
        request = self._recording_request(client, f)
        f.finish()
        return self._start_recording(*request)

    def record_stop(self, client: str, f: Fields) -> dict[str, Any]:
        text = f.string("path", None)
        metadata = f.mapping("metadata", {})
        at_time = f.number("at_time_s", 0.0, 1e9, default=None)
        f.finish()
        records = _metadata_records(metadata)
        path = None if text is None else str(self._resolve_path(text))
        try:
            if at_time is None:
                summary = self.daemon.recordings.stop(path, records)
            else:  # stop on the device clock: what is recorded does not hang on this request
                summary = self._detach_at(path, float(at_time)).close(metadata=records)
        except ValueError as exc:
            raise RequestError("path", str(exc).removeprefix("path: ")) from None
        self.daemon.events.publish(
            Kind.INFO, "recorder", f"recorded {summary.path}", summary.as_dict()
        )
        return summary.as_dict()

    def _detach_at(self, path: str | None, time_s: float) -> Any:
        taken: Future[Any] = Future()

        def detach(loop: ControlLoop) -> None:
            try:
                taken.set_result(self.daemon.recordings.detach(path))
            except ValueError as exc:
                taken.set_exception(exc)

        self.loop.call(lambda loop: loop.at_time(time_s, detach))
        return taken.result(RECORD_STOP_TIMEOUT_S)

    def record_status(self, client: str, f: Fields) -> dict[str, Any]:
        f.finish()
        return {"recordings": self.daemon.recordings.status(), "topics": list(TOPIC_TYPES)}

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


def _jsonable(value: object) -> object:
    """JSON fallback for numpy scalars and arrays in service answers."""
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return tolist()
    return str(value)
