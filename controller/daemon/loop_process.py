"""The loop process: the devices, the safety layer, the control laws and the skills, ticking
at 1 kHz in a process that loads no zenoh, protobuf or MCAP (docs/architecture.md,
"Processes").

The I/O process (``controller.daemon.split``) starts it (``multiprocessing``, spawned) and
talks to it three ways:

- rings of fixed-size records (``controller.ipc.ring``, ``controller.ipc.records``): a
  ``STATE`` record out every tick and a ``SKILL`` record while an ECE skill runs; the
  streamed commands in, decoded and checked by the I/O process (``TWIST``, ``STOP``);
- a request pipe: requests as data (``controller.daemon.loop_requests``), pickled, run on
  the loop thread by ``ControlLoop.call`` from a small pool of request threads here; each
  reply goes back on the same pipe;
- an event pipe: a ``Hello`` once the loop holds the arm, then every event of the loop.

Everything but the loop thread spends its time blocked in a pipe, outside the interpreter
lock. When the I/O process goes away (its request pipe ends), the loop stops any motion,
holds for ``loop.SHUTDOWN_HOLD_TICKS`` and ends control: a real Panda then stands on its
brakes, the sim arm where it is. Then this process exits.
"""

from __future__ import annotations

import ctypes
import gc
import importlib
import logging
import math
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, is_dataclass
from multiprocessing.connection import Connection
from queue import SimpleQueue
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from controller.daemon.devices import DeviceChoice, Devices, open_devices
from controller.daemon.gripper import GripperCommand, GripperService, run_command
from controller.daemon.lease import CommandLease
from controller.daemon.loop import ControlLoop, LoopError
from controller.daemon.modes import Mode
from controller.daemon.plugins import DaemonPlugin, load_plugin
from controller.daemon.ports import (
    EventOutput,
    Kind,
    ReceivedStop,
    ReceivedTwist,
    Refusal,
    RejectBudget,
    TwistTarget,
)
from controller.daemon.safety import SafetyConfig, SafetyMonitor
from controller.daemon.skills.base import SkillSpecError
from controller.daemon.skills.registry import SkillPlan
from controller.daemon.timing import SKILL_PERIOD_MS, DeviceClockSlots
from controller.ipc import records
from controller.ipc.frame_sink import RingFrameSink
from controller.ipc.records import MAX_PARTICLES, MODES, get_text, put_text
from controller.ipc.ring import RecordRing, RingReader
from controller.ipc.state_record import StateRecord
from drivers.arm import ArmState
from drivers.camera import CameraIntrinsics, RgbdCamera
from drivers.camera_process import ProcessCamera
from drivers.errors import DriverError
from drivers.force_torque import WrenchSample
from drivers.gripper import GripperLimits, GripperState

log = logging.getLogger(__name__)
#: How long a lossless state record waits for the I/O process' publisher at most [s].
LOSSLESS_WAIT_S = 1.0
#: Request threads: one may wait out a slow request (a skill's build) while others go on.
REQUEST_THREADS = 4
#: The modules the loop process must never load.
WIRE_MODULES = ("zenoh", "google", "mcap", "mcap_protobuf", "foxglove_schemas_protobuf")
_MODE_CODES = {mode: code for code, mode in enumerate(MODES)}
PR_SET_PDEATHSIG = 1  # linux/prctl.h
#: SCHED_FIFO priority of the loop when the settings leave it to the layout: above every
#: normal thread of the host, below the kernel's own real-time work (its interrupt threads
#: run at 50 on a PREEMPT_RT kernel, and the loop must not hold them off).
FIFO_PRIORITY = 49


