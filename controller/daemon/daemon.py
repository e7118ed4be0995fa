"""The daemon: opens the devices and zenoh, wires the loop, services and publishers, runs the
loop on the main thread, and shuts down cleanly.

Threads (everything but the loop spends its time blocked, outside the interpreter lock):

- main: the control loop (``loop.ControlLoop``); signal handlers only set a flag;
- ``srv-dispatch`` + ``srv`` pool: queries (``services``);
- ``gripper-worker``, ``gripper-state``: hand commands and state (``gripper``);
- ``camera``: frames (``camera``); the sim renders in a process of its own;
- ``recorder-*``: one per active recording (``recorder``);
- zenoh's own threads, which never run Python code of ours except the (rare) liveliness
  callback for clients coming and going.

While the loop runs, the collector is frozen and disabled (a collection would pause every
thread for milliseconds), and the interpreter's switch interval is short, so that a thread
that wakes up gives the interpreter lock back to the loop quickly.
"""

from __future__ import annotations

import gc
import logging
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from types import FrameType
from typing import Any

import numpy as np
import zenoh
from numpy.typing import NDArray

from controller.daemon.camera import CAMERA_START_S, CameraPublisher
from controller.daemon.camera import FRAME_ID as CAMERA_FRAME_ID
from controller.daemon.commands import StreamedCommands, received_stop, received_twist
from controller.daemon.config import DaemonConfig
from controller.daemon.devices import Devices, open_devices
from controller.daemon.events import EventPublisher, Kind
from controller.daemon.gripper import GripperService
from controller.daemon.lease import CommandLease
from controller.daemon.loop import ControlLoop
from controller.daemon.loop_process import (
    DescribeBackend,
    LoopHost,
    LoopSettings,
    OffLoop,
    request_fifo,
)
from controller.daemon.modes import REQUESTABLE_MODES
from controller.daemon.plugins import load_plugin
from controller.daemon.publishers import (
    FT_SENSOR,
    FramePublisher,
    GripperStatePublisher,
    SkillPublisher,
    StatePublisher,
    Topic,
    WrenchPublisher,
)
from controller.daemon.recorder import Recordings
from controller.daemon.recording_files import RecordingFolder
from controller.daemon.safety import SafetyMonitor
from controller.daemon.services import Services
from controller.daemon.skills.registry import skill_types
from controller.daemon.split import LoopProcess, RingCamera
from controller.daemon.timing import CommandArrivals
from controller.protocol import tether_pb2 as pb
from controller.protocol.topics import TOPIC_TYPES
from controller.protocol.wire import PROTOCOL as VERSION
from controller.transport import TransportConfig
from drivers.camera import RgbdCamera
from drivers.gripper import GripperLimits

log = logging.getLogger(__name__)
#: How often the janitor collects young reference cycles [s] (the automatic collector is
#: off while the loop runs; a collection of the young generations takes well under 1 ms).
COLLECT_PERIOD_S = 30.0
#: Ring capacity of the command subscribers: the loop drains them every tick.
COMMAND_RING = 8
#: The I/O process' switch interval [s] with the loop in a process of its own: no loop here
#: needs the interpreter lock kept, and a command's callback that wakes waits for the lock
#: from the state publisher up to this long, on its way to the loop. Five A/B pairs of
#: ``tether bench latency`` against the loop's 200 µs: command p99 1.41–1.62 ms at 50 µs,
#: 1.53–1.72 ms at 200 µs, lower in 4 of 5 pairs (docs/architecture.md,
#: "The loop in a process of its own").
IO_SWITCH_INTERVAL_S = 50e-6


def check_exposure(transport: TransportConfig, real_devices: bool) -> None:
    """Refuse to expose a robot without mutual TLS: a daemon of real devices listens beyond
    loopback only over TLS, and over TLS only on ``tls/`` endpoints (a ``tcp/`` link carries
    no certificate, so access control would refuse all of it). Raises ValueError."""
    endpoints = transport.endpoints("daemon")
    if transport.tls is not None:
        plain = [e for e in endpoints if not e.startswith("tls/")]
        if plain:
            raise ValueError(f"--listen: with --tls, listen on tls/ endpoints only, not {plain}")
    elif real_devices:
        exposed = [e for e in endpoints if not _loopback(e)]
        if exposed:
            raise ValueError(
                f"--listen: a real robot's daemon listens beyond loopback ({', '.join(exposed)}) "
                "only with mutual TLS: --tls NAME (docs/security.md)"
            )


