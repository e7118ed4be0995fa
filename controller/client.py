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
        with robot.control():                     # the command lease: others are refused
            robot.run_skill(...)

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
import threading
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from types import TracebackType
from typing import Any, Self, TypeVar

import zenoh
from google.protobuf.message import Message

from controller.clock import clock_id
from controller.protocol import tether_pb2 as pb
from controller.protocol.keys import Keys
from controller.protocol.wire import PROTOCOL, WireError, encoding_of, parse
from controller.streams import Event, RobotState, Stream, TwistStreamer
from controller.transport import TransportConfig

__all__ = [
    "ClientError",
    "DaemonNotFoundError",
    "Event",
    "ProtocolMismatchError",
    "RequestRejectedError",
    "RobotState",
    "SkillFailedError",
    "SkillResult",
    "SkillTimeoutError",
    "TetherClient",
    "TwistStreamer",
]

R = TypeVar("R", bound=Message)
#: How long a request waits for its reply by default [s].
REQUEST_TIMEOUT_S = 5.0
#: Round trips to ``srv/time`` for the clock offset (the one with the shortest wins).
CLOCK_PROBES = 5


class ClientError(Exception):
    """Base of the client's errors."""


class DaemonNotFoundError(ClientError, ConnectionError):
    """No controller daemon answered for this robot."""