@dataclass(frozen=True)
class LoopSettings:
    """What the loop process is started with (picklable, and free of the wire's types).

    Attributes:
        devices: Where the devices come from (the camera is the I/O side's business).
        robot: The robot's name.
        safety: The safety layer's limits.
        default_deadline_s: How long a requested twist mode waits for a first twist [s].
        lease_lapse_s: The command lease's lapse [s].
        realtime_priority: SCHED_FIFO priority of the loop thread (0: none; None:
            ``FIFO_PRIORITY`` for real devices that pace the loop, whose ``read_once``
            blocks, none for the sim, whose pacer spins the last 1.5 ms of each tick and at
            SCHED_FIFO would take its core whole).
        switch_interval_s: The interpreter's switch interval while the loop runs [s].
        gripper_rate_hz: How often the gripper's state is read [Hz].
        identity_in_key: Twists name their sender in the key (mutual TLS).
        command_keys: (twist key, stop key), as the events name them.
        rings: Ring name by role: ``state``, ``skill``, ``gripper``, ``twist``, ``stop``.
        parent_pid: The I/O process (its death ends the loop too).
    """

    devices: DeviceChoice
    robot: str
    safety: SafetyConfig
    default_deadline_s: float
    lease_lapse_s: float
    realtime_priority: int | None
    switch_interval_s: float
    gripper_rate_hz: float
    identity_in_key: bool
    command_keys: tuple[str, str]
    rings: dict[str, str] = field(default_factory=dict)
    parent_pid: int = 0


@dataclass(frozen=True)
class Hello:
    """The loop process' first word: it holds the arm, and this is what it opened."""

    pid: int
    backends: dict[str, str]
    flange_to_ee: NDArray[np.float64]
    flange_to_sensor: NDArray[np.float64] | None
    real_time: bool
    paced_by_caller: bool
    plugin_info: dict[str, str]
    recording_metadata: dict[str, str]
    realtime_priority: int
    wire_modules: list[str]
    camera: CameraIntrinsics | None = None  # the camera that can stream (``StartCamera``)
    camera_rate_hz: float = 0.0
    gripper_limits: GripperLimits | None = None  # None: no gripper


# -- the loop's outputs ----------------------------------------------------------------------
class RingState:
    """``ports.StateOutput`` into the ``STATE`` ring: one record a tick, filled in place
    (nothing allocated but where the skill or the errors change). The F/T sample rides in the
    same record (``RingWrench``).

    ``lossless``: for a loop that no wall clock paces (the sim's fast pace), which would
    otherwise outrun the I/O process' publisher and lap it: the record waits while half the
    ring is not yet acknowledged, as in one process the loop waits for its publishing.
    """

    def __init__(self, ring: RecordRing, tick_fd: int, lossless: bool = False) -> None:
        self._ring = ring
        self._tick_fd = tick_fd
        self._lossless = lossless
        self._record = StateRecord()
        self._mode = -1
        self._skill = ""
        self._errors: tuple[str, ...] = ()
        self._ft_valid = False
        self.sample: WrenchSample | None = None
        #: How many events the loop has sent (``PipeEvents.sent``).
        self.events_sent: Callable[[], int] = lambda: 0

    def _wait_for_the_publisher(self) -> None:
        deadline = time.monotonic() + LOSSLESS_WAIT_S
        while self._ring.unacknowledged >= self._ring.capacity // 2:
            if time.monotonic() > deadline:  # the I/O process is gone or stuck: go on
                return
            time.sleep(0.0002)

    def new_world(self) -> int:
        """Count the new world into the records to come (``world``), and return the records
        written: the index of the first record that shows it."""
        self._record.record["world"] += 1
        return self._ring.written

    @property
    def written(self) -> int:
        """The records written so far."""
        return self._ring.written

    @property
    def world(self) -> int:
        """How many times the devices' state changed under the loop so far."""
        return int(self._record.record["world"][0])

    def maybe_publish(
        self,
        state: ArmState,
        ee_twist: NDArray[np.float64],
        wrench_base: NDArray[np.float64],
        gripper_width_m: float,
        mode: str,
        active_skill: str,
        errors: tuple[str, ...],
    ) -> None:
        sample = self.sample
        self._record.fill(
            state.time_s,
            state.q,
            state.dq,
            state.tau_j,
            state.tau_ext,
            state.ee_pose,
            ee_twist,
            wrench_base,
            gripper_width_m,
            sample,
            self.events_sent(),
        )
        r = self._record.record
        code = _MODE_CODES[mode]
        if code != self._mode:
            self._mode = code
            r["mode"] = code
        if (sample is not None) != self._ft_valid:
            self._ft_valid = sample is not None
            r["ft_valid"] = self._ft_valid
        if active_skill != self._skill:
            self._skill = active_skill
            r["active_skill"] = put_text(active_skill, 64)
        every = state.errors + errors if state.errors else errors
        if every != self._errors:
            self._errors = every
            r["errors"] = put_text("\n".join(every), 512)
        if self._lossless and self._ring.unacknowledged >= self._ring.capacity // 2:
            self._wait_for_the_publisher()
        self._ring.write_row(self._record.row)
        os.eventfd_write(self._tick_fd, 1)  # wakes the I/O process' publisher