def _loopback(endpoint: str) -> bool:
    host = endpoint.partition("/")[2].rpartition(":")[0].strip("[]")
    return host in {"localhost", "::1"} or host.startswith("127.")


class Daemon:
    """Args: config: what to open and how. Start-up and shutdown lines go to the
    ``controller.daemon`` logger."""

    def __init__(self, config: DaemonConfig) -> None:
        self.config = config
        self._closers: list[Callable[[], object]] = []
        self.gripper: GripperService | None = None
        self.camera: CameraPublisher | None = None
        self.clients: set[str] = set()
        self._topics: dict[str, Topic] = {}
        self.loop: ControlLoop | LoopProcess
        self._token: zenoh.LivelinessToken | None = None
        #: The SIGINT/SIGTERM handlers ours replaced (``_catch_signals``), and whether the
        #: daemon has served (declared its liveliness token) yet.
        self._previous_handlers: dict[int, Any] = {}
        self._serving = False
        #: What the loop process said it opened (``description``; None in one process).
        self.described: dict[str, Any] | None = None
        self._host: LoopHost | None = None
        #: (objects freed, seconds taken) of the janitor's recent collections.
        self.collections: deque[tuple[int, float]] = deque(maxlen=16)
        #: Twists' stamp-to-arrival latencies (split only: one process polls zenoh).
        self.command_arrivals: CommandArrivals | None = None
        self.started_at = time.time()

    # -- start-up -----------------------------------------------------------------------------
    def start(self) -> float:
        """Open everything and take control of the arm. Returns the start-up time [s]."""
        began = time.perf_counter()
        self._catch_signals()
        cfg = self.config
        if cfg.processes == "split":
            return self._start_split(began)
        try:
            # The arm's plug-in, known before anything opens: a robot that must not be
            # exposed without TLS is refused before the daemon takes it.
            self.plugin = load_plugin(cfg.devices.arm_backend())
            check_exposure(cfg.transport, self.plugin.real_devices)
            self.devices: Devices = open_devices(cfg.devices, cfg.robot, self.plugin)
            self._closers.append(self.devices.close)
            self.plugin.attach(self.devices)
            self.session = cfg.transport.open("daemon")
            self._closers.append(self.session.close)
            self._refuse_a_second_daemon()
            self._wire()
        except BaseException:
            self.close()
            raise
        return time.perf_counter() - began

    def _start_split(self, began: float) -> float:
        """The loop in a process of its own (``controller.daemon.split``); this process is
        the daemon's face: zenoh, the publishers, the services and the recordings."""
        cfg = self.config
        try:
            # The arm's plug-in, as the loop process loads it: it says whether these are real
            # devices (which must not be exposed without TLS) and what services they add.
            self.plugin = load_plugin(cfg.devices.arm_backend())
            check_exposure(cfg.transport, self.plugin.real_devices)
            self.session = cfg.transport.open("daemon")
            self._closers.append(self.session.close)
            self._refuse_a_second_daemon()
            self._wire_split()
        except BaseException:
            self.close()
            raise
        return time.perf_counter() - began

    def _wire_split(self) -> None:
        cfg, keys, session = self.config, self.config.keys, self.session
        self.recordings = Recordings()
        self.recording_folder = RecordingFolder(cfg.record_dir)
        self._closers.append(self.recordings.close_all)
        self.events = EventPublisher(self._topic("events").put, self.device_now_s)
        identity_in_key = cfg.transport.tls is not None
        settings = LoopSettings(
            devices=cfg.devices,
            robot=cfg.robot,
            safety=cfg.safety,
            default_deadline_s=cfg.default_deadline_s,
            lease_lapse_s=cfg.lease_lapse_s,
            realtime_priority=cfg.realtime_priority,
            switch_interval_s=cfg.switch_interval_s,
            gripper_rate_hz=cfg.gripper_rate_hz,
            identity_in_key=identity_in_key,
            command_keys=(keys.cmd_twist, keys.cmd_stop),
        )
        loop = LoopProcess(settings, self.events)
        self.loop = loop
        self._closers.append(loop.close)
        hello = loop.hello
        self.described = {
            "backends": hello.backends,
            "force_limit": hello.flange_to_sensor is not None,
        }
        sensor = hello.flange_to_sensor
        fixed: dict[str, Callable[[], NDArray[np.float64]]] = {}
        if sensor is not None:
            fixed[FT_SENSOR] = lambda: sensor
        camera = None
        if hello.camera is not None:
            camera = RingCamera(loop, hello.camera, hello.camera_rate_hz)
            fixed[CAMERA_FRAME_ID] = lambda: camera.flange_to_camera
        self.frames = FramePublisher(
            self._topic("tf"), hello.flange_to_ee, fixed, self._topic("robot_description")
        )
        loop.attach(
            StatePublisher(self._topic("state", express=True), cfg.state_decimation, self.frames),
            WrenchPublisher(self._topic("wrench", express=True), cfg.wrench_decimation)
            if sensor is not None
            else None,
            SkillPublisher(self._topic("skill")),
            GripperStatePublisher(self._topic("gripper"), self.device_now_s)
            if hello.gripper_limits is not None
            else None,
        )
        safety = cfg.safety
        limits = (
            safety.max_linear_speed_m_per_s,
            safety.max_angular_speed_rad_per_s,
            cfg.default_deadline_s,
        )

        arrivals = self.command_arrivals = CommandArrivals()

        def on_twist(sample: zenoh.Sample) -> None:
            received = received_twist(sample, *limits)
            if received.refusal is not None:
                self.events.reject("cmd/twist", received.refusal.field, received.refusal.reason)
                return
            assert received.target is not None
            arrivals.arrived(received.target.stamp_ns)
            loop.send_twist(received)
            if self.recordings.active:
                self.recordings.offer(keys.cmd_twist, received.payload, self._device_ns())

        def on_stop(sample: zenoh.Sample) -> None:
            received = received_stop(sample)
            loop.send_stop(received)
            if received.refusal is None and self.recordings.active:
                self.recordings.offer(keys.cmd_stop, received.payload, self._device_ns())

        self._subscribers = [
            session.declare_subscriber(
                keys.cmd_twist + ("/*" if identity_in_key else ""), on_twist
            ),
            session.declare_subscriber(keys.cmd_stop, on_stop),
        ]
        self.services = Services(self, session)
        self._closers.append(self.services.close)
        if camera is not None:
            self._start_camera(camera)
        self._clients = session.liveliness().declare_subscriber(
            f"{keys.prefix}/@alive/client/**", self._on_client, history=True
        )
        self._token = session.liveliness().declare_token(keys.alive_daemon)
        self._serving = True

    def _device_ns(self) -> int:
        return round(self.device_now_s() * 1e9)

    def _refuse_a_second_daemon(self) -> None:
        """Two daemons for one robot would fight over its keys. (Best effort: a peer whose
        connection is still being set up is not seen yet.)"""
        key = self.config.keys.alive_daemon
        replies = self.session.liveliness().get(key, timeout=0.3)
        if any(reply.ok is not None for reply in replies):
            raise ValueError(
                f"another tether controller already serves robot {self.config.robot!r} "
                f"({key}); stop it or pick another --robot"
            )

    def _topic(self, relative: str, express: bool = False) -> Topic:
        keys = self.config.keys
        topic = Topic(
            self.session,
            f"{keys.prefix}/{relative}",
            TOPIC_TYPES[relative],
            self.recordings,
            express,
        )
        self._topics[relative] = topic
        return topic

    def _frames(self) -> FramePublisher:
        """``tf``: the flange from the state, and the fixed frames the devices report."""
        force_torque, camera = self.devices.force_torque, self.devices.camera
        fixed: dict[str, Callable[[], NDArray[np.float64]]] = {}
        if force_torque is not None:
            fixed[FT_SENSOR] = lambda: force_torque.flange_to_sensor
        if camera is not None:
            fixed[CAMERA_FRAME_ID] = lambda: camera.flange_to_camera
        return FramePublisher(
            self._topic("tf"),
            self.devices.arm.flange_to_ee,
            fixed,
            self._topic("robot_description"),
        )

    def _wire(self) -> None:
        cfg, keys, devices, session = self.config, self.config.keys, self.devices, self.session
        self.recordings = Recordings()
        self.recording_folder = RecordingFolder(cfg.record_dir)
        self._closers.append(self.recordings.close_all)
        events_topic = self._topic("events")
        self.events = EventPublisher(events_topic.put, self.device_now_s)
        self.frames = self._frames()
        state = StatePublisher(
            self._topic("state", express=True), cfg.state_decimation, self.frames
        )
        wrench = (
            WrenchPublisher(self._topic("wrench", express=True), cfg.wrench_decimation)
            if devices.force_torque is not None
            else None
        )
        if devices.gripper is not None:
            self.gripper = GripperService(
                devices.gripper,
                GripperStatePublisher(self._topic("gripper"), self.device_now_s).publish,
                cfg.gripper_rate_hz,
            )
            self._closers.append(self.gripper.close)
        gripper = self.gripper
        # With mutual TLS each client streams on cmd/twist/<its certificate's name>
        # (docs/security.md, "Who is who").
        identity_in_key = cfg.transport.tls is not None
        twist_sub = session.declare_subscriber(
            keys.cmd_twist + ("/*" if identity_in_key else ""),
            zenoh.handlers.RingChannel(COMMAND_RING),
        )
        stop_sub = session.declare_subscriber(
            keys.cmd_stop, zenoh.handlers.RingChannel(COMMAND_RING)
        )
        commands = StreamedCommands(
            twist_sub,
            stop_sub,
            cfg.safety.max_linear_speed_m_per_s,
            cfg.safety.max_angular_speed_rad_per_s,
            cfg.default_deadline_s,
        )
        loop = ControlLoop(
            devices.arm,
            devices.force_torque,
            (lambda: gripper.width_m) if gripper is not None else (lambda: float("nan")),
            SafetyMonitor(cfg.safety),
            self.events,
            state,
            wrench,
            self.recordings,
            commands,
            (keys.cmd_twist, keys.cmd_stop),
            paced=devices.arm.real_time,
            default_deadline_s=cfg.default_deadline_s,
            self_paced=devices.arm.paced_by_caller,
            lease=CommandLease(cfg.lease_lapse_s),
            identity_in_key=identity_in_key,
            skill_pub=SkillPublisher(self._topic("skill")),
        )
        self.loop = loop
        loop.start()
        self.services = Services(self, session)
        self._closers.append(self.services.close)
        if devices.camera is not None:
            self._start_camera(devices.camera)
        self._clients = session.liveliness().declare_subscriber(
            f"{keys.prefix}/@alive/client/**", self._on_client, history=True
        )
        self._token = session.liveliness().declare_token(keys.alive_daemon)
        self._serving = True

    def _start_camera(self, camera: RgbdCamera) -> None:
        """The camera's topics, from a thread of their own, which connects the camera: the
        daemon serves once it did (or failed to), the loop holding the arm meanwhile."""
        self.camera = CameraPublisher(
            camera,
            self._topic("camera/wrist/color"),
            self._topic("camera/wrist/depth"),
            self._topic("camera/wrist/info"),
            lambda message: self.events.publish(Kind.INFO, "camera", message),
            self.device_now_s,
        )
        self._closers.append(self.camera.close)
        if not self.camera.settled.wait(CAMERA_START_S):
            log.warning("the camera did not connect in %g s; serving without it", CAMERA_START_S)

    def device_now_s(self) -> float:
        """The loop's device clock [s] (0 before the loop exists): every topic's log time."""
        loop = getattr(self, "loop", None)
        return 0.0 if loop is None else float(loop.now_s)

    def _on_client(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        if sample.kind == zenoh.SampleKind.PUT:
            self.clients.add(name)
            self.events.publish(Kind.INFO, "clients", f"client {name} connected", {"client": name})
        else:
            self.clients.discard(name)
            self.events.publish(Kind.INFO, "clients", f"client {name} left", {"client": name})

    # -- running ------------------------------------------------------------------------------
    def run(self) -> None:
        """Run the loop on this (the main) thread until SIGINT/SIGTERM or ``stop``. A signal
        that came while the daemon started ends it at once, the robot held."""
        self._catch_signals()
        if isinstance(self.loop, LoopProcess):
            self._run_split()
            return
        interval = sys.getswitchinterval()
        gc.collect()
        gc.freeze()
        gc.disable()
        sys.setswitchinterval(self.config.switch_interval_s)
        realtime = request_fifo(self.config.realtime_priority or 0)
        janitor = threading.Thread(target=self._collect_cycles, name="janitor", daemon=True)
        janitor.start()
        self.events.publish(
            Kind.INFO,
            "daemon",
            "ready",
            {"realtime_priority": realtime, "robot": self.config.robot},
        )
        try:
            self.loop.run()
        finally:
            self._lower_priority(realtime)
            sys.setswitchinterval(interval)
            gc.enable()
            gc.unfreeze()

    def _run_split(self) -> None:
        """Wait for a signal, ``stop`` or the loop process' end; the loop process holds and
        ends control on its own."""
        loop = self.loop
        assert isinstance(loop, LoopProcess)
        hello = loop.hello
        self.events.publish(
            Kind.INFO,
            "daemon",
            "ready",
            {
                "realtime_priority": hello.realtime_priority,
                "robot": self.config.robot,
                "processes": "split",
                "loop_pid": hello.pid,
            },
        )
        # A thread that wakes (a command's callback) should get the interpreter lock from
        # the publisher thread quickly: it is on its way to the loop.
        interval = sys.getswitchinterval()
        sys.setswitchinterval(min(IO_SWITCH_INTERVAL_S, self.config.switch_interval_s))
        try:
            loop.run()
        finally:
            sys.setswitchinterval(interval)
        if loop.ended and "exit 0" not in loop.ended:
            raise SystemExit(f"tether controller: {loop.ended}")

    def _collect_cycles(self) -> None:
        """Free reference cycles now and then, so that none accumulate with the collector
        off (a rejected request's traceback, say). Counted in ``srv/stats``."""
        while not self.loop.stopping.wait(COLLECT_PERIOD_S):
            began = time.perf_counter()
            found = gc.collect(1)
            self.collections.append((found, time.perf_counter() - began))

    def _catch_signals(self) -> None:
        """Take SIGINT and SIGTERM from the start, on the main thread. Before the daemon serves,
        a signal raises KeyboardInterrupt out of the start-up (SIGTERM too), so that a start
        that hangs (a robot that does not answer) can be given up; the caller closes what it
        opened. Once it serves, a client may see it ready (its liveliness token) and signal it
        before ``run``: the loop, there by then, keeps the stop flag, and its ``run`` holds and
        ends at once."""
        if self._previous_handlers or threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._previous_handlers[sig] = signal.signal(sig, self._on_signal)

    def _release_signals(self) -> None:
        while self._previous_handlers:
            sig, handler = self._previous_handlers.popitem()
            signal.signal(sig, handler)

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        name = signal.Signals(signum).name
        if not self._serving:
            raise KeyboardInterrupt(f"{name} during the start-up")
        log.info("%s: holding the robot and shutting down", name)
        self.loop.stop_from_signal()  # made before the daemon served; ``run`` sees the flag

    def stop(self) -> None:
        self.loop.request_stop()

    def _lower_priority(self, priority: int) -> None:
        if priority:
            try:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            except OSError:
                pass

    def close(self) -> None:
        """Release everything in reverse order (recordings are finished, devices closed);
        SIGINT and SIGTERM are given back last, so that a second one cannot cut this short."""
        token = getattr(self, "_token", None)
        if token is not None:
            token.undeclare()
            self._token = None
        while self._closers:
            closer = self._closers.pop()
            try:
                closer()
            except Exception as exc:  # keep closing the rest
                log.warning("while closing: %r", exc)
        self._release_signals()

    # -- descriptions -------------------------------------------------------------------------
    def publication_counts(self) -> dict[str, int]:
        return {name: topic.count for name, topic in self._topics.items()}

    def info(self) -> pb.InfoReply:
        cfg, keys = self.config, self.config.keys
        loop = self.loop.describe()
        described = self.description()
        transport = cfg.transport.describe("daemon")
        safety = cfg.safety.as_dict()
        workspace = safety.pop("workspace")
        assert isinstance(workspace, dict)
        return pb.InfoReply(
            protocol=VERSION,
            robot=cfg.robot,
            pid=os.getpid(),
            uptime_s=round(time.time() - self.started_at, 3),
            backends=described["backends"],
            mode=loop["mode"],
            modes=[m.value for m in REQUESTABLE_MODES],
            active_skill=loop["active_skill"],
            skills=sorted(skill_types()),
            services=self.services.names,
            topics={name: cls.DESCRIPTOR.full_name for name, cls in TOPIC_TYPES.items()},
            key_prefix=keys.prefix,
            state_rate_hz=1000.0 / cfg.state_decimation,
            default_deadline_ms=cfg.default_deadline_s * 1e3,
            safety=pb.SafetyLimits(
                workspace_lower_m=workspace["lower_m"],
                workspace_upper_m=workspace["upper_m"],
                **safety,  # type: ignore[arg-type]
            ),
            force_limit_active=described["force_limit"],
            camera_started=self.camera is not None and self.camera.started.is_set(),
            recordings=[pb.RecordingStatus(**r) for r in self.recordings.status()],  # type: ignore[arg-type]
            record_dir=str(self.recording_folder.root),
            clients=sorted(self.clients),
            transport=pb.TransportInfo(
                config_file=transport["config_file"] or "",  # type: ignore[arg-type]
                listen=transport["listen"],  # type: ignore[arg-type]
                connect=transport["connect"],  # type: ignore[arg-type]
                multicast_scouting=bool(transport["multicast_scouting"]),
            ),
            threads=sorted(t.name for t in threading.enumerate()),
            backend_info=described["backend_info"],
            backend_options={k: str(v) for k, v in cfg.devices.options.items()},
            control_holder=loop["control_holder"],
            lease_lapse_ms=loop["lease_lapse_s"] * 1e3,
        )

    def gripper_limits(self) -> GripperLimits | None:
        """The gripper's limits (None: this robot has none)."""
        if isinstance(self.loop, LoopProcess):
            return self.loop.hello.gripper_limits
        return None if self.gripper is None else self.gripper.gripper.limits

    def off_loop(self, request: OffLoop, timeout_s: float = 5.0) -> Any:
        """Run a request that waits on the devices where they are: in the loop process
        (split), or here, on the calling (service) thread, beside the loop of this process."""
        loop = self.loop
        if isinstance(loop, LoopProcess):
            return loop.call(request, timeout_s)
        if self._host is None:
            self._host = LoopHost(loop, self.devices, self.plugin, self.gripper, self.events)
        return request.run(self._host)

    def description(self) -> dict[str, Any]:
        """The devices' backends, the plug-in's info and recording metadata (asked of the
        plug-in where the devices are: a scene load changes them), and whether the force
        limit sees an F/T sensor."""
        info, metadata = self.off_loop(DescribeBackend())
        if self.described is not None:  # told by the loop process at its start
            return self.described | {"backend_info": info, "recording_metadata": metadata}
        return {
            "backends": self.devices.backends,
            "backend_info": info,
            "recording_metadata": metadata,
            "force_limit": self.devices.force_torque is not None,
        }

    def recording_metadata(self, client: str) -> dict[str, str]:
        described = self.description()
        return {
            "robot": self.config.robot,
            "protocol": VERSION,
            "backends": ",".join(f"{k}={v}" for k, v in described["backends"].items()),
            **described["recording_metadata"],
            "started_unix_s": f"{time.time():.6f}",
            "requested_by": client,
        }
