"""The daemon's own ``srv/*`` services, each with its request and reply message (``tether.proto``).

``controller.daemon.dispatch`` checks each query, routes it to its service's lane and answers
it; the handlers here check values and act. Anything that touches the arm's control runs on
the loop thread through ``ControlLoop.call``, with a bounded wait: a request the loop has not
taken by then is withdrawn, never applied late. docs/protocol.md lists every service with its
fields and lane; recordings are in ``recording_services``, and a backend plug-in adds services
of its own (``controller.daemon.plugins``).

The commands that move the arm (``mode``, ``skill/start``, a gripper move, a world reset a
backend does itself) are refused while another client holds the command lease
(``controller.daemon.lease``); the check runs on the loop thread with the action, so no
``control/acquire`` slips in between. Stops never are.
"""

from __future__ import annotations

import json
import os
import resource
import threading
import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import zenoh

from controller.clock import clock_id
from controller.daemon import loop_process as on_loop_process
from controller.daemon import loop_requests as on_loop
from controller.daemon.dispatch import Dispatcher, Handler, Lane, Service
from controller.daemon.events import Kind
from controller.daemon.gripper import (
    COMMAND_MARGIN_S,
    GripperCommand,
)
from controller.daemon.loop import ControlLoop, LoopError
from controller.daemon.modes import REQUESTABLE_MODES
from controller.daemon.recording_services import LOOP_TIMEOUT_S, RecordingServices, status_reply
from controller.daemon.requests import RequestError, choice, given, integer, number, text
from controller.daemon.skills.base import SkillSpecError
from controller.daemon.split import LoopProcess
from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import vector3
from controller.protocol.services import SERVICES

if TYPE_CHECKING:
    from controller.daemon.daemon import Daemon

#: The gripper's lane: one worker may wait out a move while another takes a stop.
GRIPPER_LANE = Lane(workers=2, in_flight=4)
#: How long a world reset waits for an operator [s].
OPERATOR_TIMEOUT_S = 120.0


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


def _percentiles(values: Mapping[str, Any]) -> pb.Percentiles:
    return pb.Percentiles(**{k: v for k, v in values.items() if v is not None})


def skill_record(record: Mapping[str, Any]) -> pb.SkillRecord:
    """A skill run's record (``SkillRecord.as_dict``) as its message."""
    ended = record.get("ended_s")
    return pb.SkillRecord(
        id=str(record["id"]),
        type=str(record["type"]),
        status=str(record["status"]),
        message=str(record["message"]),
        result_json=json.dumps(record.get("result") or {}, default=_jsonable),
        started_s=float(record["started_s"]),
        ended_s=None if ended is None else float(ended),
        summary_json=json.dumps(record.get("skill") or {}, default=_jsonable),
    )