class RingWrench:
    """``ports.WrenchOutput``: hands each sample to the state record (the loop publishes the
    wrench before the state)."""

    def __init__(self, state: RingState) -> None:
        self._state = state

    def maybe_publish(self, sample: WrenchSample) -> None:
        self._state.sample = sample


class RingSkill:
    """``ports.SkillOutput`` into the ``SKILL`` ring, once per ``SKILL_PERIOD_MS``."""

    def __init__(self, ring: RecordRing) -> None:
        self._ring = ring
        self._record = np.zeros((), records.SKILL)
        self._slots = DeviceClockSlots(SKILL_PERIOD_MS)

    def maybe_publish(self, time_s: float, plan: SkillPlan | None) -> None:
        due = self._slots.due(time_s)  # every tick, a skill or not: see DeviceClockSlots
        if plan is None or not due:
            return
        live = plan.skill.live()
        if live is None:
            return
        r = self._record
        particles = np.asarray(live.particles, dtype=np.float32).ravel()[: MAX_PARTICLES * 3]
        r["time_s"] = time_s
        r["id"] = put_text(plan.id, 64)
        r["type"] = put_text(plan.type_name, 64)
        r["ece"] = live.ece
        r["motion"] = live.motion
        r["force"] = live.force
        r["direction"] = live.direction
        r["trials"] = live.trials
        r["particle_values"] = particles.size
        r["particles"][: particles.size] = particles
        self._ring.write(r)


class EventRecord(NamedTuple):
    """An event as the loop process sends it to the I/O process on the events pipe."""

    kind: int
    source: str
    message: str
    details: dict[str, Any]
    time_s: float  # device time [s]
    world: int  # the world count it was published in (``RingState.world``)
    mark: int  # the state records written once its tick's is


class PipeEvents:
    """``ports.EventOutput``: events queued for the forwarder thread, which sends them to the
    I/O process (the loop never waits on a pipe). Rejections keep the same budget here as
    there, so a flood of refused twists costs the loop no pipe traffic. Each event carries
    the ``world`` count it was published in (``RingState.world``) and its mark, the state
    records written once its tick's is (``RingState.written`` + 1 on the loop's thread, as
    is, elsewhere): the I/O process publishes it after those, so a client that sees a
    watchdog's event and then asks for a state sees the hold, as in one process."""

    def __init__(self, clock: Any) -> None:
        self.queue: SimpleQueue[tuple[str, Any] | None] = SimpleQueue()
        self._clock = clock
        self._budget = RejectBudget()
        self.world: Callable[[], int] = lambda: 0
        self.written: Callable[[], int] = lambda: 0
        self.loop_thread = 0  # the ident of the thread that runs the ticks
        #: The events queued so far (each state record carries the count: the I/O process
        #: waits for them before a recording's timed stop at that record).
        self.sent = 0
        self._sending = threading.Lock()

    def publish(
        self,
        kind: int,
        source: str,
        message: str,
        details: Any = None,
        time_s: float | None = None,
    ) -> None:
        when = self._clock() if time_s is None else time_s
        on_tick = threading.get_ident() == self.loop_thread
        mark = self.written() + (1 if on_tick else 0)
        details = dict(details or {})
        event = EventRecord(int(kind), source, message, details, when, self.world(), mark)
        with self._sending:  # any thread may publish: the count is of events queued
            self.queue.put(("event", event))
            self.sent += 1

    def pair_with(self, state: RingState) -> None:
        """Mark each event with ``state``'s counts, and ``state``'s records with the events
        sent; called on the thread that runs the ticks."""
        self.world = lambda: state.world
        self.written = lambda: state.written
        state.events_sent = lambda: self.sent
        self.loop_thread = threading.get_ident()

    def reject(self, source: str, field: str, reason: str, extra: Any = None) -> None:
        event = self._budget.rejection(source, field, reason, extra)
        if event is not None:
            self.publish(Kind.REJECTED, source, *event)


