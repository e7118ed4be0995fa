"""The I/O process' side of the loop process (``tether controller --processes split``;
docs/architecture.md, "Processes").

``LoopProcess`` starts ``controller.daemon.loop_process`` as a child (``python -m``, so
nothing of this process' imports comes along), hands it its settings, and stands in for
the ``ControlLoop`` the services and recordings talk to: ``call`` sends a request (data,
``controller.daemon.loop_requests``) and waits for the reply, ``schedule`` runs an action
on the first state record at or after a device time, and ``now_s`` and ``mode`` come from
the newest state record. Besides ``loop-replies`` and ``loop-watch``, two threads of this
process carry the rest:

- ``loop-state``: woken by an eventfd the loop writes each tick, it reads the ``STATE`` and
  ``SKILL`` and ``GRIPPER`` rings and publishes ``state``, ``tf``, ``wrench``, ``skill``
  and ``gripper`` from them;
- ``loop-events``: the loop's events, published as they come.

The streamed commands are decoded here, in zenoh's callback threads
(``commands.received_twist``, ``received_stop``), and written to the ``TWIST`` and
``STOP`` rings; a twist that does not decode is rejected here and never reaches the loop.
Commands are recorded as they are taken off zenoh (in one process, as the loop accepts
them).

If the loop process dies, a ``SAFETY_STOP`` event names how it ended, every waiting
request fails, and the daemon exits: it does not restart the loop, which would take
control of the arm anew with no one watching (a supervisor such as systemd may restart the
whole daemon). If this process dies, the loop process sees its pipe end, holds the arm and
ends control (docs/architecture.md).
"""

from __future__ import annotations

import itertools
import logging
import os
import pickle
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from controller.daemon.camera import CAMERA_START_S
from controller.daemon.events import EventPublisher, Kind
from controller.daemon.loop import MAX_TIMED, LoopError
from controller.daemon.loop_process import EventRecord, Hello, LoopSettings, StartCamera
from controller.daemon.loop_requests import Describe
from controller.daemon.modes import Mode
from controller.daemon.ports import ReceivedStop, ReceivedTwist
from controller.daemon.publishers import (
    GripperStatePublisher,
    SkillPublisher,
    StatePublisher,
    WrenchPublisher,
)
from controller.daemon.skills.base import LiveState, SkillSpecError
from controller.ipc import records
from controller.ipc.records import MODES, StateValues, get_text, put_text
from controller.ipc.ring import RecordRing, remove_orphaned_rings
from drivers.arm import ArmState
from drivers.camera import CameraIntrinsics, RgbdCamera, RgbdFrame
from drivers.errors import DeviceTimeoutError, DriverError
from drivers.force_torque import WrenchSample
from drivers.gripper import GripperState

log = logging.getLogger(__name__)
#: Records per ring: 1 s of state, and more commands than a tick drains.
STATE_RING, SKILL_RING, COMMAND_RING = 1024, 64, 64
#: The longest a reply waits for the state of its request's tick to be published.
CATCH_UP_S = 0.5
#: New worlds whose first state's ``seq`` a reply may still ask for (``published_by``).
WORLD_MARKS_KEPT = 16
#: Frames in the camera's ring: a publisher that falls 4 frames behind loses the oldest.
CAMERA_RING = 4
#: How long the loop process may take to open its devices and hold the arm [s] (the sim
#: compiles its kernels on a fresh checkout).
START_TIMEOUT_S = 120.0
#: What a request's reply may take beyond the loop's own timeout [s].
REPLY_MARGIN_S = 2.0
#: How long the loop process gets to hold and end control after it is asked to [s].
STOP_TIMEOUT_S = 5.0


class LoopProcessError(RuntimeError):
    """The loop process did not start, or ended."""


