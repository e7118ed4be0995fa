"""The client library of the controller daemon, for learning, vision and the command line.

::

    from controller.client import TetherClient

    with TetherClient() as robot:                 # raises DaemonNotFoundError if none answers
        state = robot.state(timeout_s=1.0)        # RobotState: q, ee_pose, force_base, ...
        robot.run_skill({"type": "move_to_pose",
                         "params": {"offset_m": [0.0, 0.0, -0.05]}}, timeout_s=10)
        with robot.twist_streamer() as stream:    # cmd/twist with deadlines
            for _ in range(100):
                stream.send([0.02, 0, 0, 0, 0, 0]); time.sleep(0.01)
        robot.start_recording("demo.mcap"); ...; robot.stop_recording()
        robot.fetch_recording("demo.mcap", "out/demo.mcap")   # from the daemon's folder

Everything goes over zenoh (``controller.transport``: a peer on loopback by default). A
client never sits in the 1 kHz loop: it streams targets with deadlines or uploads skills.
Requests raise RequestRejectedError (with the field the daemon named) when the daemon
refuses them, and DaemonNotFoundError when no daemon answers.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import socket
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import zenoh

from controller.protocol import tether_pb2 as pb
from controller.protocol.keys import Keys
from controller.protocol.wire import WireError, encoding_of, parse
from controller.streams import Event, RobotState, Stream, TwistStreamer
from controller.transport import TransportConfig

__all__ = [
    "ClientError",
    "DaemonNotFoundError",
    "Event",
    "RequestRejectedError",
    "RobotState",
    "SkillFailedError",
    "SkillResult",
    "SkillTimeoutError",
    "TetherClient",
    "TwistStreamer",
]

#: How long a request waits for its reply by default [s].
REQUEST_TIMEOUT_S = 5.0
#: Round trips to ``srv/time`` for the clock offset (the one with the shortest wins).
CLOCK_PROBES = 5


class ClientError(Exception):
    """Base of the client's errors."""


class DaemonNotFoundError(ClientError, ConnectionError):
    """No controller daemon answered for this robot."""


class RequestRejectedError(ClientError, ValueError):
    """The daemon refused a request; nothing of it was applied."""

    def __init__(self, service: str, error: str, field: str = "") -> None:
        super().__init__(f"srv/{service} rejected: {error}")
        self.service = service
        self.error = error
        self.field = field


@dataclass(frozen=True)
class SkillResult:
    """How a skill run ended (times device clock [s])."""

    id: str
    type: str
    status: str
    message: str
    result: dict[str, Any]
    started_s: float
    ended_s: float | None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SkillResult:
        return cls(
            str(d.get("id", "")),
            str(d.get("type", "")),
            str(d.get("status", "")),
            str(d.get("message", "")),
            dict(d.get("result") or {}),
            float(d.get("started_s") or 0.0),
            None if d.get("ended_s") is None else float(d["ended_s"]),
        )

    @property
    def ok(self) -> bool:
        return self.status == "done"


class SkillFailedError(ClientError):
    """A skill ended failed or aborted; ``result`` says how."""

    def __init__(self, result: SkillResult) -> None:
        super().__init__(f"skill {result.id} {result.status}: {result.message}")
        self.result = result


class SkillTimeoutError(ClientError, TimeoutError):
    """A skill did not end within the client's timeout (the client aborted it)."""


def _client_name() -> str:
    host = re.sub(r"[^A-Za-z0-9_-]", "-", socket.gethostname())[:32] or "host"
    return f"{host}-{os.getpid()}-{secrets.token_hex(3)}"