class NoCommandLog:
    """``ports.CommandLog`` of the loop process: the I/O process records the commands as
    it takes them off zenoh."""

    active = False

    def offer(self, key: str, data: bytes, log_time_ns: int) -> None:  # pragma: no cover
        return None


class RingCommands:
    """``ports.CommandSource`` over the ``TWIST`` and ``STOP`` rings."""

    def __init__(self, twists: RecordRing, stops: RecordRing) -> None:
        self._twist_ring, self._stop_ring = twists, stops
        self._twists = twists.reader()
        self._stops = stops.reader()
        self._buffer = np.zeros(1, records.COMMAND)

    def next_stop(self) -> ReceivedStop | None:
        r = self._next(self._stops, self._stop_ring)
        if r is None:
            return None
        text = get_text(r["text"])
        if r["refused"]:
            return ReceivedStop("", Refusal(get_text(r["field"]), text), b"")
        return ReceivedStop(text, None, b"")

    def next_twist(self) -> ReceivedTwist | None:
        r = self._next(self._twists, self._twist_ring)
        if r is None:
            return None
        target = TwistTarget(
            get_text(r["client"]),
            int(r["seq"]),
            np.array(r["twist"], dtype=np.float64),
            float(r["deadline_s"]),
            int(r["stamp_ns"]),
        )
        return ReceivedTwist(target, None, get_text(r["sender"]), b"")

    def _next(self, reader: RingReader, ring: RecordRing) -> np.void | None:
        """The next command of ``ring``, or None. Most ticks nothing came: then one
        counter is compared, and nothing read."""
        if reader.cursor >= ring.written or reader.read(self._buffer).count == 0:
            return None
        record: np.void = self._buffer[0]
        return record


# -- work off the loop thread ---------------------------------------------------------------------
class LoopHost:
    """What the process of the loop holds besides the loop: the requests that must not run
    on the loop thread (a gripper move, a tare) get it (``OffLoop``). The loop process has
    one; a daemon with its loop on its main thread builds one too, and runs the same
    requests itself (``services.Services``)."""

    def __init__(
        self,
        loop: ControlLoop,
        devices: Devices,
        plugin: DaemonPlugin,
        gripper: GripperService | None,
        events: EventOutput,
    ) -> None:
        self.loop = loop
        self.devices = devices
        self.plugin = plugin
        self.gripper = gripper
        self.events = events
        self.camera_watch: threading.Thread | None = None
        #: The frame ring the camera streams into (``StartCamera``), made by the I/O process.
        self.camera_ring = ""
        self.stopping = threading.Event()


class OffLoop:
    """A request run beside the loop, not on the loop thread (on a request thread of the
    loop process, or a service's thread): ``run(host)`` may wait (a device's own command),
    and the loop ticks on meanwhile."""

    off_loop = True

    def run(self, host: LoopHost) -> Any:
        raise NotImplementedError


@dataclass(frozen=True)
class StartCamera(OffLoop):
    """Connect the camera and have its own process stream its frames into the ring ``ring``
    (made by the I/O process for ``Hello.camera``'s size), so that no frame passes through
    this process: a camera that can be built anywhere is built again in a process of its
    own (``drivers.camera_process``); one made from this process' state makes its frames
    in a process of its own already (one that renders starts its renderer: a second or
    two). Returns once it streams, "" then, or why it did not start; later failures come as
    events."""

    ring: str

    def run(self, host: LoopHost) -> str:
        camera, config = host.devices.camera, host.devices.camera_config
        if camera is None:
            return "the loop process has no camera to stream"
        if host.camera_watch is not None:
            return "the camera was started already (the daemon starts it once)"
        if camera.portable and config is not None:
            camera = host.devices.camera = ProcessCamera(config)
        try:
            camera.connect()
        except (DriverError, OSError) as exc:
            return str(exc)
        if not camera.stream_into(RingFrameSink.for_camera(self.ring, camera)):
            camera.close()
            return f"the {camera.backend} camera cannot stream from a process of its own"
        host.camera_ring = self.ring
        host.camera_watch = threading.Thread(
            target=_watch_stream, args=(host, camera), name="camera-watch", daemon=True
        )
        host.camera_watch.start()
        return ""