class LoopProcess:
    """Args:
    settings: The loop process' settings (its ``rings`` are filled in here).
    events: Where the loop's events go.
    """

    def __init__(self, settings: LoopSettings, events: EventPublisher) -> None:
        self._events = events
        self.stopping = threading.Event()
        self._stop_flag = False
        self.now_s = 0.0
        self.mode = Mode.HOLD
        self.active_skill = ""
        orphans = remove_orphaned_rings()  # left by daemons killed with their helpers
        if orphans:
            log.warning("removed %d rings of processes gone: %s", len(orphans), ", ".join(orphans))
        self._rings = {
            "state": RecordRing.create(records.STATE, STATE_RING),
            "skill": RecordRing.create(records.SKILL, SKILL_RING),
            "gripper": RecordRing.create(records.GRIPPER, SKILL_RING),
            "twist": RecordRing.create(records.COMMAND, COMMAND_RING),
            "stop": RecordRing.create(records.COMMAND, COMMAND_RING),
        }
        self._command_locks = {"twist": threading.Lock(), "stop": threading.Lock()}
        self._command = {
            "twist": np.zeros((), records.COMMAND),
            "stop": np.zeros((), records.COMMAND),
        }
        self._pending: dict[int, Future[Any]] = {}
        self._ids = itertools.count(1)
        self._send_lock = threading.Lock()
        self._timed: list[tuple[float, Callable[[], None]]] = []
        self._timed_lock = threading.Lock()
        self._world_seen = 0  # the ``world`` count of the newest state record published
        self._loop_world = 0  # the loop's ``world`` count in the newest reply (ahead of it)
        self._world_actions: list[tuple[int, Callable[[], None]]] = []
        self._world_lock = threading.Lock()
        self._published = threading.Condition()
        self._records_published = 0
        #: Events waiting for the states of their tick (``_receive_events``); the publisher
        #: sends each right after the state record its mark names.
        self._events_due: deque[tuple[float, EventRecord]] = deque()  # (arrival [s], event)
        self._events_received = 0  # of the loop's events (its ``PipeEvents.sent``)
        #: For the first state record of each world (by its index in the ring): the ``seq``
        #: of the last state published before it. A few are kept; a reply waits for one.
        self._seq_before_world: dict[int, int] = {}
        #: The threads that publish states and events (``_pump``, ``_receive_events``).
        self._publishing_threads: set[int] = set()
        self.state_pub: StatePublisher | None = None
        self.wrench_pub: WrenchPublisher | None = None
        self.skill_pub: SkillPublisher | None = None
        self.gripper_pub: GripperStatePublisher | None = None
        self.ended = ""
        rings = {k: r.name for k, r in self._rings.items()}
        settings = LoopSettings(**{**settings.__dict__, "rings": rings, "parent_pid": os.getpid()})
        try:
            self._start(settings)
        except BaseException:
            self._release_rings()
            raise

    # -- start-up ------------------------------------------------------------------------------
    def _start(self, settings: LoopSettings) -> None:
        ours, theirs = socket.socketpair()
        events_ours, events_theirs = socket.socketpair()
        self._tick_fd = os.eventfd(0, os.EFD_CLOEXEC)
        fds = (theirs.fileno(), events_theirs.fileno(), self._tick_fd)
        self.process = subprocess.Popen(
            [sys.executable, "-m", "controller.daemon.loop_process", *map(str, fds)],
            pass_fds=fds,
            # Its own process group: a Ctrl-C in the terminal is this process' to handle,
            # and the loop holds through it.
            start_new_session=True,
        )
        theirs.close()
        events_theirs.close()
        self._conn = Connection(ours.detach())
        self._event_conn = Connection(events_ours.detach())
        self._conn.send(pickle.dumps(settings))
        hello = self._await_hello()
        self.hello = hello
        threading.Thread(target=self._receive_replies, name="loop-replies", daemon=True).start()
        threading.Thread(target=self._receive_events, name="loop-events", daemon=True).start()
        threading.Thread(target=self._watch, name="loop-watch", daemon=True).start()

    def _await_hello(self) -> Hello:
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self._event_conn.poll(0.1):
                try:
                    kind, value = self._event_conn.recv()
                except EOFError:
                    break
                if kind == "hello":
                    assert isinstance(value, Hello)
                    return value
                if kind == "failed":
                    self._reap()
                    raise LoopProcessError(f"the loop process did not start: {value}")
                if kind == "event":
                    self._publish_event(value)
            elif self.process.poll() is not None:
                break
        self._reap()
        raise LoopProcessError(
            f"the loop process did not start (exit status {self.process.returncode})"
        )

    def make_ring(self, role: str, dtype: np.dtype, capacity: int) -> RecordRing:
        """Another ring, made (and at the end removed) by this process."""
        ring = RecordRing.create(dtype, capacity)
        self._rings[role] = ring
        return ring

    def attach(
        self,
        state: StatePublisher,
        wrench: WrenchPublisher | None,
        skill: SkillPublisher,
        gripper: GripperStatePublisher | None,
    ) -> None:
        """Publish from the rings from now on."""
        self.state_pub, self.wrench_pub, self.skill_pub = state, wrench, skill
        self.gripper_pub = gripper
        threading.Thread(target=self._pump, name="loop-state", daemon=True).start()

    # -- what the services use of a ControlLoop ------------------------------------------------
    @property
    def running(self) -> bool:
        return not self.ended

    def call(self, request: Any, timeout_s: float = 5.0, urgent: bool = False) -> Any:
        """Run ``request`` on the loop thread and return its result, as
        ``ControlLoop.call`` does. Raises LoopError, TimeoutError or SkillSpecError."""
        if self.ended:
            raise LoopError(f"the control loop is not running ({self.ended})")
        request_id = next(self._ids)
        future: Future[Any] = Future()
        self._pending[request_id] = future
        try:
            with self._send_lock:
                self._conn.send((request_id, pickle.dumps(request), timeout_s, urgent))
            ok, value, mark = future.result(timeout_s + REPLY_MARGIN_S)
        except (BrokenPipeError, OSError):
            raise LoopError("the loop process is gone") from None
        except TimeoutError:
            raise TimeoutError(
                f"the loop process did not answer within {timeout_s + REPLY_MARGIN_S:g} s"
            ) from None
        finally:
            self._pending.pop(request_id, None)
        if ok:
            if mark:
                self._wait_published(mark)
            return value
        origin, reason, field, stage = value
        if origin == "TimeoutError":
            raise TimeoutError(reason)
        if origin == "SkillSpecError" and stage == "prepare":
            raise SkillSpecError(field, reason)
        raise LoopError(reason, field, origin)

    def _wait_published(self, mark: int, timeout_s: float = CATCH_UP_S) -> bool:
        """Wait (a tick, normally) until the state records before ``mark`` are published,
        and say whether they are: a reply then follows the state of the tick its request
        ran in. Not on the threads that publish them (an action run before a new world's
        first state may ask the loop), and not for long: a loop that stopped writes no
        more, and one that ended is not waited for."""
        if threading.get_ident() in self._publishing_threads:
            return False
        with self._published:
            return self._published.wait_for(
                lambda: self._records_published >= mark or bool(self.ended), timeout_s
            )

    def schedule(self, time_s: float, action: Callable[[], None]) -> None:
        """Run ``action()`` before the first state record at or after device time
        ``time_s`` is published."""
        with self._timed_lock:
            if len(self._timed) >= MAX_TIMED:
                raise LoopError(f"{MAX_TIMED} actions already wait for a device time", "at_time_s")
            self._timed.append((time_s, action))
            self._timed.sort(key=lambda item: item[0])

    def published_by(self, mark: int) -> int:
        """The ``seq`` of a state published once the records before ``mark`` (a resync's
        mark: the records written before it) were: every later state shows the new world."""
        with self._published:
            if not self._published.wait_for(
                lambda: self._records_published >= mark, REPLY_MARGIN_S
            ):
                raise LoopError("the states before the resync were not published in time")
            assert self.state_pub is not None
            return self._seq_before_world.get(mark, self.state_pub.last_seq)

    def catch_up(self, timeout_s: float) -> bool:
        """Wait (up to ``timeout_s``) until the states the loop wrote so far are published,
        and say whether they are: a recording stopped now then holds every state up to now,
        however far behind the loop the publisher ran (a recording of every topic on a
        loaded host)."""
        return self._wait_published(self._rings["state"].written, timeout_s)

    def before_next_world(self, action: Callable[[], None]) -> Callable[[], bool]:
        """Run ``action()`` before the first state record of a world newer than the loop's
        now (after the loop's next ``resync``). Returns ``cancel``: True if it withdrew the
        action before it ran.

        The loop's world is the newest of the one published and those the replies named: a
        scene load's reply can come before its world's first record is published, and an
        action keyed to the world published then would run on that record instead."""
        with self._world_lock:
            entry = (max(self._world_seen, self._loop_world), action)
            self._world_actions.append(entry)

        def cancel() -> bool:
            with self._world_lock:
                if entry not in self._world_actions:
                    return False
                self._world_actions.remove(entry)
                return True

        return cancel

    def _new_world(self, world: int) -> None:
        """A state record or an event of world ``world`` came (on the pump's thread or the
        events'): run what waited for a world after the one seen, before either thread
        publishes anything of the new one (the other waits on the lock meanwhile)."""
        with self._world_lock:
            if world <= self._world_seen:
                return
            due = [entry for entry in self._world_actions if entry[0] < world]
            self._world_actions = [entry for entry in self._world_actions if entry[0] >= world]
            for _, action in due:
                action()
            self._world_seen = world

    def _due(self, time_s: float) -> list[Callable[[], None]]:
        """The scheduled actions due at device time ``time_s``, taken off the schedule."""
        with self._timed_lock:
            count = sum(1 for due_s, _ in self._timed if due_s <= time_s)
            due, self._timed[:count] = self._timed[:count], []
        return [action for _, action in due]

    def describe(self) -> dict[str, Any]:
        described: dict[str, Any] = self.call(Describe())
        return described

    def request_stop(self) -> None:
        self._stop_flag = True
        self.stopping.set()

    def stop_from_signal(self) -> None:
        """``request_stop`` for a signal handler: a plain flag, no lock (``run`` sees it)."""
        self._stop_flag = True

    def run(self) -> None:
        """Wait until asked to stop or until the loop process ends; then have it hold and
        end control, and wait for it."""
        while not (self._stop_flag or self.stopping.is_set()):
            time.sleep(0.05)
        self.close()

    def close(self) -> None:
        self.stopping.set()
        if self.process.poll() is None:
            try:
                with self._send_lock:
                    self._conn.send(None)
            except OSError:
                pass
            try:
                self.process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                log.warning("the loop process did not end in %g s; killing it", STOP_TIMEOUT_S)
                self.process.kill()
                self.process.wait()
        self._release_rings()

    def _release_rings(self) -> None:
        for ring in self._rings.values():
            try:
                ring.unlink()
                ring.close()
            except (BufferError, FileNotFoundError):
                pass

    def _reap(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait()

    # -- the streamed commands -----------------------------------------------------------------
    def send_twist(self, received: ReceivedTwist) -> None:
        """A decoded twist to the loop (zenoh's callback thread)."""
        target = received.target
        assert target is not None
        with self._command_locks["twist"]:
            r = self._command["twist"]
            r["client"] = put_text(target.client, 96)
            r["sender"] = put_text(received.sender, 96)
            r["seq"] = target.seq
            r["stamp_ns"] = target.stamp_ns
            r["deadline_s"] = target.deadline_s
            r["twist"] = target.twist
            self._rings["twist"].write(r)

    def send_stop(self, received: ReceivedStop) -> None:
        with self._command_locks["stop"]:
            r = self._command["stop"]
            refusal = received.refusal
            r["refused"] = refusal is not None
            r["field"] = put_text("" if refusal is None else refusal.field, 64)
            text = received.reason if refusal is None else refusal.reason
            r["text"] = put_text(text, records.COMMAND["text"].itemsize)
            self._rings["stop"].write(r)

    # -- threads -------------------------------------------------------------------------------
    def _receive_replies(self) -> None:
        while True:
            try:
                request_id, ok, value, mark, world = self._conn.recv()
            except (EOFError, OSError):
                return
            # This thread alone writes it; never under ``_world_lock``, which a world's
            # actions hold while they may wait for a reply.
            self._loop_world = max(self._loop_world, world)
            future = self._pending.get(request_id)
            if future is not None and not future.done():
                future.set_result((ok, value, mark))

    def _receive_events(self) -> None:
        """Hand each event to the publisher, which sends it after the states of its tick
        (``PipeEvents``' mark), so that a client that saw a watchdog's event and asks for a
        state sees the hold, and a recording stopped at a device time holds the events
        before it, as in one process. Events the publisher has not taken within CATCH_UP_S
        (a loop that stopped writing) go out from here; this thread never waits on one,
        so a publisher far behind delays the events no more than the states."""
        self._publishing_threads.add(threading.get_ident())
        while True:
            try:
                if self._event_conn.poll(CATCH_UP_S / 5):
                    kind, value = self._event_conn.recv()
                    if kind == "event":
                        with self._published:
                            self._events_due.append((time.monotonic(), value))
                            self._events_received += 1
                            self._published.notify_all()
            except (EOFError, OSError):
                return
            self._publish_late_events()

    def _wait_for_events(self, sent: int) -> None:
        """Before an action at a state record (a recording's start at a new world, its stop
        at a device time): wait, CATCH_UP_S at most, for the ``sent`` events the loop had
        sent when it wrote the record, so that the caller publishes those due before the
        action. The events come on a pipe of their own and the states on the ring, and a
        loaded host can hold the pipe back past the record: which events a recording holds
        would then depend on the host's load."""
        with self._published:
            self._published.wait_for(lambda: self._events_received >= sent, CATCH_UP_S)

    def _publish_late_events(self) -> None:
        """The events that waited for the publisher longer than CATCH_UP_S, oldest first."""
        limit = time.monotonic() - CATCH_UP_S
        self._publish_queued(lambda arrival, _: arrival < limit or bool(self.ended))

    def _publish_due_events(self, published: int) -> None:
        """The events whose tick's state records are among the first ``published``."""
        self._publish_queued(lambda _, event: event.mark <= published)

    def _publish_queued(self, due: Callable[[float, EventRecord], bool]) -> None:
        """Take the queued events from the oldest while ``due(arrival, event)``, and publish
        them (outside the lock: a new world's actions may ask the loop)."""
        taken = []
        with self._published:
            while self._events_due and due(*self._events_due[0]):
                taken.append(self._events_due.popleft()[1])
        for value in taken:
            self._publish_event(value)

    def _publish_event(self, value: EventRecord) -> None:
        if value.world > self._world_seen:  # it left after a resync its state records show
            self._new_world(value.world)
        self._events.publish(
            value.kind, value.source, value.message, value.details, time_s=value.time_s
        )

    def _watch(self) -> None:
        """Wait for the loop process to end; if nobody asked it to, say so and stop."""
        status = self.process.wait()
        how = f"killed by {signal.Signals(-status).name}" if status < 0 else f"exit {status}"
        self.ended = f"the loop process ended ({how})"
        with self._published:
            self._published.notify_all()  # nothing waits for its states any more
        for future in list(self._pending.values()):
            if not future.done():
                future.set_result((False, ("LoopError", self.ended, "", "loop"), 0))
        if not self.stopping.is_set():
            self._events.publish(
                Kind.SAFETY_STOP,
                "daemon",
                f"{self.ended}: the arm's controller is gone, and the daemon exits",
                {"condition": "process_died", "process": "loop", "status": status},
                time_s=self.now_s,
            )
            log.error("%s; shutting down", self.ended)
            self.stopping.set()

    def _pump(self) -> None:
        """Publish every state record, and the skill and gripper records, as they come.

        The skill and gripper records go out between batches of states, not once the
        states are drained: a pump that runs behind the loop (a recording of every topic on
        a loaded host) drains them only when it has caught up, which can take seconds."""
        self._publishing_threads.add(threading.get_ident())
        state_reader = self._rings["state"].reader()
        skill_reader = self._rings["skill"].reader()
        gripper_reader = self._rings["gripper"].reader()
        states = np.zeros(64, records.STATE)
        skills = np.zeros(8, records.SKILL)
        grippers = np.zeros(8, records.GRIPPER)
        last_ft, record_world = -1, -1
        while not self.stopping.is_set():
            try:
                os.read(self._tick_fd, 8)  # the loop's tick (or several): records to read
            except OSError:
                return
            while True:
                while (count := skill_reader.read(skills).count) > 0:
                    self._publish_skills(skills[:count])
                while (count := gripper_reader.read(grippers).count) > 0:
                    self._publish_grippers(grippers[:count])
                if (count := state_reader.read(states).count) == 0:
                    break
                first = state_reader.cursor - count
                for k in range(count):
                    if int(states[k]["world"]) != record_world:
                        record_world = int(states[k]["world"])
                        self._note_world_start(first + k)
                    last_ft = self._publish_state(states[k], last_ft, first + k)
                    if self._events_due:
                        self._publish_due_events(first + k + 1)
                state_reader.acknowledge()
                with self._published:
                    self._records_published = state_reader.cursor
                    self._published.notify_all()

    def _note_world_start(self, index: int) -> None:
        """Record index ``index`` is a new world's first: keep the ``seq`` before it for
        ``published_by`` (the reply's mark is that index, and more states may be out by the
        time the reply asks); the publisher takes its slots on the new world's clock."""
        assert self.state_pub is not None
        with self._published:
            self._seq_before_world[index] = self.state_pub.new_world()
            while len(self._seq_before_world) > WORLD_MARKS_KEPT:
                del self._seq_before_world[min(self._seq_before_world)]

    def _publish_state(self, r: np.void, last_ft: int, index: int) -> int:
        """Publish state record ``index`` (and its wrench); the last F/T sequence sent."""
        v = StateValues._make(r.item())
        self.now_s = v.time_s
        self.mode = Mode(MODES[v.mode])
        self.active_skill = get_text(v.active_skill)
        if self._timed:  # rare: only a stop of a recording at a device time waits here
            due = self._due(v.time_s)
            if due:  # the events of the records before this one
                self._wait_for_events(v.events)
                self._publish_due_events(index)
            for action in due:
                action()
        if v.world > self._world_seen:  # the old world's events, then the new one's actions
            self._wait_for_events(v.events)
            self._publish_queued(lambda _, event: event[5] < v.world)
            self._new_world(v.world)
        if self.wrench_pub is not None and v.ft_valid and v.ft_sequence != last_ft:
            last_ft = v.ft_sequence
            self.wrench_pub.maybe_publish(
                WrenchSample(v.ft_time_s, last_ft, v.ft_force_n, v.ft_torque_nm)
            )
        assert self.state_pub is not None
        state = ArmState(v.time_s, v.q, v.dq, v.tau_j, np.zeros(7), v.tau_ext, v.ee_pose)
        errors = get_text(v.errors)
        self.state_pub.maybe_publish(
            state,
            v.ee_twist,
            v.wrench_base,
            v.gripper_width_m,
            self.mode.value,
            self.active_skill,
            tuple(errors.split("\n")) if errors else (),
        )
        return last_ft

    def _publish_grippers(self, grippers: np.ndarray) -> None:
        if self.gripper_pub is None:
            return
        for r in grippers:
            self.gripper_pub.publish(
                GripperState(
                    float(r["time_s"]),
                    float(r["width_m"]),
                    float(r["max_width_m"]),
                    bool(r["is_grasped"]),
                    bool(r["is_moving"]),
                )
            )

    def _publish_skills(self, skills: np.ndarray) -> None:
        assert self.skill_pub is not None
        for r in skills:
            n = int(r["particle_values"])
            live = LiveState(
                int(r["ece"]),
                np.array(r["motion"]),
                np.array(r["force"]),
                np.array(r["direction"]),
                np.array(r["particles"][:n], dtype=np.float64).reshape(-1, 3),
                int(r["trials"]),
            )
            self.skill_pub.publish(float(r["time_s"]), get_text(r["id"]), get_text(r["type"]), live)


class RingCamera(RgbdCamera):
    """The loop process' camera as this process sees it: frames from the ring the camera's
    own process fills (``loop_process.StartCamera``). ``connect`` asks the loop process to
    start it; the pose on the flange is known with the first frame.

    Args:
        loop: The loop process.
        intrinsics, rate_hz: The camera's, from ``Hello``.
    """

    backend = "frame-ring"
    #: How often ``read`` looks for a new frame [s]: a few ms on a 15–30 Hz stream.
    POLL_S = 0.002

    def __init__(self, loop: LoopProcess, intrinsics: CameraIntrinsics, rate_hz: float) -> None:
        super().__init__()
        self._loop = loop
        self._intrinsics = intrinsics
        self._rate_hz = rate_hz
        self._dtype = records.frame_dtype(intrinsics.height, intrinsics.width)
        self._ring = loop.make_ring("camera", self._dtype, CAMERA_RING)
        self._reader = self._ring.reader()
        self._buffer = np.zeros(1, self._dtype)
        self._pose: np.ndarray | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    @property
    def rate_hz(self) -> float:
        return self._rate_hz

    @property
    def flange_to_camera(self) -> np.ndarray:
        if self._pose is None:
            raise DriverError("the camera's pose is known with its first frame")
        return self._pose

    def _connect(self) -> None:
        try:
            failure = self._loop.call(StartCamera(self._ring.name), CAMERA_START_S)
        except (LoopError, TimeoutError) as exc:
            raise DriverError(f"the loop process' camera: {exc}") from None
        if failure:
            raise DriverError(failure)

    def _close(self) -> None:
        return None

    def _read(self, timeout_s: float) -> RgbdFrame:
        deadline = time.monotonic() + timeout_s
        while self._reader.read(self._buffer).count == 0:
            if self._loop.ended:
                raise DriverError(self._loop.ended)
            if time.monotonic() > deadline:
                raise DeviceTimeoutError(f"no frame within {timeout_s:g} s")
            time.sleep(self.POLL_S)
        r = self._buffer[0]
        if self._pose is None:
            self._pose = np.array(r["flange_to_camera"])
        return RgbdFrame(
            float(r["time_s"]),
            int(r["sequence"]),
            np.array(r["color"]),
            np.array(r["depth"]),
            self._intrinsics,
        )
