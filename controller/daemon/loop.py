"""The 1 kHz control loop: read sensors -> safety -> active controller -> torques -> publish.

Everything that touches the arm runs here, on one thread: the tick, mode switches, skill starts
and sim resets (other threads post those with ``call`` and wait for the answer). Each tick:

1. ``read_once`` (in sim the physics steps inside it, paced by the sim world), the F/T sample
   rotated into the base frame, the model terms;
2. streamed commands drained from the command source, decoded where they arrived (over
   pull-mode zenoh subscribers, never callbacks: a callback thread would fight the loop for
   the interpreter lock), and posted requests;
3. the watchdog, then the safety checks, which may stop the active motion and hold;
4. the active controller's torques, shaped by the safety layer, written with ``write_once``;
5. ``state`` and ``wrench`` published, and the tick's timing recorded.

Nothing a client sends can raise out of a tick: every command is checked first, and a
failing skill or request fails alone. The loop speaks plain Python types only
(``controller.daemon.ports``): nothing here imports zenoh, protobuf or MCAP.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from controller.daemon.lease import CommandLease, LeaseHeldError
from controller.daemon.modes import CommandExecutor, Hold, Idle, Mode, Teach, Tick, TwistFollower
from controller.daemon.ports import (
    CommandLog,
    CommandSource,
    EventOutput,
    Kind,
    ReceivedStop,
    ReceivedTwist,
    SkillOutput,
    StateOutput,
    WrenchOutput,
)
from controller.daemon.safety import CONTACT_FORCE, SafetyMonitor, Violation
from controller.daemon.skills.base import Pose, SkillInput, SkillLimits, SkillStatus
from controller.daemon.skills.registry import SkillPlan
from controller.daemon.skills.runner import SkillRunner
from controller.daemon.timing import LoopTiming, Pacer
from controller.daemon.watchdog import CommandWatchdog
from controller.daemon.wrench_frame import wrench_in_base
from controller.laws import ModelTerms, kernels
from controller.laws.teach import TEACH_DAMPING
from drivers.arm import Arm, ArmState, ControlMode, TorqueCommand
from drivers.errors import ControlError, DeviceTimeoutError, DriverError
from drivers.force_torque import ForceTorqueSensor, WrenchSample
from drivers.validation import all_finite

#: Commands and posted requests handled per tick at most: bounded work whatever arrives.
MAX_COMMANDS_PER_TICK = 16
MAX_REQUESTS_PER_TICK = 4
#: Actions waiting for a device time (``at_time``) at most.
MAX_TIMED = 16
#: An F/T sample older than this counts as missing [s].
FT_STALE_S = 0.02
FT_SILENT = "F/T sensor silent"
#: Ticks the robot holds before control stops at shutdown.
SHUTDOWN_HOLD_TICKS = 100
#: Internal errors within a second that end the loop instead of being held through.
MAX_INTERNAL_ERRORS = 20
#: How far ahead of the daemon's wall clock a command's stamp may be [s]: the error of a
#: synchronised clock, or of the client library's offset estimate, is well inside it.
MAX_CLOCK_AHEAD_S = 0.050
_ZEROS6 = np.zeros(6)


class Prepared(Protocol):
    """A request with work to do before the loop takes it (``ControlLoop.call``)."""

    def prepare(self) -> Callable[[ControlLoop], Any]: ...


class LoopError(RuntimeError):
    """A posted request could not be carried out; ``field`` names the culprit, if any, and
    ``origin`` the class of the error raised on the loop thread (e.g. ``SkillSpecError``)."""

    def __init__(self, reason: str, field: str = "", origin: str = "") -> None:
        super().__init__(reason)
        self.field = field
        self.reason = reason
        self.origin = origin or type(self).__name__


@dataclass(frozen=True, slots=True)
class _Failure:
    """A posted request that raised, as plain data."""

    origin: str
    reason: str
    field: str


class ControlLoop:
    """Args:
    arm: A connected arm.
    force_torque: A connected F/T sensor, or None.
    gripper_width: Returns the latest gripper width [m] (NaN without a gripper).
    safety: The safety layer.
    events: Where events go.
    state_pub, wrench_pub: The loop's own topics.
    recordings: Active recordings (accepted commands are recorded too).
    commands: The streamed commands (``cmd/twist``, ``cmd/stop``), decoded.
    command_keys: (twist key, stop key), for recording the commands.
    paced: Whether the arm's ticks follow the wall clock (for the timing statistics).
    default_deadline_s: How long a requested twist mode waits for a first twist [s].
    self_paced: Pace the ticks here, for a backend whose ``read_once`` does not wait (mock).
    wall_clock_ns: The wall clock that command stamps are judged by [ns] (tests stop it).
    lease: The command lease (docs/protocol.md): who may move the arm.
    identity_in_key: Twists arrive on ``cmd/twist/<name>``, the key naming the sender's
        certificate (with mutual TLS; docs/security.md).
    skill_pub: The ``skill`` topic (what an ECE skill does), or None.
    """

    def __init__(
        self,
        arm: Arm,
        force_torque: ForceTorqueSensor | None,
        gripper_width: Callable[[], float],
        safety: SafetyMonitor,
        events: EventOutput,
        state_pub: StateOutput,
        wrench_pub: WrenchOutput | None,
        recordings: CommandLog,
        commands: CommandSource,
        command_keys: tuple[str, str],
        paced: bool,
        default_deadline_s: float,
        self_paced: bool = False,
        wall_clock_ns: Callable[[], int] = time.time_ns,
        lease: CommandLease | None = None,
        identity_in_key: bool = False,
        skill_pub: SkillOutput | None = None,
    ) -> None:
        self.arm = arm
        self.force_torque = force_torque
        self._gripper_width = gripper_width
        self.safety = safety
        self.events = events
        self._state_pub = state_pub
        self._wrench_pub = wrench_pub
        self._skill_pub = skill_pub
        self._recordings = recordings
        self._commands = commands
        self._twist_key, self._stop_key = command_keys
        self._default_deadline_s = default_deadline_s
        self.timing = LoopTiming(paced=paced)
        self.watchdog = CommandWatchdog()
        self.lease = lease or CommandLease()
        self._identity_in_key = identity_in_key
        self.runner = SkillRunner()
        #: (id, client) of the last skill started: who the running skill belongs to.
        self.skill_owner = ("", "")
        self.mode = Mode.HOLD
        self._controller: Idle | Teach | Hold | TwistFollower | None = None
        self._executor: CommandExecutor | None = None
        self._inbox: deque[tuple[Callable[[ControlLoop], Any], Future[Any]]] = deque()
        self._pacer = Pacer()
        self._self_paced = self_paced
        self._wall_clock_ns = wall_clock_ns
        self._stop_requested = threading.Event()
        self._stop_flag = False
        self.running = False
        self.now_s = 0.0
        self.dt_s = 0.001
        self.tick: Tick | None = None
        self._sample: WrenchSample | None = None
        self._ft_stale = False
        self._latency_stamp_ns = 0
        self._skip_rest = False
        self._skill_force_over = 0
        self._timed: list[tuple[float, Callable[[ControlLoop], None]]] = []
        self._world_actions: list[Callable[[], None]] = []
        self._world_lock = threading.Lock()
        self._force_debounce = safety.config.force_debounce_samples
        self._force_filter_s = safety.config.force_filter_s
        self._contact_force_n = math.nan
        self._q_nominal = np.zeros(7)
        self._ee_to_sensor = np.eye(4)
        self._limits = SkillLimits(
            np.asarray(safety.config.workspace.lower_m),
            np.asarray(safety.config.workspace.upper_m),
            safety.config.max_linear_speed_m_per_s,
            safety.config.max_angular_speed_rad_per_s,
        )

    # -- life cycle -------------------------------------------------------------------------
    def start(self) -> None:
        """Take control of the arm and hold where it is."""
        self._bind_frames()
        self._warm_up()
        self.arm.start_control(ControlMode.TORQUE)
        state = self.arm.read_state()
        self._q_nominal = state.q.copy()
        self._set_mode(Mode.HOLD, "start", Hold(state.ee_pose, self._q_nominal), announce=False)
        self.running = True

    def _warm_up(self) -> None:
        """Run every per-tick computation once before control starts: the compiled kernels
        load (or compile, on a fresh checkout) now, not in the first ticks of a real robot."""
        state = self.arm.read_state()
        sensor, self.force_torque = self.force_torque, None  # no F/T events before control
        try:
            tick = self._sense(state)
        finally:
            self.force_torque = sensor
        for controller in (
            Hold(state.ee_pose, state.q),
            TwistFollower(state.ee_pose, state.q),
            Idle(),
            Teach(),
        ):
            tau = controller.torques(tick)
        all_finite(tau)
        self.safety.shape(tau, state.q, state.dq, tick.terms.jacobian, state.ee_pose[:3, 3])
        self.safety.assess(state.q, state.dq, state.ee_pose[:3, 3], math.nan)
        self.safety.reset()
        self.tick = None

    def _bind_frames(self) -> None:
        if self.force_torque is not None:
            self._ee_to_sensor = (
                np.linalg.inv(self.arm.flange_to_ee) @ self.force_torque.flange_to_sensor
            )

    def request_stop(self) -> None:
        """Ask the loop to end (any thread; from a signal handler, ``stop_from_signal``)."""
        self._stop_flag = True
        self._stop_requested.set()

    def stop_from_signal(self) -> None:
        """Ask the loop to end from a signal handler: a plain flag, no lock. The handler
        runs on the main thread between two of its bytecodes, maybe inside the very lock
        an ``Event.set`` would take (a loop process found deadlocked so); the loop sees the
        flag within a tick."""
        self._stop_flag = True

    @property
    def stopping(self) -> threading.Event:
        """Set once the loop has been asked to end."""
        return self._stop_requested

    def run(self) -> None:
        """Tick until ``request_stop``, then hold for a moment and end control.

        A bug of ours that raises in a tick is reported and the robot held; only a burst of
        them (``MAX_INTERNAL_ERRORS`` within a second) ends the loop, and with it control."""
        errors: deque[float] = deque(maxlen=MAX_INTERNAL_ERRORS)
        while not self._stop_flag:
            try:
                self.step()
            except Exception as exc:
                errors.append(time.monotonic())
                if len(errors) == errors.maxlen and errors[-1] - errors[0] < 1.0:
                    raise
                self._internal_error(exc)
        self._stop_requested.set()  # here, not in a signal handler: waiters wake
        self._shutdown()

    def _internal_error(self, exc: Exception) -> None:
        self.events.publish(
            Kind.SAFETY_STOP,
            "daemon",
            f"internal error in the loop: {exc!r}; holding",
            {"condition": "internal_error", "error": repr(exc)},
        )
        if self.mode is not Mode.STOPPED:
            if self.runner.plan is not None:
                self._finish_skill(SkillStatus.FAILED, f"internal error: {exc!r}")
            self._set_mode(Mode.HOLD, "internal error", self._hold_here())

    def _shutdown(self) -> None:
        if self.mode is not Mode.STOPPED:
            if self.runner.plan is not None:
                self._finish_skill(SkillStatus.ABORTED, "daemon shutting down")
            if self.tick is not None:
                self._set_mode(
                    Mode.HOLD, "shutdown", Hold(self.tick.state.ee_pose, self._q_nominal)
                )
            for _ in range(SHUTDOWN_HOLD_TICKS):
                self.step()
                if self.mode is Mode.STOPPED:
                    break
        self.running = False
        self._fail_pending("the daemon is shutting down")
        self.arm.stop_control()

    # -- posted requests ----------------------------------------------------------------------
    def at_time(self, time_s: float, fn: Callable[[ControlLoop], None]) -> None:
        """Run ``fn(loop)`` (loop thread) on the first tick at or after device time
        ``time_s``, before it publishes: actions tied to the device clock, not to when a
        request happened to arrive (e.g. ending a seeded recording exactly). Call it on the
        loop thread (from ``call``). At most ``MAX_TIMED`` wait at once."""
        if len(self._timed) >= MAX_TIMED:
            raise LoopError(f"{MAX_TIMED} actions already wait for a device time", "at_time_s")
        self._timed.append((time_s, fn))
        self._timed.sort(key=lambda item: item[0])

    def call(
        self,
        fn: Callable[[ControlLoop], Any] | Prepared,
        timeout_s: float = 5.0,
        urgent: bool = False,
    ) -> Any:
        """Run ``fn(loop)`` on the loop thread at the next tick and return its result (or
        raise its exception). ``urgent`` goes before every waiting request (a stop). A
        request with a ``prepare()`` (``controller.daemon.loop_requests``) has it called
        first, on this thread: the callable it returns is what the loop runs.

        Raises TimeoutError if the loop does not take it within ``timeout_s``: it is then
        withdrawn, so a request that timed out is never carried out later."""
        if not self.running:
            raise LoopError("the control loop is not running")
        if not callable(fn):  # the request's slow part, here and not on the loop thread
            fn = fn.prepare()
        future: Future[Any] = Future()
        if urgent:
            self._inbox.appendleft((fn, future))
        else:
            self._inbox.append((fn, future))
        try:
            outcome = future.result(timeout_s)
        except TimeoutError:
            if future.cancel():
                raise TimeoutError(
                    f"the control loop did not take the request within {timeout_s:g} s; "
                    "nothing of it was applied"
                ) from None
            outcome = future.result()  # taken just now: a tick's work at most
        del future
        if isinstance(outcome, _Failure):
            raise LoopError(outcome.reason, outcome.field, outcome.origin)
        return outcome

    def schedule(self, time_s: float, action: Callable[[], None]) -> None:
        """Run ``action()`` on the first tick at or after device time ``time_s``, before
        that tick publishes (any thread; ``at_time``'s limits)."""
        self.call(lambda loop: loop.at_time(time_s, lambda _: action()))

    def published_by(self, mark: int) -> int:
        """The ``seq`` of the last state published before ``resync`` returned ``mark``
        (here the two are one)."""
        return mark

    def catch_up(self, timeout_s: float) -> bool:
        """Whether every state so far is published: here each is, on its own tick."""
        return True

    def describe(self) -> dict[str, Any]:
        """The mode, the running skill, and who holds the command lease, for ``info``."""
        return {
            "mode": self.mode.value,
            "active_skill": self.runner.active_id,
            "control_holder": self.lease.holder,
            "lease_lapse_s": self.lease.lapse_s,
        }

    def _drain_inbox(self) -> None:
        for _ in range(MAX_REQUESTS_PER_TICK):
            if not self._inbox or self._skip_rest:
                return
            fn, future = self._inbox.popleft()
            if not future.set_running_or_notify_cancel():
                continue
            try:
                outcome = fn(self)
            except Exception as exc:
                # Hand back a plain description, not the exception: an exception passed
                # between threads drags its traceback along, and the frames in it form
                # reference cycles that the disabled collector would never free.
                outcome = _Failure(
                    type(exc).__name__,
                    str(getattr(exc, "reason", None) or exc),
                    str(getattr(exc, "field", "") or ""),
                )
            future.set_result(outcome)

    def _fail_pending(self, reason: str) -> None:
        while self._inbox:
            _, future = self._inbox.popleft()
            if future.set_running_or_notify_cancel():
                future.set_result(_Failure("LoopError", reason, ""))

    # -- the tick -----------------------------------------------------------------------------
    def step(self) -> None:
        """One tick (public for tests and benchmarks)."""
        if self.mode is Mode.STOPPED:
            self._stopped_tick()
            return
        if self._self_paced:
            self._pacer.wait()
        try:
            state = self.arm.read_once()
        except (ControlError, DriverError) as exc:
            self._arm_stopped(exc)
            return
        started = time.perf_counter()
        self.timing.tick_started(started, state.time_s)
        self._skip_rest = False
        tick = self._sense(state)
        if self._timed and state.time_s >= self._timed[0][0]:
            self._timed.pop(0)[1](self)
        self._drain_commands(tick)
        self._drain_inbox()
        if self._skip_rest:  # the devices' state changed under this tick's (``resync``)
            self.timing.tick_finished(time.perf_counter())
            return
        expiry = self.watchdog.check(state.time_s)
        if expiry is not None and self.mode is Mode.TWIST:
            self._set_mode(Mode.HOLD, "watchdog", Hold(state.ee_pose, self._q_nominal))
            self.events.publish(
                Kind.WATCHDOG,
                "watchdog",
                f"no twist within {(expiry.deadline_s - expiry.received_s) * 1e3:.0f} ms of "
                f"seq {expiry.last_seq}: holding",
                expiry.as_dict(),
            )
        violation = self.safety.assess(state.q, state.dq, state.ee_pose[:3, 3], tick.force_n)
        if violation is not None:
            self._safety_stop(tick, violation)
        tau = self._torques(tick)
        safe = self.safety.shape(tau, state.q, state.dq, tick.terms.jacobian, state.ee_pose[:3, 3])
        try:
            self.arm.write_once(TorqueCommand(safe))
        except (ControlError, DriverError) as exc:
            self._arm_stopped(exc)
            return
        if self._latency_stamp_ns:
            self.timing.command_applied((time.time_ns() - self._latency_stamp_ns) * 1e-9)
            self._latency_stamp_ns = 0
        self._publish(tick)
        self.timing.tick_finished(time.perf_counter())

    def _sense(self, state: ArmState) -> Tick:
        self.dt_s = state.time_s - self.now_s if 0.0 < state.time_s - self.now_s < 0.01 else 0.001
        self.now_s = state.time_s
        terms = ModelTerms.of(self.arm.model, state)
        ee_twist = kernels.jacobian_product(terms.jacobian, state.dq)
        wrench_base, force = self._wrench(state)
        tick = Tick(state, terms, ee_twist, wrench_base, force, self.dt_s)
        self.tick = tick
        return tick

    def _wrench(self, state: ArmState) -> tuple[NDArray[np.float64], float]:
        sensor = self.force_torque
        if sensor is None:
            return _ZEROS6, math.nan
        try:
            self._sample = sensor.read(timeout_s=0.0)
        except DeviceTimeoutError:
            pass
        except DriverError:
            self._sample = None
        sample = self._sample
        fresh = sample is not None and state.time_s - sample.time_s <= FT_STALE_S
        if fresh != (not self._ft_stale):
            self._ft_stale = not fresh
            self.events.publish(
                Kind.INFO,
                "force_torque",
                "F/T samples resumed" if fresh else f"{FT_SILENT}: the force limit is blind",
            )
            if not fresh and self.mode in (Mode.TWIST, Mode.SKILL):
                # Moving with the force limit blind is what the limit is there to prevent.
                self.stop_motion(f"safety stop: {FT_SILENT} for {FT_STALE_S * 1e3:g} ms")
        if sample is None or not fresh:
            self._contact_force_n = math.nan
            return _ZEROS6, math.nan
        out, magnitude = wrench_in_base(
            state.ee_pose, self._ee_to_sensor, sample.force_n, sample.torque_nm
        )
        if math.isnan(self._contact_force_n):
            self._contact_force_n = magnitude
        else:  # first-order low-pass: impacts are brief, a push that stays is what counts
            alpha = min(1.0, self.dt_s / self._force_filter_s)
            self._contact_force_n += alpha * (magnitude - self._contact_force_n)
        return out, self._contact_force_n

    def _torques(self, tick: Tick) -> NDArray[np.float64]:
        if self.mode is Mode.SKILL:
            return self._skill_torques(tick)
        controller = self._controller
        if controller is None:  # a hold that waits for a fresh state (after a reset)
            controller = Hold(tick.state.ee_pose, self._q_nominal)
            self._controller = controller
        tau = controller.torques(tick)
        if not all_finite(tau):
            self._set_mode(
                Mode.HOLD, "non-finite torque", Hold(tick.state.ee_pose, self._q_nominal)
            )
            return np.zeros(7)
        return tau

    def _skill_input(self, tick: Tick, elapsed_s: float) -> SkillInput:
        """What a skill sees of ``tick``, ``elapsed_s`` into its run."""
        return SkillInput(
            tick.state,
            tick.terms,
            tick.ee_twist,
            tick.wrench_base,
            self._gripper_width(),
            tick.dt_s,
            elapsed_s,
        )

    def _skill_torques(self, tick: Tick) -> NDArray[np.float64]:
        runner, plan, executor = self.runner, self.runner.plan, self._executor
        assert plan is not None and executor is not None
        skill_input = self._skill_input(tick, runner.elapsed(tick.state.time_s))
        out = runner.step(skill_input)
        source = f"skill:{plan.id}"
        for event in out.events:
            kind = {"transition": Kind.TRANSITION, "contact": Kind.CONTACT}.get(
                event.kind, Kind.INFO
            )
            self.events.publish(kind, source, event.message, dict(event.details))
        over = plan.max_force_n is not None and tick.force_n > plan.max_force_n
        self._skill_force_over = self._skill_force_over + 1 if over else 0
        if plan.max_force_n is not None and self._skill_force_over >= self._force_debounce:
            message = (
                f"contact force {tick.force_n:.1f} N exceeds the skill's {plan.max_force_n:g} N"
            )
            self.events.publish(
                Kind.SAFETY_STOP,
                "safety",
                message,
                {"condition": CONTACT_FORCE, "force_n": tick.force_n, "skill": plan.id},
            )
            self._finish_skill(SkillStatus.FAILED, f"safety stop: {message}")
            return self._hold_now(tick, "skill force limit")
        if out.status is not SkillStatus.RUNNING:
            self._finish_skill(out.status, out.message, dict(out.result or {}))
            if out.status is SkillStatus.DONE and isinstance(out.command, Pose):
                # A finished move holds its target, not wherever it settled within tolerance.
                hold = Hold(out.command.target, self._q_nominal)
                self._set_mode(Mode.HOLD, "skill done", hold)
                return hold.torques(tick)
            return self._hold_now(tick, f"skill {out.status.value}")
        tau = executor.torques(out.command, tick)
        if not all_finite(tau):
            self._finish_skill(SkillStatus.FAILED, "the skill's command gave non-finite torques")
            return self._hold_now(tick, "skill failed")
        return tau

    def _hold_now(self, tick: Tick, reason: str) -> NDArray[np.float64]:
        hold = Hold(tick.state.ee_pose, self._q_nominal)
        self._set_mode(Mode.HOLD, reason, hold)
        return hold.torques(tick)

    def _publish(self, tick: Tick) -> None:
        if self._wrench_pub is not None and self._sample is not None:
            self._wrench_pub.maybe_publish(self._sample)
        self._state_pub.maybe_publish(
            tick.state,
            tick.ee_twist,
            tick.wrench_base,
            self._gripper_width(),
            self.mode.value,
            self.runner.active_id,
            self.safety.tripped,
        )
        if self._skill_pub is not None:
            self._skill_pub.maybe_publish(tick.state.time_s, self.runner.plan)

    # -- commands -----------------------------------------------------------------------------
    def _drain_commands(self, tick: Tick | None) -> None:
        commands = self._commands
        for _ in range(MAX_COMMANDS_PER_TICK):
            stop = commands.next_stop()
            if stop is None:
                break
            self._handle_command("cmd/stop", self._on_stop, stop, tick)
        for _ in range(MAX_COMMANDS_PER_TICK):
            twist = commands.next_twist()
            if twist is None:
                break
            self._handle_command("cmd/twist", self._on_twist, twist, tick)

    def _handle_command(
        self,
        source: str,
        handler: Callable[[Any, Tick | None], None],
        received: ReceivedStop | ReceivedTwist,
        tick: Tick | None,
    ) -> None:
        """Run one command's handler. Whatever a client sent, and whatever bug of ours it
        meets, it is rejected alone: it never counts toward ending the loop."""
        try:
            handler(received, tick)
        except Exception as exc:
            self.events.reject(source, "payload", f"not applied: internal error {exc!r}")

    def _on_stop(self, stop: ReceivedStop, tick: Tick | None) -> None:
        reason = stop.reason
        if stop.refusal is not None:
            # Stopping is the safe reading of a garbled stop: stop, and say it was garbled.
            refusal = stop.refusal
            self.events.reject("cmd/stop", refusal.field, f"{refusal.reason}; stopped anyway")
            reason = "malformed stop command"
        elif self._recordings.active:
            self._recordings.offer(self._stop_key, stop.payload, round(self.now_s * 1e9))
        self.stop_motion(f"stop: {reason}" if reason else "stop")

    def _on_twist(self, received: ReceivedTwist, tick: Tick | None) -> None:
        target = received.target
        if target is None:
            assert received.refusal is not None
            self.events.reject("cmd/twist", received.refusal.field, received.refusal.reason)
            return
        ids = {"client": target.client, "seq": target.seq}
        if self._ft_stale:
            self.events.reject("cmd/twist", "force_torque", f"{FT_SILENT}: not moving", ids)
            return
        if self.mode not in (Mode.HOLD, Mode.TWIST) or tick is None:
            self.events.reject(
                "cmd/twist",
                "mode",
                f"twists are taken in hold and twist modes; the mode is {self.mode.value}",
                ids,
            )
            return
        # The deadline counts from the stamp, not from arrival: a command that waited out a
        # stall (of the network, or of this process) is too late to apply.
        age_s = (self._wall_clock_ns() - target.stamp_ns) * 1e-9
        if age_s > target.deadline_s:
            self.events.reject(
                "cmd/twist",
                "stamp",
                f"sent {age_s * 1e3:.0f} ms ago, past its {target.deadline_s * 1e3:g} ms "
                "deadline: too late to apply",
                ids,
            )
            return
        if age_s < -MAX_CLOCK_AHEAD_S:
            self.events.reject(
                "cmd/twist",
                "stamp",
                f"{-age_s * 1e3:.0f} ms ahead of the daemon's clock: stamp in the daemon's "
                "clock (srv/time gives it)",
                ids,
            )
            return
        now = tick.state.time_s
        refusal = self._claim(target.client, received.sender) or self.watchdog.refusal(
            target.client, target.seq, now
        )
        if refusal is not None:
            self.events.reject("cmd/twist", *refusal, ids)
            return
        if self.mode is Mode.HOLD:
            self._set_mode(
                Mode.TWIST,
                f"twist from {target.client}",
                TwistFollower(tick.state.ee_pose, self._q_nominal),
            )
        follower = self._controller
        assert isinstance(follower, TwistFollower)
        follower.twist = target.twist
        self.watchdog.accept(target.client, target.seq, now, target.deadline_s - max(age_s, 0.0))
        self._latency_stamp_ns = target.stamp_ns
        if self._recordings.active:
            self._recordings.offer(self._twist_key, received.payload, round(now * 1e9))

    def _claim(self, client: str, sender: str) -> tuple[str, str] | None:
        """(field, reason) why ``client`` may not move the arm now: the key names another
        certificate (with TLS), or another client holds the command lease; else None, and
        the lease, if ``client`` holds it, is renewed."""
        if self._identity_in_key and client != sender:
            return "client", f"{client!r}, but the key (and so the certificate) names {sender}"
        try:
            self.lease.command(client)
        except LeaseHeldError as exc:
            return exc.field, exc.reason
        return None

    def stop_motion(self, reason: str) -> None:
        """End any skill or twist and hold where the robot is (loop thread)."""
        if self.mode is Mode.STOPPED:
            return
        if self.runner.plan is not None:
            self._finish_skill(SkillStatus.ABORTED, reason)
        self.watchdog.disarm()
        self._set_mode(Mode.HOLD, reason, self._hold_here())

    def _hold_here(self) -> Hold | None:
        return None if self.tick is None else Hold(self.tick.state.ee_pose, self._q_nominal)

    # -- modes --------------------------------------------------------------------------------
    def _set_mode(
        self,
        mode: Mode,
        reason: str,
        controller: Idle | Teach | Hold | TwistFollower | None,
        announce: bool = True,
    ) -> None:
        previous = self.mode
        self.mode = mode
        self._controller = controller
        if mode is not Mode.TWIST:
            self.watchdog.disarm()
        if announce and (previous is not mode or mode is Mode.HOLD):
            self.events.publish(
                Kind.MODE_CHANGED,
                "mode",
                f"{previous.value} -> {mode.value} ({reason})",
                {"from": previous.value, "to": mode.value, "reason": reason},
            )

    def request_mode(self, mode: Mode) -> dict[str, Any]:
        """Switch to a client-requested mode (loop thread). From ``stopped`` this recovers the
        arm first."""
        if self.mode is Mode.STOPPED:
            self._recover()
        if self.runner.plan is not None:
            self._finish_skill(SkillStatus.ABORTED, f"mode {mode.value} requested")
        pose = self.tick.state.ee_pose if self.tick is not None else self.arm.read_state().ee_pose
        controllers: dict[Mode, Callable[[], Idle | Teach | Hold | TwistFollower]] = {
            Mode.IDLE: Idle,
            Mode.TEACH: Teach,
            Mode.HOLD: lambda: Hold(pose, self._q_nominal),
            Mode.TWIST: lambda: TwistFollower(pose, self._q_nominal),
        }
        if mode not in controllers:
            raise LoopError(f"mode {mode.value} cannot be requested", "mode")
        self._set_mode(mode, "requested", controllers[mode]())
        if mode is Mode.TWIST:  # nothing streamed yet: hold unless a twist arrives in time
            self.watchdog.accept("", 0, self.now_s, self._default_deadline_s)
        return {"mode": self.mode.value}

    def _recover(self) -> None:
        try:
            self.arm.recover()
            self.arm.start_control(ControlMode.TORQUE)
        except DriverError as exc:
            raise LoopError(f"the arm did not recover: {exc}") from None
        self.safety.reset()
        self.tick = None
        self._set_mode(Mode.HOLD, "recovered", None)

    # -- skills -------------------------------------------------------------------------------
    def start_skill(self, plan: SkillPlan) -> dict[str, Any]:
        """Start a built skill on this tick (loop thread). Raises SkillSpecError (from the
        skill's ``start``) or LoopError."""
        if self.mode is Mode.STOPPED:
            raise LoopError("the arm is stopped; request a mode first to recover it", "mode")
        if self.runner.plan is not None:
            raise LoopError(f"skill {self.runner.plan.id} is running; abort it first", "skill")
        tick = self.tick
        if tick is None:
            raise LoopError("no state yet; try again")
        if self._ft_stale:
            raise LoopError(f"{FT_SILENT}: the force limit is blind; not moving", "force_torque")
        posture = self._q_nominal if plan.posture_rad is None else self._posture(plan)
        first = self._skill_input(tick, 0.0)
        self.runner.start(plan, first, self._limits, tick.state.time_s)
        self._executor = CommandExecutor(tick.state.ee_pose, posture, self.arm.limits)
        self._skill_force_over = 0
        self._set_mode(Mode.SKILL, f"skill {plan.id}", None)
        self.events.publish(
            Kind.SKILL_STARTED,
            f"skill:{plan.id}",
            f"{plan.type_name} {plan.id} started",
            {"id": plan.id, "type": plan.type_name, "spec": dict(plan.spec)},
        )
        return {"id": plan.id, "type": plan.type_name}

    def _posture(self, plan: SkillPlan) -> NDArray[np.float64]:
        """The skill's own null-space posture, checked against this arm's joint limits."""
        posture = np.array(plan.posture_rad, dtype=np.float64)
        lo, hi = self.arm.limits.q_min_rad, self.arm.limits.q_max_rad
        outside = np.flatnonzero((posture < lo) | (posture > hi))
        if outside.size:
            j = int(outside[0])
            raise LoopError(
                f"joint {j + 1} at {posture[j]:.3f} rad is outside its limits "
                f"[{lo[j]:.3f}, {hi[j]:.3f}]",
                "posture_rad",
            )
        return posture

    def abort_skill(self, skill_id: str | None) -> dict[str, Any]:
        plan = self.runner.plan
        if plan is None:
            raise LoopError("no skill is running", "id")
        if skill_id is not None and skill_id != plan.id:
            raise LoopError(f"skill {skill_id!r} is not running ({plan.id} is)", "id")
        record = self._finish_skill(SkillStatus.ABORTED, "aborted by a client")
        self._set_mode(Mode.HOLD, "skill aborted", self._hold_here())
        return record or {}

    def _finish_skill(
        self, status: SkillStatus, message: str, result: dict[str, Any] | None = None
    ) -> dict[str, Any] | None:
        plan = self.runner.plan
        record = self.runner.finish(status, self.now_s, message, result)
        self._executor = None
        if record is None or plan is None:
            return None
        details = record.as_dict()
        kind = Kind.SKILL_DONE if status is SkillStatus.DONE else Kind.SKILL_FAILED
        verb = {"done": "done", "failed": "failed", "aborted": "aborted"}[status.value]
        text = f"{plan.type_name} {plan.id} {verb}" + (f": {message}" if message else "")
        self.events.publish(kind, f"skill:{plan.id}", text, details)
        return details

    # -- safety and reflexes ------------------------------------------------------------------
    def _safety_stop(self, tick: Tick, violation: Violation) -> None:
        details = {
            "condition": violation.condition,
            "severity": violation.severity,
            "mode": self.mode.value,
            "skill": self.runner.active_id,
            **violation.details,
        }
        self.events.publish(Kind.SAFETY_STOP, "safety", violation.message, details)
        if self.runner.plan is not None:
            self._finish_skill(SkillStatus.FAILED, f"safety stop: {violation.message}")
        self._set_mode(
            Mode.HOLD, f"safety: {violation.condition}", Hold(tick.state.ee_pose, self._q_nominal)
        )

    def _arm_stopped(self, exc: Exception) -> None:
        """The arm stopped itself (reflex) or went away: report, end control, wait."""
        reasons = list(getattr(exc, "reasons", ())) or [type(exc).__name__]
        self.events.publish(
            Kind.SAFETY_STOP,
            "arm",
            f"the arm stopped: {exc}",
            {"condition": "reflex", "reasons": reasons, "mode": self.mode.value},
        )
        if self.runner.plan is not None:
            self._finish_skill(SkillStatus.FAILED, f"the arm stopped: {exc}")
        self._set_mode(Mode.STOPPED, "arm stopped", None)
        try:
            self.arm.stop_control()
        except DriverError:
            pass

    def _stopped_tick(self) -> None:
        """While the arm is on its brakes: keep publishing its state at the loop rate and keep
        answering requests (a mode request recovers it)."""
        self._pacer.wait()
        self._skip_rest = False
        try:
            state = self.arm.read_state()
        except DriverError:
            self._drain_commands(None)
            self._drain_inbox()
            return
        started = time.perf_counter()
        self.timing.tick_started(started, state.time_s)
        self.now_s = state.time_s
        self._drain_commands(None)
        self._drain_inbox()
        if self.mode is Mode.STOPPED:
            self._state_pub.maybe_publish(
                state,
                _ZEROS6,
                _ZEROS6,
                self._gripper_width(),
                self.mode.value,
                "",
                self.safety.tripped,
            )
        self.timing.tick_finished(time.perf_counter())

    # -- the world changed under the loop -------------------------------------------------------
    def teach_damping(self) -> NDArray[np.float64]:
        """Joint damping (7,) [Nm s/rad] of teach mode (what a demonstrator feels)."""
        return TEACH_DAMPING.copy()

    def resync(self, reason: str) -> int:
        """After the devices' state changed under the loop (a backend reset its world, an
        operator put a mechanism back; loop thread): forget everything tied to the old
        state, and hold at the new one from the next tick. Returns the ``seq`` of the last
        state published before: every later one shows the new state."""
        if self.runner.plan is not None:
            self._finish_skill(SkillStatus.ABORTED, reason)
        self.safety.reset()
        self.watchdog.disarm()
        self._bind_frames()
        state = self.arm.read_state()
        self._q_nominal = state.q.copy()
        # The device clock may have been reset with the world: what is told from here on
        # (the hold below, a mode the caller switches to next) carries the new world's time.
        self.now_s = state.time_s
        self._sample = None
        self.tick = None
        self._skip_rest = True
        if self.mode is not Mode.STOPPED:
            self._set_mode(Mode.HOLD, reason, None)
        mark = self._state_pub.new_world()
        with self._world_lock:
            actions, self._world_actions = self._world_actions, []
        for action in actions:
            action()
        return mark

    def before_next_world(self, action: Callable[[], None]) -> Callable[[], bool]:
        """Run ``action()`` at the next ``resync``, before any state of the new world is
        published (a demonstration's recording starts there). Returns ``cancel``: True if
        it withdrew the action before it ran."""
        with self._world_lock:
            self._world_actions.append(action)

        def cancel() -> bool:
            with self._world_lock:
                if action not in self._world_actions:
                    return False
                self._world_actions.remove(action)
                return True

        return cancel
