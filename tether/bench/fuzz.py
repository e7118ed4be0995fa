"""``tether bench fuzz``: a running daemon fed fuzzed payloads on every key it takes.

A sim daemon on loopback (or the one at ``--connect``) gets ``count`` payloads, spread over
``cmd/twist``, ``cmd/stop`` and every ``srv/*`` service it lists (plus keys that name no
service), at a bounded rate. Each payload is invalid by construction, and checked so here with
the daemon's own decoders before it is sent:

- wire-level garbage: random bytes, messages cut short, bytes flipped, messages of another
  type, extreme floats (NaN, inf, 1e308, -0.0), huge repeated fields, wrong or missing
  encodings; ``controller.daemon.requests.decode_request`` (``decode_twist``) refuses them;
- a request that decodes is given a value its service refuses (a mode that is not one, a
  gripper width of NaN, a reason of 501 characters, a skill document ``build_skill`` refuses,
  a recording name with a ``/``); one of a service whose every well-formed request is valid is
  drawn again;
- a twist that decodes is stamped 2.5 s in the past or 10 s ahead: too late, or ahead of the
  daemon's clock (docs/protocol.md, "Streamed twists").

So nothing may be applied, and the report counts what was:

- ``crashes``: the daemon died (or stopped answering ``info``);
- ``unanswered``: a query that got neither a reply nor an error reply within its timeout;
- ``misapplied``: an ``ok`` reply to a fuzzed query, the arm more than 0.1 mm from where it
  started or in a mode other than hold, a skill that ran, a recording that started, a scene
  that changed;
- the loop's late fraction during the fuzz (``srv/stats``, as ``tether bench loop`` reads it),
  beside the same window with the daemon idle and the host floor (``tether.bench.floor``).
"""

from __future__ import annotations

import copy
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh
from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message

from controller.client import TetherClient
from controller.daemon.commands import CommandError, decode_twist
from controller.daemon.requests import RequestError, decode_request
from controller.daemon.skills import SkillSpecError, build_skill
from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import message_dict
from controller.protocol.services import SERVICES
from controller.protocol.wire import encoding_of
from controller.transport import TransportConfig
from sim.plugin import sim_pb2 as spb
from sim.plugin.services import SIM_SERVICES
from tether.daemon_process import DaemonProcess

#: Floats every decoder must judge, not trip over.
EXTREME = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0, 1.0]
#: Every message of the protocol and of the sim's services.
ALL_MESSAGES: list[type[Message]] = [
    getattr(module, name)
    for module in (pb, spb)
    for name in module.DESCRIPTOR.message_types_by_name
]
#: A service's request message, by name.
REQUESTS: dict[str, type[Message]] = {
    name: request for name, (request, _) in (SERVICES | SIM_SERVICES).items()
}
#: How long ``record/stop`` may wait for the device time it names [s] (docs/protocol.md).
RECORD_STOP_WAIT_S = 45.0
#: Keys under ``srv/`` that name no service: each gets an error reply too.
NOT_SERVICES = ["nope", "skill/*", "**", "info/extra", "sim", "srv/info", "record/*/x"]
#: Each protobuf integer type's range: the edges are what decoders must judge.
INT_RANGES = {
    FieldDescriptor.TYPE_INT32: (-(2**31), 2**31 - 1),
    FieldDescriptor.TYPE_SINT32: (-(2**31), 2**31 - 1),
    FieldDescriptor.TYPE_SFIXED32: (-(2**31), 2**31 - 1),
    FieldDescriptor.TYPE_ENUM: (-(2**31), 2**31 - 1),
    FieldDescriptor.TYPE_UINT32: (0, 2**32 - 1),
    FieldDescriptor.TYPE_FIXED32: (0, 2**32 - 1),
    FieldDescriptor.TYPE_INT64: (-(2**63), 2**63 - 1),
    FieldDescriptor.TYPE_SINT64: (-(2**63), 2**63 - 1),
    FieldDescriptor.TYPE_SFIXED64: (-(2**63), 2**63 - 1),
    FieldDescriptor.TYPE_UINT64: (0, 2**64 - 1),
    FieldDescriptor.TYPE_FIXED64: (0, 2**64 - 1),
}
_TEXTS = ["", "t", "fuzz", "a b", "../x", "x" * 97, "demo.mcap", "hold", "-", "é\u2028\x00"]


# -- payloads -----------------------------------------------------------------------------------