class Services:
    """Args: daemon: the running daemon (devices, loop, recordings, config, plug-in)."""

    def __init__(self, daemon: Daemon, session: zenoh.Session) -> None:
        self.daemon = daemon
        self.loop: ControlLoop | LoopProcess = daemon.loop
        self.recording = RecordingServices(daemon)
        self._operator_done = threading.Event()
        self._operator_asked = False
        handlers: dict[str, tuple[Handler, str]] = {
            "info": (self.info, "quick"),
            "time": (self.time, "quick"),
            "stats": (self.stats, "quick"),
            "mode": (self.mode, "quick"),
            "stop": (self.stop, "stop"),
            "skill/start": (self.skill_start, "quick"),
            "skill/abort": (self.skill_abort, "quick"),
            "skill/status": (self.skill_status, "quick"),
            "gripper": (self.gripper, "gripper"),
            "ft/bias": (self.ft_bias, "slow"),
            "world/reset": (self.world_reset, "slow"),
            "operator/done": (self.operator_done, "quick"),
            "control/acquire": (self.control_acquire, "quick"),
            "control/release": (self.control_release, "quick"),
            **self.recording.handlers(),
        }
        services = {
            name: Service(handler, SERVICES[name][0], lane)
            for name, (handler, lane) in handlers.items()
        }
        plugin_services = dict(daemon.plugin.services(daemon))
        clash = set(plugin_services) & set(services)
        if clash:
            raise ValueError(f"plug-in: services {sorted(clash)} are the daemon's own")
        self._dispatcher = Dispatcher(
            session,
            daemon.config.keys.srv(""),
            services | plugin_services,
            daemon.events,
            extra_lanes={"gripper": GRIPPER_LANE},
            identity_in_key=daemon.config.transport.tls is not None,
        )

    def _off_loop(self, request: on_loop_process.OffLoop, timeout_s: float = LOOP_TIMEOUT_S) -> Any:
        return self.daemon.off_loop(request, timeout_s)

    @property
    def names(self) -> list[str]:
        return self._dispatcher.names

    def close(self) -> None:
        self._dispatcher.close()

    # -- information --------------------------------------------------------------------------
    def info(self, request: pb.InfoRequest) -> pb.InfoReply:
        return self.daemon.info()

    def time(self, request: pb.TimeRequest) -> pb.TimeReply:
        """The clocks now: a client on another host estimates its offset from the wall clock
        (half the round trip is the error), and stamps its twists in the daemon's clock; one
        that reads the same ``clock_id`` shares the clock (``controller.clock``)."""
        return pb.TimeReply(
            wall_ns=time.time_ns(), device_time_s=self.loop.now_s, clock_id=clock_id()
        )

    def stats(self, request: pb.StatsRequest) -> pb.StatsReply:
        report: dict[str, Any] = self.loop.call(
            on_loop.TimingReport(reset=request.reset), LOOP_TIMEOUT_S
        )
        daemon = self.daemon
        reply = pb.StatsReply(
            ticks=int(report["ticks"]),
            window_s=float(report["window_s"]),
            paced=bool(report["paced"]),
            long_periods=int(report["long_periods"]),
            resyncs=int(report["resyncs"]),
            overruns=int(report["overruns"]),
            recordings=[status_reply(s) for s in daemon.recordings.status()],
            published=daemon.publication_counts(),
            events=daemon.events.published,
            cycle_collections=[
                pb.Collection(freed=n, ms=round(s * 1e3, 3)) for n, s in daemon.collections
            ],
        )
        memory = rss_mb()
        reply.rss_mb, reply.peak_rss_mb = memory["rss_mb"], memory["peak_rss_mb"]
        for name in ("period_us", "jitter_us", "work_us", "command_latency_us"):
            getattr(reply, name).CopyFrom(_percentiles(report[name]))
        if report["late_fraction"] is not None:
            reply.late_fraction = float(report["late_fraction"])
            reply.late_ticks = int(report["late_ticks"])
        if daemon.command_arrivals is not None:
            arrivals = daemon.command_arrivals.report(reset=request.reset)
            reply.command_arrival_us.CopyFrom(_percentiles(arrivals))
        return reply

    # -- motion -------------------------------------------------------------------------------
    def mode(self, request: pb.ModeRequest) -> pb.ModeReply:
        mode = choice(request.mode, "mode", [m.value for m in REQUESTABLE_MODES])
        answer = self.loop.call(on_loop.SwitchMode(request.client, mode), LOOP_TIMEOUT_S)
        return pb.ModeReply(mode=answer["mode"])

    def stop(self, request: pb.StopRequest) -> pb.StopReply:
        reason = text(request.reason, "reason", 500)
        who = f" by {request.client}" if request.client else ""
        stop = on_loop.StopMotion(f"stop{who}" + (f": {reason}" if reason else ""))
        return pb.StopReply(mode=self.loop.call(stop, LOOP_TIMEOUT_S, urgent=True))

    def skill_start(self, request: pb.SkillStartRequest) -> pb.SkillStartReply:
        try:
            spec = json.loads(text(request.skill_json, "skill_json", 1 << 20))
        except (json.JSONDecodeError, RecursionError) as exc:
            raise RequestError("skill_json", f"not JSON ({exc})") from None
        if not isinstance(spec, dict):
            raise RequestError("skill_json", f"expected a JSON object, got {type(spec).__name__}")
        try:
            answer = self.loop.call(on_loop.StartSkill(spec, request.client), LOOP_TIMEOUT_S)
        except LoopError as exc:
            if exc.origin == "SkillSpecError":  # the skill's own start() refused its params
                raise SkillSpecError(f"skill.params.{exc.field}", exc.reason) from None
            raise
        return pb.SkillStartReply(id=answer["id"], type=answer["type"])

    def skill_abort(self, request: pb.SkillAbortRequest) -> pb.SkillRecord:
        skill_id = given(request, "id", None)
        record = self.loop.call(on_loop.AbortSkill(skill_id), LOOP_TIMEOUT_S)
        return skill_record(record)

    def skill_status(self, request: pb.SkillStatusRequest) -> pb.SkillRecord:
        skill_id = given(request, "id", None)
        status = self.loop.call(on_loop.SkillRecordOf(skill_id), LOOP_TIMEOUT_S)
        if status is None:
            raise RequestError(
                "id", f"no skill {skill_id!r} ran" if skill_id else "no skill ran yet"
            )
        return skill_record(status)

    # -- gripper --------------------------------------------------------------------------------
    def gripper(self, request: pb.GripperRequest) -> pb.GripperReply:
        limits = self.daemon.gripper_limits()
        if limits is None:
            raise RequestError("action", "this robot has no gripper")
        action = choice(request.action, "action", ["homing", "move", "grasp", "stop"])
        if action == "stop":
            return _gripper_reply(True, self._off_loop(on_loop_process.StopGripper()))
        width = speed = 0.0
        if action in ("move", "grasp"):
            width = number(request.width_m, "width_m", 0.0, limits.max_width_m, "m")
            speed = number(
                given(request, "speed_m_per_s", 0.05),
                "speed_m_per_s",
                1e-4,
                limits.max_speed_m_per_s,
                "m/s",
            )
        width_limit = limits.max_width_m
        command = GripperCommand(
            action,
            width,
            speed or 0.05,
            number(given(request, "force_n", 20.0), "force_n", 0.0, limits.max_force_n, "N"),
            number(given(request, "epsilon_inner_m", 0.005), "epsilon_inner_m", 0, width_limit),
            number(given(request, "epsilon_outer_m", 0.005), "epsilon_outer_m", 0, width_limit),
            number(given(request, "timeout_s", 10.0), "timeout_s", 0.1, 60.0, "s"),
        )
        wait_s = command.timeout_s + 2 * COMMAND_MARGIN_S
        ok, state = self._off_loop(on_loop_process.RunGripper(command, request.client), wait_s)
        return _gripper_reply(ok, state)

    # -- the command lease ----------------------------------------------------------------------
    def control_acquire(self, request: pb.ControlAcquireRequest) -> pb.ControlAcquireReply:
        """Take the command lease (or renew it). Refused while another client holds it, and
        while another client's motion is under way without it: its live twist stream, or a
        skill it started."""
        call = on_loop.AcquireControl(request.client)
        holder, lapse_s, renewed = self.loop.call(call, LOOP_TIMEOUT_S)
        return pb.ControlAcquireReply(holder=holder, lapse_ms=lapse_s * 1e3, renewed=renewed)

    def control_release(self, request: pb.ControlReleaseRequest) -> pb.ControlReleaseReply:
        call = on_loop.ReleaseControl(request.client)
        released, holder = self.loop.call(call, LOOP_TIMEOUT_S)
        return pb.ControlReleaseReply(released=released, holder=holder)

    # -- sensors --------------------------------------------------------------------------------
    def ft_bias(self, request: pb.FtBiasRequest) -> pb.FtBiasReply:
        samples = integer(given(request, "samples", 100), "samples", 1, 10_000)
        force, torque = self._off_loop(on_loop_process.BiasForceTorque(samples), 15.0)
        return pb.FtBiasReply(samples=samples, force=vector3(force), torque=vector3(torque))

    # -- the world ------------------------------------------------------------------------------
    def world_reset(self, request: pb.WorldResetRequest) -> pb.WorldResetReply:
        """Put the mechanism back where it started. A backend that can does it (the sim
        resets its scene); otherwise an operator is asked to, and ``operator/done`` says
        they did. The robot holds where it is either way."""
        reason = text(request.reason, "reason", 500)
        plugin = self.daemon.plugin
        loop = self.loop
        if plugin.can_reset_world:
            reset = on_loop_process.ResetWorld(request.client)
            how, mark = self._off_loop(reset, LOOP_TIMEOUT_S)
            return pb.WorldResetReply(state_seq=loop.published_by(mark), how=how)
        self._operator_done.clear()
        self._operator_asked = True
        loop.call(on_loop.StopMotion("world reset: waiting for the operator"))
        self.daemon.events.publish(
            Kind.INFO,
            "operator",
            f"{request.client or 'a client'} asks for the mechanism to be put back at its start"
            + (f" ({reason})" if reason else "")
            + "; do it by hand, then run `tether operator done`",
            {"request": "world/reset", "client": request.client, "reason": reason},
        )
        try:
            if not self._operator_done.wait(OPERATOR_TIMEOUT_S):
                raise RequestError(
                    "reason", f"no operator confirmed the reset within {OPERATOR_TIMEOUT_S:g} s"
                )
        finally:
            self._operator_asked = False
        mark = loop.call(on_loop.Resync("world reset by the operator"))
        return pb.WorldResetReply(state_seq=loop.published_by(mark), how="by the operator")

    def operator_done(self, request: pb.OperatorDoneRequest) -> pb.OperatorDoneReply:
        """The operator did what ``world/reset`` asked."""
        asked = self._operator_asked
        self._operator_done.set()
        return pb.OperatorDoneReply(was_asked=asked)


def _gripper_reply(ok: bool, state: Mapping[str, Any]) -> pb.GripperReply:
    return pb.GripperReply(ok=ok, **{k: v for k, v in state.items() if v is not None})


def _jsonable(value: object) -> object:
    """JSON fallback for numpy scalars and arrays in skill results."""
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return tolist()
    return str(value)