@dataclass(frozen=True)
class RunGripper(OffLoop):
    """A gripper command for ``client``, waited for: (ok, the state after)."""

    command: GripperCommand
    client: str

    def run(self, host: LoopHost) -> tuple[bool, dict[str, Any]]:
        if host.gripper is None:
            raise LoopError("this robot has no gripper", "action")
        return run_command(host.gripper, host.loop.lease, self.client, self.command)


@dataclass(frozen=True)
class StopGripper(OffLoop):
    """Stop the fingers now; returns the gripper's state."""

    def run(self, host: LoopHost) -> dict[str, Any]:
        if host.gripper is None:
            raise LoopError("this robot has no gripper", "action")
        host.gripper.stop_motion()
        return host.gripper.state_dict()


@dataclass(frozen=True)
class BiasForceTorque(OffLoop):
    """Take the F/T sensor's bias over ``samples``; returns (force, torque) after [N, Nm]."""

    samples: int

    def run(self, host: LoopHost) -> tuple[list[float], list[float]]:
        sensor, arm = host.devices.force_torque, host.devices.arm
        if sensor is None:
            raise LoopError("this robot has no F/T sensor", "samples")
        if host.loop.mode is Mode.STOPPED and arm.paced_by_caller:
            # A self-paced world steps with the loop's arm, which a stop leaves on its brakes.
            raise LoopError(
                "the arm is stopped, and this world steps only with it: recover first", "mode"
            )
        sensor.bias(self.samples)
        sample = sensor.read(timeout_s=0.5)
        return sample.force_n.tolist(), sample.torque_nm.tolist()


@dataclass(frozen=True)
class ResetWorld(OffLoop):
    """The backend puts its world back (the sim resets its scene), and on the same tick the
    loop forgets the old one. Returns (how, the resync's mark)."""

    client: str

    def run(self, host: LoopHost) -> tuple[str, int]:
        plugin = host.plugin

        def reset(loop: ControlLoop) -> tuple[str, int]:
            loop.lease.command(self.client)
            how = plugin.reset_world(loop)
            return how, loop.resync("world reset")

        result: tuple[str, int] = host.loop.call(reset)
        return result


@dataclass(frozen=True)
class DescribeBackend(OffLoop):
    """The backend plug-in's info and recording metadata, as it says them now."""

    def run(self, host: LoopHost) -> tuple[dict[str, str], dict[str, str]]:
        return host.plugin.info(), host.plugin.recording_metadata()


@dataclass(frozen=True)
class ArmLoopReport(OffLoop):
    """The arm's own report of its control loop, where it keeps one (libfranka's rate and
    command success, ``FrankaArm.loop_report``), as a dict; None otherwise."""

    def run(self, host: LoopHost) -> dict[str, Any] | None:
        report = getattr(host.devices.arm, "loop_report", None)
        value = None if report is None else report()
        return asdict(value) if is_dataclass(value) and not isinstance(value, type) else None


class RingGripper:
    """The gripper poller's states into the ``GRIPPER`` ring (the poller's thread)."""

    def __init__(self, ring: RecordRing) -> None:
        self._ring = ring
        self._record = np.zeros((), records.GRIPPER)

    def __call__(self, state: GripperState) -> None:
        r = self._record
        r["time_s"] = state.time_s
        r["width_m"] = state.width_m
        r["max_width_m"] = state.max_width_m
        r["is_grasped"] = state.is_grasped
        r["is_moving"] = state.is_moving
        self._ring.write(r)


def _watch_stream(host: LoopHost, camera: RgbdCamera) -> None:
    """Says when the camera's process dies. The thread waits outside the interpreter lock,
    looking once a second."""
    helper_priority()
    while not host.stopping.is_set():
        try:
            camera.wait_stream(timeout_s=1.0)
        except DriverError as exc:
            _camera_stopped(host, exc)
            return


def _camera_stopped(host: LoopHost, exc: DriverError) -> None:
    if not host.stopping.is_set():  # not the camera closed at the end
        host.events.publish(Kind.INFO, "camera", f"camera stopped: {exc}")