def _scalar(rng: random.Random, kind: int) -> Any:
    if kind in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
        value = rng.choice(EXTREME) if rng.random() < 0.5 else rng.uniform(-10.0, 10.0)
        if kind == FieldDescriptor.TYPE_FLOAT and math.isfinite(value) and abs(value) > 3e38:
            value = math.copysign(math.inf, value)
        return value
    if kind == FieldDescriptor.TYPE_BOOL:
        return rng.random() < 0.5
    if kind == FieldDescriptor.TYPE_STRING:
        return rng.choice(_TEXTS) if rng.random() < 0.8 else "x" * rng.randint(90, 700)
    if kind == FieldDescriptor.TYPE_BYTES:
        return rng.randbytes(rng.randint(0, 32))
    low, high = INT_RANGES[kind]
    return rng.choice([low, high, 0, 1, low + 1]) if rng.random() < 0.5 else rng.randint(low, high)


def random_message(rng: random.Random, cls: type[Message], depth: int = 0) -> Message:
    """A ``cls`` with a random subset of its fields set to random (often extreme) values."""
    msg = cls()
    _fill(rng, msg, depth)
    return msg


def _fill(rng: random.Random, msg: Message, depth: int) -> None:
    for fd in msg.DESCRIPTOR.fields:
        if rng.random() < 0.5:
            continue
        kind = fd.message_type
        target = getattr(msg, fd.name)
        if kind is not None and kind.GetOptions().map_entry:
            _fill_map(rng, target, kind, depth)
        elif kind is not None:
            if depth >= 2:
                continue
            if fd.is_repeated:
                for _ in range(rng.randint(0, 2)):
                    _fill(rng, target.add(), depth + 1)
            else:
                _fill(rng, target, depth + 1)
                target.SetInParent()
        elif fd.is_repeated:
            target.extend(_scalar(rng, fd.type) for _ in range(rng.randint(0, 8)))
        else:
            setattr(msg, fd.name, _scalar(rng, fd.type))


def _fill_map(rng: random.Random, target: Any, entry: Any, depth: int) -> None:
    key_type = entry.fields_by_name["key"].type
    value_field = entry.fields_by_name["value"]
    for _ in range(rng.randint(0, 2)):
        key = _scalar(rng, key_type)
        if value_field.message_type is None:
            target[key] = _scalar(rng, value_field.type)
        elif depth < 2:
            _fill(rng, target[key], depth + 1)


def huge(cls: type[Message], count: int) -> bytes:
    """A ``cls`` whose first repeated number or string field holds ``count`` items (its first
    string field ``count`` characters), naming its client."""
    msg = cls()
    for fd in cls.DESCRIPTOR.fields:
        if fd.message_type is not None:
            continue
        if fd.is_repeated and fd.cpp_type == FieldDescriptor.CPPTYPE_DOUBLE:
            getattr(msg, fd.name).extend([0.0] * count)
            break
        if fd.type == FieldDescriptor.TYPE_STRING and fd.name != "client":
            if fd.is_repeated:
                getattr(msg, fd.name).extend(["x"] * count)
            else:
                setattr(msg, fd.name, "x" * count)
            break
    if "client" in cls.DESCRIPTOR.fields_by_name:
        msg.client = "fuzz"  # type: ignore[attr-defined]
    return msg.SerializeToString()