class ProtocolMismatchError(ClientError):
    """The daemon speaks another protocol version than this client."""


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

    @classmethod
    def from_record(cls, record: pb.SkillRecord) -> SkillResult:
        return cls(
            record.id,
            record.type,
            record.status,
            record.message,
            dict(json.loads(record.result_json or "{}")),
            record.started_s,
            record.ended_s if record.HasField("ended_s") else None,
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


def records(metadata: Mapping[str, Mapping[str, str]] | None) -> dict[str, pb.MetadataRecord]:
    """MCAP metadata records (name -> {key: value}) as a request carries them."""
    return {
        name: pb.MetadataRecord(entries={str(k): str(v) for k, v in record.items()})
        for name, record in (metadata or {}).items()
    }


def _client_name() -> str:
    host = re.sub(r"[^A-Za-z0-9_-]", "-", socket.gethostname())[:32] or "host"
    return f"{host}-{os.getpid()}-{secrets.token_hex(3)}"


class TetherClient:
    """Args:
    robot: The robot's name in the keys (``tether/<robot>/``).
    transport: How to reach the daemon (default: loopback peer).
    name: This client's name in events, liveliness and the command lease (default:
        host-pid-random). With TLS it is always the certificate's common name.
    connect_timeout_s: How long to wait for the daemon to be seen [s].

    With mutual TLS, every query goes to ``srv/<service>/<name>`` and twists to
    ``cmd/twist/<name>``: the lab's access control lets only the certificate ``name`` use
    those keys, so the daemon knows who asks (docs/security.md, "Who is who").
    """

    def __init__(
        self,
        robot: str = "panda",
        transport: TransportConfig | None = None,
        name: str | None = None,
        connect_timeout_s: float = 5.0,
    ) -> None:
        self.keys = Keys(robot)
        self._transport = transport or TransportConfig()
        tls = self._transport.tls
        if tls is not None:
            from controller.security.certs import common_name  # noqa: PLC0415 (TLS only)

            # The only name the lab's access control lets this client use (a name the caller
            # gave, e.g. "operator", labels a loopback client; with TLS the certificate wins).
            name = common_name(tls.certificate)
        self.name = name or _client_name()
        if not re.fullmatch(r"[A-Za-z0-9_-]{1,96}", self.name):
            raise ValueError(f"name: {self.name!r} may hold letters, digits, '_' and '-'")
        #: With TLS the keys of queries and twists end in the client's identity.
        self._own = f"/{self.name}" if tls is not None else ""
        self.session = self._transport.open("client")
        self._state: Stream[RobotState] | None = None
        # The last state published before the last request here that changed the world.
        self._world_changed_after_seq = 0
        self._stop_publisher: zenoh.Publisher | None = None
        self._clock_offset_ns: int | None = None
        try:
            self._wait_for_daemon(connect_timeout_s)
            self._check_protocol()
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

    def _check_protocol(self) -> None:
        """Refuse a daemon that speaks another protocol version, with both named."""
        try:
            spoken = self.info().protocol
        except (RequestRejectedError, ClientError) as exc:
            raise ProtocolMismatchError(
                f"the tether controller for robot {self.keys.robot!r} does not speak "
                f"{PROTOCOL}: {exc}"
            ) from None
        if spoken != PROTOCOL:
            raise ProtocolMismatchError(
                f"the tether controller for robot {self.keys.robot!r} speaks {spoken}, this "
                f"client {PROTOCOL}: update one of them"
            )

    # -- plumbing -------------------------------------------------------------------------------
    def call(
        self,
        service: str,
        request: Message,
        reply: type[R],
        timeout_s: float = REQUEST_TIMEOUT_S,
    ) -> R:
        """Call ``srv/<service>`` with its ``request`` message (``client`` is set to this
        client's name) and return its ``reply`` message. Raises RequestRejectedError (with
        the field the daemon named) or DaemonNotFoundError."""
        if "client" in request.DESCRIPTOR.fields_by_name:
            request.client = self.name  # type: ignore[attr-defined]
        return self.call_raw(
            service, request.SerializeToString(), encoding_of(type(request)), reply, timeout_s
        )

    def call_raw(
        self,
        service: str,
        payload: bytes,
        encoding: zenoh.Encoding | None,
        reply: type[R],
        timeout_s: float = REQUEST_TIMEOUT_S,
    ) -> R:
        """``call`` with an arbitrary payload and encoding, as an outside client might (the
        tests send malformed ones)."""
        key = self.keys.srv(service) + self._own
        replies = self.session.get(key, payload=payload, encoding=encoding, timeout=timeout_s)
        for answer in replies:
            if answer.ok is not None:
                return self._parse(key, reply, answer.ok)
            if answer.err is not None:
                error = self._parse(key, pb.Error, answer.err)
                raise RequestRejectedError(service, error.reason, error.field)
        raise DaemonNotFoundError(
            f"no reply from {key} within {timeout_s:g} s: is the daemon running?"
        )

    @staticmethod
    def _parse(key: str, cls: type[R], sample: zenoh.Sample | zenoh.ReplyError) -> R:
        try:
            return parse(cls, sample.payload.to_bytes(), sample.encoding)
        except WireError as exc:
            raise ClientError(
                f"{key}: the answer is not a {cls.DESCRIPTOR.full_name} ({exc})"
            ) from None

    def extension(self, name: str) -> Any:
        """The client extension a backend contributes (entry-point group
        ``tether.client_extensions``), bound to this client: ``client.extension("sim")``."""
        for entry in entry_points(group="tether.client_extensions"):
            if entry.name == name:
                return entry.load()(self)
        raise LookupError(f"no client extension {name!r} is installed")

    def skip_states_until(self, seq: int) -> None:
        """Make ``state()`` answer only with states published after ``seq`` (after a request
        that changed the world, whose answer names the last state of the old one)."""
        self._world_changed_after_seq = int(seq)

    def clock_offset_ns(self) -> int:
        """The daemon's wall clock minus this host's [ns]: 0 where the daemon reads the same
        clock (its ``clock_id`` is this host's, ``controller.clock``), else from the
        ``srv/time`` round trip that took least time (Cristian's method: the error is under
        half of it). Measured once per client."""
        if self._clock_offset_ns is None:
            best: tuple[int, int] | None = None
            for _ in range(CLOCK_PROBES):
                sent = time.time_ns()
                reply = self.call("time", pb.TimeRequest(), pb.TimeReply)
                received = time.time_ns()
                if reply.clock_id and reply.clock_id == clock_id():
                    best = (0, 0)
                    break
                daemon_ns = reply.wall_ns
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
        """A state published after this call, and after the last request of this client that
        changed the world (``skip_states_until``); the client keeps one subscription open.
        Raises TimeoutError."""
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

    def info(self) -> pb.InfoReply:
        return self.call("info", pb.InfoRequest(), pb.InfoReply)

    def stats(self, reset: bool = False) -> pb.StatsReply:
        """The loop's timing statistics, latency and memory (``reset`` starts a new window)."""
        return self.call("stats", pb.StatsRequest(reset=reset), pb.StatsReply)

    # -- motion -------------------------------------------------------------------------------
    def set_mode(self, mode: str) -> str:
        """``idle``, ``teach``, ``hold`` or ``twist``; returns the mode now active."""
        return self.call("mode", pb.ModeRequest(mode=mode), pb.ModeReply).mode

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
        return self.call("stop", pb.StopRequest(reason=reason), pb.StopReply).mode

    def twist_streamer(self, deadline_ms: float = 100.0, wait_s: float = 2.0) -> TwistStreamer:
        """A streamer for ``cmd/twist``, ready once the daemon's subscriber is matched. Its
        twists are stamped in the daemon's clock (``clock_offset_ns``)."""
        key = self.keys.cmd_twist + self._own
        streamer = TwistStreamer(self.session, key, self.name, deadline_ms, self.clock_offset_ns())
        if not streamer.wait_matched(wait_s):
            streamer.close()
            raise DaemonNotFoundError(f"nobody subscribes to {key}")
        return streamer

    # -- the command lease ----------------------------------------------------------------------
    def acquire_control(self) -> pb.ControlAcquireReply:
        """Take the command lease (or renew it): until it lapses or is released, other
        clients' commands are refused; stops never are. It lapses ``lapse_ms`` after this
        client's last command. Raises RequestRejectedError ("controlled by NAME") while
        another client holds it (docs/protocol.md, "The command lease")."""
        return self.call("control/acquire", pb.ControlAcquireRequest(), pb.ControlAcquireReply)

    def release_control(self) -> bool:
        """Give the command lease back; False if this client did not hold it."""
        request = pb.ControlReleaseRequest()
        return self.call("control/release", request, pb.ControlReleaseReply).released

    @contextmanager
    def control(self) -> Iterator[pb.ControlAcquireReply]:
        """Hold the command lease for the block: acquired on entry, renewed in the
        background (three times per lapse) while the block runs, released on exit. A client
        that dies loses it within the lapse."""
        grant = self.acquire_control()
        done = threading.Event()
        period_s = max(grant.lapse_ms * 1e-3 / 3.0, 0.01)

        def renew() -> None:
            while not done.wait(period_s):
                try:
                    self.acquire_control()
                except ClientError:
                    return  # the daemon went away or refused: the block's commands will say

        thread = threading.Thread(target=renew, name=f"lease-{self.name}", daemon=True)
        thread.start()
        try:
            yield grant
        finally:
            done.set()
            thread.join(5.0)
            try:
                self.release_control()
            except ClientError:
                pass  # the lease lapses by itself

    # -- skills -------------------------------------------------------------------------------
    def start_skill(self, spec: Mapping[str, Any]) -> str:
        """Start a skill (see controller.daemon.skills); returns its id."""
        request = pb.SkillStartRequest(skill_json=json.dumps(dict(spec)))
        return self.call("skill/start", request, pb.SkillStartReply).id

    def skill_status(self, skill_id: str | None = None) -> SkillResult:
        request = pb.SkillStatusRequest(id=skill_id)
        return SkillResult.from_record(self.call("skill/status", request, pb.SkillRecord))

    def abort_skill(self, skill_id: str | None = None) -> None:
        self.call("skill/abort", pb.SkillAbortRequest(id=skill_id), pb.SkillRecord)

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
    def gripper(self, request: pb.GripperRequest, timeout_s: float = 10.0) -> pb.GripperReply:
        """Any hand command; answers when the hand is done (``ok``: it did what was asked)."""
        return self.call("gripper", request, pb.GripperReply, timeout_s + 10.0)

    def gripper_move(
        self, width_m: float, speed_m_per_s: float = 0.05, timeout_s: float = 10.0
    ) -> bool:
        request = pb.GripperRequest(
            action="move", width_m=width_m, speed_m_per_s=speed_m_per_s, timeout_s=timeout_s
        )
        return self.gripper(request, timeout_s).ok

    def gripper_grasp(
        self,
        width_m: float,
        force_n: float = 20.0,
        speed_m_per_s: float = 0.05,
        epsilon_inner_m: float = 0.005,
        epsilon_outer_m: float = 0.005,
        timeout_s: float = 10.0,
    ) -> bool:
        request = pb.GripperRequest(
            action="grasp",
            width_m=width_m,
            force_n=force_n,
            speed_m_per_s=speed_m_per_s,
            epsilon_inner_m=epsilon_inner_m,
            epsilon_outer_m=epsilon_outer_m,
            timeout_s=timeout_s,
        )
        return self.gripper(request, timeout_s).ok

    def gripper_homing(self, timeout_s: float = 10.0) -> bool:
        return self.gripper(pb.GripperRequest(action="homing", timeout_s=timeout_s), timeout_s).ok

    def gripper_stop(self) -> None:
        self.gripper(pb.GripperRequest(action="stop"))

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
        request = pb.RecordStartRequest(
            name=name, topics=list(topics or ()), overwrite=overwrite, metadata=records(metadata)
        )
        return self.call("record/start", request, pb.RecordStartReply).name

    def stop_recording(
        self,
        name: str | None = None,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        at_time_s: float | None = None,
    ) -> pb.RecordingSummary:
        """Finish a recording, adding ``metadata`` records (what is known only at the end),
        at once or at device time ``at_time_s``; returns its path, message counts, drops."""
        request = pb.RecordStopRequest(name=name, at_time_s=at_time_s, metadata=records(metadata))
        return self.call("record/stop", request, pb.RecordingSummary, 60.0)

    def recording_status(self) -> pb.RecordStatusReply:
        return self.call("record/status", pb.RecordStatusRequest(), pb.RecordStatusReply)

    def fetch_recording(self, name: str, out: str | os.PathLike[str]) -> Path:
        """Copy the finished recording ``name`` from the daemon to ``out`` (written whole or
        not at all); returns ``out``. Works whether the daemon runs here or on another host."""
        target = Path(out)
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(target.name + ".part")
        offset, size = 0, None
        with partial.open("wb") as f:
            while size is None or offset < size:
                request = pb.RecordFetchRequest(name=name, offset=offset)
                piece = self.call("record/fetch", request, pb.RecordFetchReply, 30.0)
                size = piece.size
                if not piece.data and offset < size:
                    raise ClientError(f"record/fetch {name}: no data at {offset} of {size} bytes")
                f.write(piece.data)
                offset += len(piece.data)
        partial.replace(target)
        return target

    # -- sensors and the world --------------------------------------------------------------------
    def bias_ft(self, samples: int = 100) -> pb.FtBiasReply:
        """Tare the F/T sensor (the robot should not touch anything)."""
        return self.call("ft/bias", pb.FtBiasRequest(samples=samples), pb.FtBiasReply, 15.0)

    def reset_world(self, reason: str = "", timeout_s: float = 150.0) -> pb.WorldResetReply:
        """Ask for the mechanism to be put back where it started: the backend does it (the
        sim resets its scene) or an operator does (``tether operator done``). ``state()``
        answers from the reset world from then on."""
        reply = self.call(
            "world/reset", pb.WorldResetRequest(reason=reason), pb.WorldResetReply, timeout_s
        )
        self.skip_states_until(reply.state_seq)
        return reply

    # -- life cycle -----------------------------------------------------------------------------
    @property
    def transport(self) -> TransportConfig:
        """How this client reaches the daemon."""
        return self._transport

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