# -- the process ---------------------------------------------------------------------------------
def _forward_events(queue: SimpleQueue[tuple[str, Any] | None], conn: Connection) -> None:
    while (item := queue.get()) is not None:
        try:
            conn.send(item)
        except (BrokenPipeError, OSError):
            return


@dataclass(frozen=True)
class _Marked:
    """A request for the loop thread that also returns the count of state records once its
    tick's is written: the I/O process answers after it published those, so a client that
    asks for a state after the reply sees what the request did, as in one process."""

    request: Callable[[ControlLoop], Any]
    state: RingState

    def __call__(self, loop: ControlLoop) -> tuple[Any, int]:
        return self.request(loop), self.state.written + 1


def _answer(
    host: LoopHost, state: RingState, conn: Connection, lock: threading.Lock, message: Any
) -> None:
    """Run one request and send its reply: (id, True, value, mark, world) or (id, False,
    failure, 0, world), the failure as plain data (origin, reason, field, stage); ``mark``:
    the state records to publish before the reply (``_Marked``), 0 for none; ``world``: the
    loop's world count once the request ran, which the I/O process may not have seen in a
    record yet (``LoopProcess.before_next_world``)."""
    request_id, payload, timeout_s, urgent = message
    stage = "prepare"
    try:
        request = pickle.loads(payload)
        if getattr(request, "off_loop", False):
            stage = "off_loop"
            reply: tuple[Any, ...] = (request_id, True, request.run(host), 0)
        else:
            if not callable(request):
                request = request.prepare()  # here, off the loop thread
            stage = "loop"
            value, mark = host.loop.call(_Marked(request, state), timeout_s, urgent)
            reply = (request_id, True, value, mark)
    except LoopError as exc:
        reply = (request_id, False, (exc.origin, exc.reason, exc.field, stage), 0)
    except SkillSpecError as exc:
        reply = (request_id, False, ("SkillSpecError", exc.reason, exc.field, stage), 0)
    except TimeoutError as exc:
        reply = (request_id, False, ("TimeoutError", str(exc), "", stage), 0)
    except Exception as exc:  # a refusal naming its field (a lease held), or a bug of ours
        reason = str(getattr(exc, "reason", None) or exc)
        failure = (type(exc).__name__, reason, str(getattr(exc, "field", "")), stage)
        reply = (request_id, False, failure, 0)
    with lock:
        try:
            conn.send((*reply, state.world))
        except (BrokenPipeError, OSError):
            pass


def _serve_requests(host: LoopHost, state: RingState, conn: Connection) -> None:
    """Take requests until the I/O process hangs up; then ask the loop to end."""
    lock = threading.Lock()
    helper_priority()
    pool = ThreadPoolExecutor(
        REQUEST_THREADS, thread_name_prefix="request", initializer=helper_priority
    )
    try:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                break
            if message is None:
                break
            pool.submit(_answer, host, state, conn, lock, message)
    finally:  # however this thread ends, the loop must not run on unattended
        host.stopping.set()
        host.loop.request_stop()
        pool.shutdown(wait=False, cancel_futures=True)