def random_payload(rng: random.Random, cls: type[Message]) -> bytes:
    """Bytes where a ``cls`` is expected: one (whole, cut, flipped), one of another message,
    random bytes, or (rarely: they cost bandwidth) a huge one."""
    roll = rng.random()
    if roll < 0.01:
        return huge(cls, rng.choice([1000, 100_000, (1 << 20) // 8 + 1]))
    if roll < 0.15:
        return rng.randbytes(rng.randint(0, 256))
    source = cls if roll < 0.8 else rng.choice(ALL_MESSAGES)
    data = random_message(rng, source).SerializeToString()
    how = rng.random()
    if data and how < 0.3:
        data = data[: rng.randrange(len(data))]
    elif data and how < 0.6:
        raw = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            raw[rng.randrange(len(raw))] ^= rng.randint(1, 255)
        data = bytes(raw)
    return data


def random_encoding(rng: random.Random, cls: type[Message]) -> zenoh.Encoding | None:
    """Mostly the encoding of ``cls``; else none, another message's, another version's, text."""
    roll = rng.random()
    if roll < 0.7:
        return encoding_of(cls)
    if roll < 0.75:
        return None
    if roll < 0.85:
        return encoding_of(rng.choice(ALL_MESSAGES))
    name = cls.DESCRIPTOR.full_name
    return zenoh.Encoding(
        rng.choice(
            [
                f"application/protobuf;{name.replace('tether.v1', 'tether.v2')}",
                "application/protobuf",
                "application/json",
                "zenoh/bytes",
                f"application/protobuf;{name};x",
                "".join(chr(rng.randint(32, 0x2FF)) for _ in range(rng.randint(0, 30))),
            ]
        )
    )


# -- values each service refuses ------------------------------------------------------------


def _skill_refused(text: str) -> bool:
    """Whether ``srv/skill/start`` refuses ``text`` before anything runs (the daemon's checks,
    run here: JSON, an object, ``build_skill``)."""
    if len(text) > 1 << 20:
        return True
    try:
        spec = json.loads(text)
    except (ValueError, RecursionError):
        return True
    if not isinstance(spec, dict):
        return True
    try:
        build_skill(spec)
    except SkillSpecError:
        return True
    return False


_VALID_SKILLS: list[dict[str, Any]] = [
    {"type": "hold_at_pose", "params": {"offset_m": [0.0, 0.0, 0.0], "duration_s": 1.0}},
    {"type": "move_to_pose", "params": {"offset_m": [0.0, 0.0, 0.001], "max_speed_m_per_s": 0.1}},
    {"type": "ece", "params": {"motion": [1.0, 0.0, 0.0], "seed": 1}},
    {
        "type": "track_trajectory",
        "params": {
            "times_s": [0.0, 1.0],
            "positions": [[0.4, 0.0, 0.4], [0.4, 0.0, 0.4]],
            "quaternions": [[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]],
        },
    },
]
_BAD_VALUES: list[Any] = [
    None,
    True,
    "1.5",
    -1,
    1e308,
    -1e308,
    10**30,
    [],
    {},
    [math.nan, 0.0, 0.0],
    [1e308, 0.0, 0.0],
    "x" * 100,
]
_BAD_SKILLS = [
    "",
    "{",
    "[]",
    "null",
    "1e999",
    '{"type": "teleport"}',
    '{"type": "move_to_pose", "params": {"offset_m": [NaN, 0, 0]}}',
    '{"type": "hold_at_pose", "colour": 1}',
    "[" * 50_000,
    '{"type": "track_trajectory", "params": {"times_s": [0, 1e6], "positions": [[0.4, 0, 0.4],'
    ' [0.4, 0, 0.4]], "quaternions": [[0, 0, 0, 1], [0, 0, 0, 1]]}}',
]


def _mutated_skill(rng: random.Random) -> str:
    doc = copy.deepcopy(rng.choice(_VALID_SKILLS))
    params = doc["params"]
    key = rng.choice([*params, "type", "timeout_s", "max_force_n", "colour"])
    target = doc if key in ("type", "timeout_s", "max_force_n", "colour") else params
    value = copy.deepcopy(rng.choice(_BAD_VALUES))
    if value is None:
        target.pop(key, None)
    else:
        target[key] = value
    return json.dumps(doc)


def _bad_skill(rng: random.Random, msg: Any) -> bool:
    for _ in range(4):
        text = _mutated_skill(rng) if rng.random() < 0.6 else rng.choice(_BAD_SKILLS)
        if _skill_refused(text):
            msg.skill_json = text
            return True
    return False


def _bad_mode(rng: random.Random, msg: Any) -> bool:
    msg.mode = rng.choice(["fly", "", "HOLD", "skill", "stopped", "hold ", "x" * 600])
    return True


def _long_reason(rng: random.Random, msg: Any) -> bool:
    msg.reason = "x" * rng.randint(501, 5000)
    return True


def _bad_gripper(rng: random.Random, msg: Any) -> bool:
    action = rng.choice(["move", "grasp", "homing", "fly", "", "STOP"])
    msg.action = action
    if action not in ("move", "grasp", "homing"):
        return True
    checked = ["force_n", "epsilon_inner_m", "epsilon_outer_m", "timeout_s"]
    if action != "homing":
        checked += ["width_m", "speed_m_per_s"]
    name = rng.choice(checked)
    bad = {
        "width_m": [math.nan, math.inf, -1e-3, 1.0, 1e308],
        "speed_m_per_s": [0.0, math.nan, 1e9, -1.0],
        "force_n": [-1.0, math.nan, 1e9, math.inf],
        "epsilon_inner_m": [-1.0, math.nan, 10.0],
        "epsilon_outer_m": [-1.0, math.inf, 10.0],
        "timeout_s": [0.0, 61.0, math.nan, -1.0, 1e308],
    }[name]
    setattr(msg, name, rng.choice(bad))
    return True


def _bad_samples(rng: random.Random, msg: Any) -> bool:
    msg.samples = rng.choice([0, -1, 10_001, 2**63 - 1, -(2**63)])
    return True


_BAD_NAMES = ["", "../x.mcap", ".x.mcap", "a/b.mcap", "x.txt", "x" * 300 + ".mcap", "/etc/passwd"]


def _bad_record_start(rng: random.Random, msg: Any) -> bool:
    if rng.random() < 0.7:
        msg.name = rng.choice(_BAD_NAMES)
    else:
        msg.name = "fuzz.mcap"
        msg.ClearField("topics")
        msg.topics.extend([rng.choice(["nope", "", "state/..", "camera/wrist/x"])])
    return True


def _bad_record_stop(rng: random.Random, msg: Any) -> bool:
    msg.name = rng.choice([*_BAD_NAMES, "not-recording.mcap"])  # no recording ever runs
    return True


def _bad_record_fetch(rng: random.Random, msg: Any) -> bool:
    roll = rng.random()
    if roll < 0.5:
        msg.name = rng.choice(_BAD_NAMES)
    elif roll < 0.75:
        msg.name, msg.offset = "missing.mcap", rng.choice([-1, -(2**63), 1 << 51])
    else:
        msg.name, msg.length = "missing.mcap", rng.choice([0, -1, (1 << 20) + 1, 2**63 - 1])
    return True


def _bad_seed(rng: random.Random, msg: Any) -> bool:
    msg.seed = rng.choice([-1, -(2**63), -12345])  # checked before anything is loaded
    return True


def _bad_style(rng: random.Random, msg: Any) -> bool:
    msg.style = rng.choice(["", "lazy", "EXPERT", "x" * 200])
    return True


#: For each service: make a well-formed request one its handler refuses (False: cannot).
#: The services missing here (info, time, stats, statuses, ...) take any well-formed request,
#: so only wire-level garbage goes to them.
INVALIDATE: dict[str, Callable[[random.Random, Any], bool]] = {
    "mode": _bad_mode,
    "stop": _long_reason,
    "world/reset": _long_reason,
    "skill/start": _bad_skill,
    "gripper": _bad_gripper,
    "ft/bias": _bad_samples,
    "record/start": _bad_record_start,
    "record/stop": _bad_record_stop,
    "record/fetch": _bad_record_fetch,
    "sim/reset": _bad_seed,
    "sim/scene": _bad_seed,
    "sim/demonstrate": _bad_style,
}


@dataclass(frozen=True)
class Case:
    """One payload to send: ``put`` on a ``cmd/*`` key or ``get`` on a ``srv/*`` one."""

    target: str  # "cmd/twist", "cmd/stop" or "srv/<name>"
    payload: bytes
    encoding: zenoh.Encoding | None
    how: str  # "wire" (the decoder refuses it), "value", "late" or "ahead"


class Generator:
    """Cases spread over ``targets``, each refused by construction (the module docstring)."""

    def __init__(self, seed: int, services: list[str], max_linear: float, max_angular: float):
        self.rng = random.Random(seed)
        self.services = [s for s in services if s in REQUESTS]
        self.max_linear, self.max_angular = max_linear, max_angular
        _skill_refused(_BAD_SKILLS[-1])  # imports the skills now, not during the run

    def next(self) -> Case:
        roll = self.rng.random()
        if roll < 0.25:
            return self._twist()
        if roll < 0.30:
            stop = pb.StopCommand
            return Case("cmd/stop", random_payload(self.rng, stop), self._encoding(stop), "wire")
        if roll < 0.32:
            name = self.rng.choice(NOT_SERVICES)
            cls = self.rng.choice(ALL_MESSAGES)
            return Case(f"srv/{name}", random_payload(self.rng, cls), encoding_of(cls), "wire")
        return self._request(self.rng.choice(self.services))

    def _encoding(self, cls: type[Message]) -> zenoh.Encoding | None:
        return random_encoding(self.rng, cls)

    def _twist(self) -> Case:
        cls = pb.TwistCommand
        payload, encoding = random_payload(self.rng, cls), self._encoding(cls)
        roll = self.rng.random()
        if roll < 0.4:  # well-formed: extreme values, or ones that would move the arm
            extreme = roll < 0.2
            msg = pb.TwistCommand(
                client="fuzz",
                seq=self.rng.randint(1, 2**40),
                twist=[
                    self.rng.choice(EXTREME) if extreme else self.rng.uniform(-0.05, 0.05)
                    for _ in range(6)
                ],
                deadline_ms=self.rng.choice([0.0, 100.0, 1000.0, 1000.5, -1.0, math.nan]),
            )
            msg.stamp.FromNanoseconds(time.time_ns())
            payload, encoding = msg.SerializeToString(), encoding_of(cls)
        try:
            decode_twist(payload, encoding, self.max_linear, self.max_angular)
        except CommandError:
            return Case("cmd/twist", payload, encoding, "wire")
        msg = pb.TwistCommand.FromString(payload)
        ahead = self.rng.random() < 0.3
        msg.stamp.FromNanoseconds(time.time_ns() + (10_000_000_000 if ahead else -2_500_000_000))
        return Case(
            "cmd/twist", msg.SerializeToString(), encoding_of(cls), "ahead" if ahead else "late"
        )

    def _request(self, service: str) -> Case:
        cls = REQUESTS[service]
        invalidate = INVALIDATE.get(service)
        if invalidate is not None and self.rng.random() < 0.4:  # well-formed, a value wrong
            msg: Any = random_message(self.rng, cls)
            msg.client = "fuzz"
            if invalidate(self.rng, msg):
                return Case(f"srv/{service}", msg.SerializeToString(), encoding_of(cls), "value")
        for _ in range(8):
            payload, encoding = random_payload(self.rng, cls), self._encoding(cls)
            try:
                request = decode_request(cls, payload, encoding)
            except RequestError:
                return Case(f"srv/{service}", payload, encoding, "wire")
            if invalidate is not None and invalidate(self.rng, request):
                return Case(
                    f"srv/{service}", request.SerializeToString(), encoding_of(cls), "value"
                )
        return Case(f"srv/{service}", b"", encoding_of(cls), "wire")  # no client: refused


# -- the run --------------------------------------------------------------------------------


@dataclass
class Watch:
    """What the daemon shows while it is fuzzed: the arm's drift and modes, and events."""

    start: Any
    max_drift_m: float = 0.0
    modes: Counter[str] = field(default_factory=Counter)
    events: Counter[str] = field(default_factory=Counter)
    notable: list[str] = field(default_factory=list)


def _watch(client: TetherClient, watch: Watch, stop: threading.Event) -> None:
    with client.subscribe_state(capacity=64) as states, client.events(capacity=5000) as events:
        while not stop.wait(0.05):
            for state in states.drain():
                watch.modes[state.mode] += 1
                drift = float(np.linalg.norm(state.position_m - watch.start))
                watch.max_drift_m = max(watch.max_drift_m, drift)
            for event in events.drain():
                watch.events[event.kind] += 1
                notable = event.kind in ("MODE_CHANGED", "SKILL_STARTED", "SAFETY_STOP")
                if "hold -> hold" in event.message:  # a (garbled) stop while holding
                    notable = False
                if (notable or event.source == "recorder") and len(watch.notable) < 20:
                    watch.notable.append(f"{event.kind} {event.source}: {event.message}")


def _floor() -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, "-m", "tether.bench.floor", "3", "150"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    result: dict[str, Any] = json.loads(out)
    return result


def _proc_rss_mb(pid: int) -> dict[str, float]:
    values = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, rest = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                values[key] = round(int(rest.split()[0]) / 1024.0, 1)
    return values


class FuzzRun:
    """One run against the daemon ``client`` talks to (``daemon``: its process, if ours)."""

    def __init__(
        self, client: TetherClient, daemon: DaemonProcess | None, seed: int, timeout_s: float
    ) -> None:
        self.client, self.daemon, self.timeout_s = client, daemon, timeout_s
        info = client.info()
        self.scene = dict(info.backend_info).get("scene")
        self.files_before = {f.name for f in self._record_status().files}
        limits = info.safety
        self.generator = Generator(
            seed,
            list(info.services),
            limits.max_linear_speed_m_per_s,
            limits.max_angular_speed_rad_per_s,
        )
        self.sent: Counter[str] = Counter()
        self.kinds: Counter[str] = Counter()
        self.answers: dict[str, Counter[str]] = {}
        self.misapplied: list[str] = []
        self.died = False
        self._lock = threading.Lock()
        self._in_flight = threading.BoundedSemaphore(64)
        self._prefix = client.keys.prefix + "/"

    def _record_status(self) -> pb.RecordStatusReply:
        return self.client.call("record/status", pb.RecordStatusRequest(), pb.RecordStatusReply)

    def _ask(self, case: Case) -> None:
        outcome = "unanswered"
        timeout_s = self.timeout_s
        if case.target == "srv/record/stop":  # one at a device time may wait 45 s by design
            timeout_s = max(timeout_s, RECORD_STOP_WAIT_S + 5.0)
        try:
            replies = self.client.session.get(
                self._prefix + case.target.replace("<none>", "nope"),
                payload=case.payload,
                encoding=case.encoding,
                timeout=timeout_s,
            )
            for reply in replies:
                if reply.ok is not None:
                    outcome = "ok"
                elif reply.err is not None and outcome == "unanswered":
                    outcome = "error"
        except zenoh.ZError as exc:
            outcome = f"client error {exc}"
        finally:
            self._in_flight.release()
        with self._lock:
            self.answers.setdefault(case.target, Counter())[outcome] += 1
            if outcome == "ok" and len(self.misapplied) < 50:
                self.misapplied.append(f"{case.target}: ok reply to a {case.how}-invalid request")

    def send(self, count: int, rate_hz: float) -> float:
        """Send ``count`` cases at ``rate_hz`` at most; the seconds it took."""
        period = 1.0 / rate_hz
        with ThreadPoolExecutor(32, thread_name_prefix="fuzz") as pool:
            began = next_at = time.perf_counter()
            for i in range(count):
                case = self.generator.next()
                self.sent[case.target] += 1
                self.kinds[case.how] += 1
                if case.target.startswith("cmd/"):
                    self.client.session.put(
                        self._prefix + case.target, case.payload, encoding=case.encoding
                    )
                else:
                    self._in_flight.acquire()
                    pool.submit(self._ask, case)
                if i % 500 == 0 and self.daemon is not None and not self.daemon.alive:
                    self.died = True
                    break
                next_at += period
                pause = next_at - time.perf_counter()
                if pause > 0:
                    time.sleep(pause)
                elif pause < -1.0:  # far behind (a stall): do not burst to catch up
                    next_at = time.perf_counter()
        return time.perf_counter() - began

    def judge(self, watch: Watch) -> pb.StatsReply | None:
        """The loop's statistics since the fuzz began, after checking that nothing of it was
        applied (``misapplied``); None if the daemon died."""
        if self.died or (self.daemon is not None and not self.daemon.alive):
            self.died = True
            return None
        try:
            stats = self.client.stats()
            state = self.client.state()
            info = self.client.info()
            status = self._record_status()
        except Exception as exc:  # it stopped answering: as good as dead
            self.died = True
            self.misapplied.append(f"after the fuzz: {exc!r}")
            return None
        drift = float(np.linalg.norm(state.position_m - watch.start))
        watch.max_drift_m = max(watch.max_drift_m, drift)
        if watch.max_drift_m > 1e-4:
            self.misapplied.append(f"the arm moved {watch.max_drift_m * 1e3:.3f} mm")
        if set(watch.modes) - {"hold"}:
            self.misapplied.append(f"the arm left hold: {dict(watch.modes)}")
        try:
            self.client.call("skill/status", pb.SkillStatusRequest(), pb.SkillRecord)
            self.misapplied.append("a skill ran")
        except ValueError:
            pass  # refused: "no skill ran yet"
        new_files = sorted({f.name for f in status.files} - self.files_before)
        if status.recordings or new_files:
            self.misapplied.append(f"recordings appeared: {new_files}")
        if dict(info.backend_info).get("scene") != self.scene:
            self.misapplied.append(f"the scene changed: {dict(info.backend_info)}")
        return stats


@contextmanager
def _daemon(connect: str | None) -> Iterator[tuple[TransportConfig, DaemonProcess | None]]:
    if connect:
        yield TransportConfig(connect=(connect,)), None
        return
    args = ["--backend", "sim", "--scene", "empty", "--pace", "realtime", "--no-camera"]
    with (
        tempfile.TemporaryDirectory() as tmp,
        DaemonProcess([*args, "--record-dir", tmp]) as daemon,
    ):
        yield daemon.transport, daemon


def run_fuzz_bench(
    count: int = 100_000,
    rate_hz: float = 250.0,
    seed: int = 0,
    connect: str | None = None,
    timeout_s: float = 10.0,
    idle_s: float = 5.0,
    floor: bool = True,
) -> dict[str, Any]:
    """Fuzz a daemon (module docstring); the report as one JSON-able dict."""
    host_floor = _floor() if floor else None
    with (
        _daemon(connect) as (transport, daemon),
        TetherClient(transport=transport, name="bench-fuzz") as client,
    ):
        run = FuzzRun(client, daemon, seed, timeout_s)
        time.sleep(1.0)  # warm up
        client.stats(reset=True)
        time.sleep(idle_s)
        idle = client.stats(reset=True)  # the idle window, and a new one for the fuzz
        watch = Watch(client.state().position_m.copy())
        stop = threading.Event()
        watcher = threading.Thread(target=_watch, args=(client, watch, stop), daemon=True)
        watcher.start()
        time.sleep(0.3)  # the watcher's subscriptions reach the daemon
        elapsed = run.send(count, rate_hz)
        time.sleep(0.5)  # the last twists' deadlines pass
        stop.set()
        watcher.join(5.0)
        stats = run.judge(watch)
        rss = _proc_rss_mb(daemon.pid) if daemon is not None and not run.died else None
    report = message_dict(stats) if stats is not None else {}
    sent = sum(run.sent.values())
    return {
        "benchmark": "fuzz",
        "count": sent,
        "rate_hz": rate_hz,
        "seconds": round(elapsed, 1),
        "achieved_rate_hz": round(sent / elapsed, 1),
        "crashes": int(run.died),
        "unanswered": sum(c["unanswered"] for c in run.answers.values()),
        "misapplied": len(run.misapplied),
        "misapplied_details": run.misapplied,
        "by_key": {
            key: {"sent": n, **dict(run.answers.get(key, Counter()))}
            for key, n in sorted(run.sent.items())
        },
        "invalid_by": dict(run.kinds),
        "max_drift_mm": round(watch.max_drift_m * 1e3, 4),
        "modes_seen": dict(watch.modes),
        "events": dict(watch.events),
        "notable_events": watch.notable,
        "late_fraction": report.get("late_fraction"),
        "late_fraction_idle": idle.late_fraction if idle.HasField("late_fraction") else None,
        "period_us": report.get("period_us"),
        "work_us": report.get("work_us"),
        "ticks": report.get("ticks"),
        "daemon_rss_mb": rss,
        "host_floor": host_floor,
        "host": {"cpus": os.cpu_count(), "load_1min": round(os.getloadavg()[0], 2)},
        "daemon": connect or "own sim daemon on loopback",
    }


def table(result: dict[str, Any]) -> str:
    """The report as a table: each key's payloads and answers, then the totals."""
    lines = [f"{'key':<22} {'sent':>8} {'error':>8} {'ok':>6} {'unanswered':>11}"]
    for key, row in result["by_key"].items():
        answered = key.startswith("srv/")
        cells = [row.get(k, 0) if answered else "-" for k in ("error", "ok", "unanswered")]
        lines.append(f"{key:<22} {row['sent']:>8} {cells[0]:>8} {cells[1]:>6} {cells[2]:>11}")
    floor = result["host_floor"] or {}
    lines += [
        "",
        f"{'payloads':>22}: {result['count']} in {result['seconds']} s "
        f"({result['achieved_rate_hz']}/s); invalid by {result['invalid_by']}",
        f"{'crashes':>22}: {result['crashes']}",
        f"{'unanswered':>22}: {result['unanswered']}",
        f"{'misapplied':>22}: {result['misapplied']} {result['misapplied_details'] or ''}",
        f"{'arm drift':>22}: {result['max_drift_mm']} mm (modes {result['modes_seen']})",
        f"{'late fraction':>22}: {result['late_fraction']} fuzzed, "
        f"{result['late_fraction_idle']} idle, {floor.get('late_fraction')} host floor",
        f"{'period':>22}: {result['period_us']} µs",
        f"{'daemon memory':>22}: {result['daemon_rss_mb']} MiB",
    ]
    return "\n".join(lines)