class TetherClient:
    """Args:
    robot: The robot's name in the keys (``tether/<robot>/``).
    transport: How to reach the daemon (default: loopback peer).
    name: This client's name in events and liveliness (default: host-pid-random).
    connect_timeout_s: How long to wait for the daemon to be seen [s].
    """

    def __init__(
        self,
        robot: str = "panda",
        transport: TransportConfig | None = None,
        name: str | None = None,
        connect_timeout_s: float = 5.0,
    ) -> None:
        self.keys = Keys(robot)
        self.name = name or _client_name()
        if not re.fullmatch(r"[A-Za-z0-9_-]{1,96}", self.name):
            raise ValueError(f"name: {self.name!r} may hold letters, digits, '_' and '-'")
        self._transport = transport or TransportConfig()
        self.session = self._transport.open("client")
        self._state: Stream[RobotState] | None = None
        # The last state published before the last sim reset or scene load asked here.
        self._world_changed_after_seq = 0
        self._stop_publisher: zenoh.Publisher | None = None
        self._clock_offset_ns: int | None = None
        try:
            self._wait_for_daemon(connect_timeout_s)
            self._token: zenoh.LivelinessToken | None = self.session.liveliness().declare_token(
                self.keys.alive_client(self.name)
            )
        except BaseException:
            self.session.close()
            raise

    def _wait_for_daemon(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while True:
            replies = self.session.liveliness().get(self.keys.alive_daemon, timeout=0.25)
            if any(reply.ok is not None for reply in replies):
                return
            if time.monotonic() > deadline:
                where = self._transport.where("client")
                raise DaemonNotFoundError(
                    f"no tether controller for robot {self.keys.robot!r} seen within "
                    f"{timeout_s:g} s at {where}; is `tether controller` running "
                    "(with the same --robot and zenoh endpoints)?"
                )
            time.sleep(0.05)

    # -- plumbing -------------------------------------------------------------------------------
    def request(
        self,
        service: str,
        fields: Mapping[str, Any] | None = None,
        timeout_s: float = REQUEST_TIMEOUT_S,
    ) -> dict[str, Any]:
        """Call ``srv/<service>`` with ``fields``; returns the answer's fields. Raises
        RequestRejectedError or DaemonNotFoundError."""
        return self._call(service, fields, timeout_s)[0]

    def _call(
        self, service: str, fields: Mapping[str, Any] | None, timeout_s: float
    ) -> tuple[dict[str, Any], bytes]:
        """(the answer's fields, its binary data)."""
        payload = pb.Request(client=self.name, payload_json=json.dumps(dict(fields or {})))
        answer = self._query(service, payload.SerializeToString(), timeout_s)
        fields_out = dict(json.loads(answer.payload_json)) if answer.payload_json else {}
        return fields_out, answer.data

    def request_raw(
        self,
        service: str,
        payload: bytes,
        timeout_s: float = REQUEST_TIMEOUT_S,
        encoding: zenoh.Encoding | None = None,
    ) -> dict[str, Any]:
        """Call ``srv/<service>`` with an arbitrary payload and encoding (default: a
        Request's), as an outside client might (tests send malformed ones)."""
        answer = self._query(service, payload, timeout_s, encoding)
        return dict(json.loads(answer.payload_json)) if answer.payload_json else {}

    def _query(
        self,
        service: str,
        payload: bytes,
        timeout_s: float,
        encoding: zenoh.Encoding | None = None,
    ) -> pb.Reply:
        key = self.keys.srv(service)
        replies = self.session.get(
            key,
            payload=payload,
            encoding=encoding_of(pb.Request) if encoding is None else encoding,
            timeout=timeout_s,
        )
        for reply in replies:
            sample = reply.ok if reply.ok is not None else reply.err
            if sample is None:
                raise ClientError(f"{key}: an empty reply")
            try:
                answer = parse(pb.Reply, sample.payload.to_bytes(), sample.encoding)
            except WireError as exc:
                raise ClientError(f"{key}: the reply is not a tether Reply ({exc})") from None
            if not answer.ok:
                raise RequestRejectedError(service, answer.error, answer.error_field)
            return answer
        raise DaemonNotFoundError(
            f"no reply from {key} within {timeout_s:g} s: is the daemon running?"
        )

    def clock_offset_ns(self) -> int:
        """The daemon's wall clock minus this host's [ns], from the ``srv/time`` round trip
        that took least time (Cristian's method: the error is under half of it). Measured
        once per client."""
        if self._clock_offset_ns is None:
            best: tuple[int, int] | None = None
            for _ in range(CLOCK_PROBES):
                sent = time.time_ns()
                daemon_ns = int(self.request("time")["wall_ns"])
                received = time.time_ns()
                round_trip = received - sent
                if best is None or round_trip < best[0]:
                    best = (round_trip, daemon_ns - (sent + received) // 2)
            assert best is not None
            self._clock_offset_ns = best[1]
        return self._clock_offset_ns

    # -- state and events -----------------------------------------------------------------------
    def subscribe_state(self, capacity: int = 2000) -> Stream[RobotState]:
        """A new stream of ``state`` (close it when done)."""
        return Stream(self.session, self.keys.state, RobotState.decode, capacity, pb.ArmState)

    def state(self, timeout_s: float = 1.0) -> RobotState:
        """A state published after this call, and after the last sim reset or scene load
        asked by this client (the client keeps one subscription open). Raises TimeoutError."""
        if self._state is None:
            self._state = self.subscribe_state(capacity=16)
        deadline = time.monotonic() + timeout_s
        state = self._state.fresh(timeout_s)
        # An older state can arrive after the reset's answer (they travel apart).
        while state.seq <= self._world_changed_after_seq:
            remaining = max(0.0, deadline - time.monotonic())
            state = self._state.latest(remaining, newer_than_ns=state.received_ns)
        self._world_changed_after_seq = 0  # the new world is seen (a restarted daemon counts anew)
        return state

    def events(self, capacity: int = 1000) -> Stream[Event]:
        """A new stream of ``events`` (close it when done)."""
        return Stream(self.session, self.keys.events, Event.decode, capacity, pb.Event)

    def info(self) -> dict[str, Any]:
        return self.request("info")

    def stats(self, reset: bool = False) -> dict[str, Any]:
        """The loop's timing statistics, latency and memory (``reset`` starts a new window)."""
        return self.request("stats", {"reset": reset})

    # -- motion -------------------------------------------------------------------------------
    def set_mode(self, mode: str) -> str:
        """``idle``, ``teach``, ``hold`` or ``twist``; returns the mode now active."""
        return str(self.request("mode", {"mode": mode})["mode"])

    def stop(self, reason: str = "") -> None:
        """End any motion at once and hold (``cmd/stop``; also works on a congested link)."""
        if self._stop_publisher is None:
            self._stop_publisher = self.session.declare_publisher(
                self.keys.cmd_stop,
                encoding=encoding_of(pb.StopCommand),
                priority=zenoh.Priority.REAL_TIME,
                express=True,
            )
        self._stop_publisher.put(pb.StopCommand(reason=reason).SerializeToString())

    def stop_confirmed(self, reason: str = "") -> str:
        """``srv/stop``: end any motion and hold; returns the mode once done."""
        return str(self.request("stop", {"reason": reason})["mode"])

    def twist_streamer(self, deadline_ms: float = 100.0, wait_s: float = 2.0) -> TwistStreamer:
        """A streamer for ``cmd/twist``, ready once the daemon's subscriber is matched. Its
        twists are stamped in the daemon's clock (``clock_offset_ns``)."""
        streamer = TwistStreamer(
            self.session, self.keys.cmd_twist, self.name, deadline_ms, self.clock_offset_ns()
        )
        if not streamer.wait_matched(wait_s):
            streamer.close()
            raise DaemonNotFoundError(f"nobody subscribes to {self.keys.cmd_twist}")
        return streamer

    # -- skills -------------------------------------------------------------------------------
    def start_skill(self, spec: Mapping[str, Any]) -> str:
        """Start a skill (see controller.daemon.skills); returns its id."""
        return str(self.request("skill/start", {"skill": dict(spec)})["id"])

    def skill_status(self, skill_id: str | None = None) -> SkillResult:
        fields = {} if skill_id is None else {"id": skill_id}
        return SkillResult.from_dict(self.request("skill/status", fields))

    def abort_skill(self, skill_id: str | None = None) -> None:
        self.request("skill/abort", {} if skill_id is None else {"id": skill_id})

    def run_skill(
        self, spec: Mapping[str, Any], timeout_s: float = 60.0, check: bool = True
    ) -> SkillResult:
        """Start a skill and wait for it to end. Raises SkillFailedError if it fails or is
        aborted (unless ``check`` is False), SkillTimeoutError after ``timeout_s`` (wall
        clock; the skill is aborted)."""
        with self.events() as events:
            skill_id = self.start_skill(spec)
            deadline = time.monotonic() + timeout_s
            next_poll = time.monotonic() + 0.5
            result: SkillResult | None = None
            while result is None:
                now = time.monotonic()
                if now > deadline:
                    try:
                        self.abort_skill(skill_id)
                    except RequestRejectedError:
                        pass  # it ended meanwhile
                    raise SkillTimeoutError(f"skill {skill_id} did not end within {timeout_s:g} s")
                try:
                    event = events.next(timeout_s=min(0.1, max(deadline - now, 0.001)))
                except TimeoutError:
                    event = None
                if (
                    event is not None
                    and event.source == f"skill:{skill_id}"
                    and event.kind in ("SKILL_DONE", "SKILL_FAILED")
                ):
                    result = SkillResult.from_dict(event.details)
                elif time.monotonic() > next_poll:  # in case the event was lost
                    next_poll = time.monotonic() + 0.5
                    status = self.skill_status(skill_id)
                    if status.status != "running":
                        result = status
        if check and not result.ok:
            raise SkillFailedError(result)
        return result

    # -- gripper --------------------------------------------------------------------------------
    def gripper_move(
        self, width_m: float, speed_m_per_s: float = 0.05, timeout_s: float = 10.0
    ) -> bool:
        answer = self.request(
            "gripper",
            {
                "action": "move",
                "width_m": width_m,
                "speed_m_per_s": speed_m_per_s,
                "timeout_s": timeout_s,
            },
            timeout_s + 10.0,
        )
        return bool(answer["ok"])

    def gripper_grasp(
        self,
        width_m: float,
        force_n: float = 20.0,
        speed_m_per_s: float = 0.05,
        epsilon_inner_m: float = 0.005,
        epsilon_outer_m: float = 0.005,
        timeout_s: float = 10.0,
    ) -> bool:
        answer = self.request(
            "gripper",
            {
                "action": "grasp",
                "width_m": width_m,
                "force_n": force_n,
                "speed_m_per_s": speed_m_per_s,
                "epsilon_inner_m": epsilon_inner_m,
                "epsilon_outer_m": epsilon_outer_m,
                "timeout_s": timeout_s,
            },
            timeout_s + 10.0,
        )
        return bool(answer["ok"])

    def gripper_homing(self, timeout_s: float = 10.0) -> bool:
        return bool(
            self.request("gripper", {"action": "homing", "timeout_s": timeout_s}, timeout_s + 10)[
                "ok"
            ]
        )

    def gripper_stop(self) -> None:
        self.request("gripper", {"action": "stop"})

    # -- recording ------------------------------------------------------------------------------
    def start_recording(
        self,
        name: str,
        topics: Sequence[str] | None = None,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        overwrite: bool = False,
    ) -> str:
        """Record ``topics`` (relative names, e.g. ``state``; default: all but images) to the
        MCAP file ``name`` (e.g. ``run.mcap``) in the daemon's recordings folder, written by
        the daemon. Returns the name; ``fetch_recording`` copies the file here."""
        fields: dict[str, Any] = {"name": name, "overwrite": overwrite}
        if topics is not None:
            fields["topics"] = list(topics)
        if metadata:
            fields["metadata"] = {k: dict(v) for k, v in metadata.items()}
        return str(self.request("record/start", fields)["name"])

    def stop_recording(
        self,
        name: str | None = None,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        at_time_s: float | None = None,
    ) -> dict[str, Any]:
        """Finish a recording, adding ``metadata`` records (what is known only at the end),
        at once or at device time ``at_time_s``; returns its path, message counts, drops."""
        fields: dict[str, Any] = {} if name is None else {"name": name}
        if at_time_s is not None:
            fields["at_time_s"] = at_time_s
        if metadata:
            fields["metadata"] = {k: dict(v) for k, v in metadata.items()}
        return self.request("record/stop", fields, 60.0)

    def fetch_recording(self, name: str, out: str | os.PathLike[str]) -> Path:
        """Copy the finished recording ``name`` from the daemon to ``out`` (written whole or
        not at all); returns ``out``. Works whether the daemon runs here or on another host."""
        target = Path(out)
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(target.name + ".part")
        offset, size = 0, None
        with partial.open("wb") as f:
            while size is None or offset < size:
                answer, data = self._call("record/fetch", {"name": name, "offset": offset}, 30.0)
                size = int(answer["size"])
                if not data and offset < size:
                    raise ClientError(f"record/fetch {name}: no data at {offset} of {size} bytes")
                f.write(data)
                offset += len(data)
        partial.replace(target)
        return target

    # -- sensors and simulation -----------------------------------------------------------------
    def bias_ft(self, samples: int = 100) -> dict[str, Any]:
        """Tare the F/T sensor (the robot should not touch anything)."""
        return self.request("ft/bias", {"samples": samples}, 10.0)

    def sim_reset(self, seed: int | None = None) -> dict[str, Any]:
        """Reset the scene; ``state()`` answers from the new world from now on."""
        return self._world_changed(
            self.request("sim/reset", {} if seed is None else {"seed": seed}, 10.0)
        )

    def sim_load_scene(self, scene: str, seed: int | None = None) -> dict[str, Any]:
        """Load a scene by name or spec file; ``state()`` answers from it from now on."""
        fields: dict[str, Any] = {"scene": scene}
        if seed is not None:
            fields["seed"] = seed
        return self._world_changed(self.request("sim/scene", fields, 90.0))

    def _world_changed(self, answer: dict[str, Any]) -> dict[str, Any]:
        self._world_changed_after_seq = int(answer.get("state_seq", 0))
        return answer

    def sim_scene(self) -> str:
        return str(self.request("sim/scene")["scene"])

    def sim_demonstrate(
        self,
        style: str,
        name: str,
        seed: int | None = None,
        topics: Sequence[str] | None = None,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        overwrite: bool = False,
    ) -> dict[str, Any]:
        """Reset the scene, switch to teach mode, start recording ``topics`` to ``name`` (in
        the daemon's recordings folder) and let the simulated person (``expert`` or
        ``forceful``) open the mechanism. Poll ``sim_demonstrator`` until it is done, then
        stop the recording (and ``fetch_recording`` it)."""
        fields: dict[str, Any] = {"style": style, "name": name, "overwrite": overwrite}
        if seed is not None:
            fields["seed"] = seed
        if topics is not None:
            fields["topics"] = list(topics)
        if metadata:
            fields["metadata"] = {k: dict(v) for k, v in metadata.items()}
        return self._world_changed(self.request("sim/demonstrate", fields, 90.0))

    def sim_demonstrator(self) -> dict[str, Any]:
        """The simulated demonstrator: ``active``, ``done``, ``opened``, ``events``."""
        return self.request("sim/demonstrator")

    def sim_ground_truth(self) -> dict[str, Any]:
        """The simulator's mechanism state. For experiments judging success; a policy must
        never read it (it sees what a real robot sees)."""
        return self.request("sim/ground_truth")

    # -- life cycle -----------------------------------------------------------------------------
    def close(self) -> None:
        if self._state is not None:
            self._state.close()
            self._state = None
        token = getattr(self, "_token", None)
        if token is not None:
            token.undeclare()
            self._token = None
        self.session.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