def _signal_on_parent_death(signum: int, parent_pid: int) -> None:
    """Ask Linux for ``signum`` when the parent dies (PR_SET_PDEATHSIG); raise it now if the
    parent is already gone."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signum)
    if parent_pid and os.getppid() != parent_pid:
        os.kill(os.getpid(), signum)


def _enter_realtime(priority: int, switch_interval_s: float) -> int:
    """Keep the collector out of the ticks (it would pause the loop for milliseconds), make
    other threads hand the interpreter lock back quickly, and ask for SCHED_FIFO. Returns
    the priority granted (0: none)."""
    gc.collect()
    gc.freeze()
    gc.disable()
    sys.setswitchinterval(switch_interval_s)
    return _raise_priority(priority)


def request_fifo(priority: int, policy: int = os.SCHED_FIFO) -> int:
    """SCHED_FIFO ``priority`` (``policy``: with its flags) for the calling thread. Returns
    the priority granted: 0 for none asked, or refused (a warning says why)."""
    if priority <= 0:
        return 0
    try:
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        log.warning("SCHED_FIFO %d refused (%s); running without it", priority, exc)
        return 0
    return priority


def _raise_priority(priority: int) -> int:
    """SCHED_FIFO ``priority`` for the loop thread (this one) and one below for every other
    thread of this process, each with SCHED_RESET_ON_FORK. The helpers must outrank normal
    processes (one preempted while it holds the interpreter lock would hold up the loop),
    and a process they start, the sim camera's renderer, must not inherit real time. A
    thread started later takes its own with ``helper_priority``."""
    if request_fifo(priority, _FIFO) == 0:
        return 0
    _Helpers.priority = priority - 1
    for thread in threading.enumerate():
        if thread is not threading.current_thread() and thread.native_id is not None:
            _set_fifo(thread.native_id, _Helpers.priority)
    return priority


#: SCHED_FIFO, not inherited by processes (nor threads) started from a thread that has it.
_FIFO = os.SCHED_FIFO | os.SCHED_RESET_ON_FORK


class _Helpers:
    #: The helper threads' priority once the loop has its own (0: none).
    priority = 0


def helper_priority() -> None:
    """Give the calling thread the helpers' priority (first thing in a helper thread)."""
    if _Helpers.priority:
        _set_fifo(0, _Helpers.priority)


def _set_fifo(tid: int, priority: int) -> None:
    try:
        os.sched_setscheduler(tid, _FIFO, os.sched_param(priority))
    except OSError as exc:
        log.warning("SCHED_FIFO %d refused for thread %d (%s)", priority, tid, exc)


def _hello(devices: Devices, plugin: DaemonPlugin, granted: int) -> Hello:
    sensor, camera, gripper = devices.force_torque, devices.camera, devices.gripper
    return Hello(
        os.getpid(),
        devices.backends,
        devices.arm.flange_to_ee.copy(),
        None if sensor is None else sensor.flange_to_sensor.copy(),
        devices.arm.real_time,
        devices.arm.paced_by_caller,
        plugin.info(),
        plugin.recording_metadata(),
        granted,
        sorted({m.split(".")[0] for m in sys.modules} & set(WIRE_MODULES)),
        None if camera is None else camera.intrinsics,
        0.0 if camera is None else camera.rate_hz,
        None if gripper is None else gripper.limits,
    )


def _stop_on_signals(loop: ControlLoop, parent_pid: int) -> None:
    """Should the request thread ever miss the I/O process' end, Linux tells this process
    when its parent dies, and the loop ends the same way. SIGTERM or SIGINT sent to this
    process itself ends the loop as the I/O process' end does: hold, end control, exit. (A
    Ctrl-C in the terminal does not reach it: it has a session of its own, and the I/O
    process decides.)"""
    for signum in (signal.SIGUSR1, signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda signum, frame: loop.stop_from_signal())
    _signal_on_parent_death(signal.SIGUSR1, parent_pid)


def control_loop(
    settings: LoopSettings,
    devices: Devices,
    rings: dict[str, RecordRing],
    outputs: PipeEvents,
    tick_fd: int,
    lossless: bool,
) -> tuple[ControlLoop, RingState, GripperService | None]:
    """The loop over ``devices``, its outputs and its commands on the rings, with its state
    output (``RingState``: ``tick_fd``, ``lossless``) and the gripper's poller, if any."""
    state = RingState(rings["state"], tick_fd, lossless)
    outputs.pair_with(state)
    gripper = None
    if devices.gripper is not None:
        gripper = GripperService(
            devices.gripper, RingGripper(rings["gripper"]), settings.gripper_rate_hz
        )
    loop = ControlLoop(
        devices.arm,
        devices.force_torque,
        (lambda: gripper.width_m) if gripper is not None else (lambda: math.nan),
        SafetyMonitor(settings.safety),
        outputs,
        state,
        RingWrench(state) if devices.force_torque is not None else None,
        NoCommandLog(),
        RingCommands(rings["twist"], rings["stop"]),
        settings.command_keys,
        paced=devices.arm.real_time,
        default_deadline_s=settings.default_deadline_s,
        self_paced=devices.arm.paced_by_caller,
        lease=CommandLease(settings.lease_lapse_s),
        identity_in_key=settings.identity_in_key,
        skill_pub=RingSkill(rings["skill"]),
    )
    return loop, state, gripper


def main(settings: LoopSettings, requests: Connection, events: Connection, tick_fd: int) -> None:
    """The loop process' body: open the devices, hold the arm, tick until told to end.
    ``tick_fd``: an eventfd written after each state record."""
    rings = {role: RecordRing.attach(name, DTYPES[role]) for role, name in settings.rings.items()}
    loop: ControlLoop
    outputs = PipeEvents(lambda: loop.now_s)
    forwarder = threading.Thread(
        target=_forward_events, args=(outputs.queue, events), name="events", daemon=True
    )
    forwarder.start()
    devices = None
    host: LoopHost | None = None
    started = False
    try:
        plugin = load_plugin(settings.devices.arm_backend())
        devices = open_devices(settings.devices, settings.robot, plugin)
        plugin.attach(devices)
        loop, state, gripper = control_loop(
            settings, devices, rings, outputs, tick_fd, lossless=not devices.arm.real_time
        )
        loop.start()
        _stop_on_signals(loop, settings.parent_pid)
        host = LoopHost(loop, devices, plugin, gripper, outputs)
        priority = settings.realtime_priority
        if priority is None:  # real hardware paces the loop by blocking; the sim spins
            priority = FIFO_PRIORITY if plugin.real_devices and devices.arm.real_time else 0
        hello = _hello(devices, plugin, _enter_realtime(priority, settings.switch_interval_s))
        outputs.queue.put(("hello", hello))
        started = True
        threading.Thread(
            target=_serve_requests, args=(host, state, requests), name="requests", daemon=True
        ).start()
        loop.run()
    except BaseException as exc:
        if not started:
            outputs.queue.put(("failed", f"{type(exc).__name__}: {exc}"))
        raise
    finally:
        if host is not None:
            host.stopping.set()  # the camera's watch ends once its camera is closed
            if host.gripper is not None:
                host.gripper.close()
        if devices is not None:
            devices.close()
        outputs.queue.put(None)
        forwarder.join(2.0)
        _close_rings(rings, settings.parent_pid, host.camera_ring if host is not None else "")


def _close_rings(rings: dict[str, RecordRing], parent_pid: int, camera_ring: str) -> None:
    """Close the rings; with the I/O process gone, remove them too, the camera's frame ring
    included. It made them and would remove them itself, and Python's resource tracker
    after it; but a crash that takes the tracker along (a killed process group, a cgroup's
    OOM kill) would leave them in /dev/shm for good."""
    orphaned = bool(parent_pid) and os.getppid() != parent_pid
    for ring in rings.values():
        try:
            ring.close()
        except BufferError:  # a reader's view is still alive: the exit frees it
            pass
    if not orphaned:
        return
    for name in [*(ring.name for ring in rings.values()), camera_ring]:
        try:
            if name:  # no camera ring: the camera never streamed
                RecordRing.remove(name)
        except FileNotFoundError:  # the tracker was quicker
            pass


#: The records of each ring, by role (``LoopSettings.rings``).
DTYPES = {
    "state": records.STATE,
    "skill": records.SKILL,
    "gripper": records.GRIPPER,
    "twist": records.COMMAND,
    "stop": records.COMMAND,
}


def _entry(argv: list[str]) -> None:
    """``python -m controller.daemon.loop_process REQUESTS EVENTS TICK``: three inherited
    file descriptors (two sockets, an eventfd); the settings come first on REQUESTS."""
    # This file runs as __main__; what is pickled (the settings, the Hello) must be the
    # classes of the module by its name, as the I/O process knows them.
    module = importlib.import_module("controller.daemon.loop_process")

    requests_fd, events_fd, tick_fd = (int(a) for a in argv)
    requests, events = Connection(requests_fd), Connection(events_fd)
    settings = pickle.loads(requests.recv())
    if not isinstance(settings, module.LoopSettings):
        raise SystemExit("the loop process: its first message must be its LoopSettings")
    logging.basicConfig(level=logging.INFO, format="tether loop: %(message)s")
    module.main(settings, requests, events, tick_fd)


if __name__ == "__main__":
    _entry(sys.argv[1:])
