"""The Franka Hand's network protocol (libfranka's ``research_interface::gripper``, version 3).

Why not ``pylibfranka.Gripper``: its bindings hold the GIL while a command blocks, so no other
thread of the process runs until the fingers stop. Against franky-sim one move stalled a
1 kHz arm loop in the same process for 760 ms (a real Panda stops on far less), and a
command's timeout could only be noticed after the move had ended. Python's sockets release
the GIL while they wait.

The wire, little-endian and packed. TCP to port 1338; every message is a header (command u16,
command_id u32, size u32 counting header and payload) and a payload. Connect sends (version
u16, udp_port u16) and is answered (status u16, version u16). Homing and Stop send nothing,
Move sends (width, speed) and Grasp (width, epsilon_inner, epsilon_outer, speed, force), all
f64 in m, m/s and N; each is answered with a status u16. The hand streams its state by UDP to
the port named in Connect: message_id u32 (its clock, in ms), width f64, max_width f64,
is_grasped u8 and temperature u16 [°C].
"""

from __future__ import annotations

import enum
import itertools
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass

from drivers.errors import DeviceConnectionError, DeviceTimeoutError

VERSION = 3
COMMAND_PORT = 1338

_HEADER = struct.Struct("<HII")
_STATUS = struct.Struct("<H")
_CONNECT = struct.Struct("<HH")
_STATE = struct.Struct("<Idd?H")
MOVE = struct.Struct("<dd")
GRASP = struct.Struct("<ddddd")


class Command(enum.IntEnum):
    CONNECT = 0
    HOMING = 1
    GRASP = 2
    MOVE = 3
    STOP = 4


class Status(enum.IntEnum):
    """A command's outcome. UNSUCCESSFUL: it ran, but did not reach its goal (a grasp that
    closed outside its tolerances). ABORTED: a Stop ended it."""

    SUCCESS = 0
    FAIL = 1
    UNSUCCESSFUL = 2
    ABORTED = 3


@dataclass(frozen=True, slots=True)
class HandState:
    """Attributes:
    time_s: The hand's clock [s].
    width_m: Opening between the fingers [m].
    max_width_m: Opening measured by the last homing [m].
    is_grasped: An object is held within the grasp's tolerances.
    temperature_c: The hand's temperature [°C].
    """

    time_s: float
    width_m: float
    max_width_m: float
    is_grasped: bool
    temperature_c: int


class HandLink:
    """One connection to a Franka Hand: commands over TCP, state over UDP. Thread-safe.

    A command is sent with ``send`` and its answer awaited with ``reply``, which may be given
    up on (it returns None) and called again. Several threads may wait at once, each for its
    own command: one of them reads the socket and hands the others their answers.

    Args:
        host: The robot's FCI address (the hand is reached through the arm's controller).
        port: Its TCP command port.
        connect_timeout_s: How long connecting and the Connect handshake may take [s].
        state_timeout_s: How long ``read_state`` waits for a state datagram [s].
    """

    def __init__(
        self,
        host: str,
        port: int = COMMAND_PORT,
        connect_timeout_s: float = 5.0,
        state_timeout_s: float = 1.0,
    ) -> None:
        self.host = host
        self._state_timeout = state_timeout_s
        self._ids = itertools.count(1)
        self._send_lock = threading.Lock()
        self._answers = threading.Condition()
        self._awaited: dict[int, bytes | None] = {}  # command id -> payload, once answered
        self._reading = False  # one waiter reads the TCP socket at a time
        self._inbox = bytearray()
        self._stopped_through = 0  # commands up to this id were ended by an acknowledged Stop
        self._state_lock = threading.Lock()
        self.lost: str | None = None
        self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._udp.bind(("", 0))
        self._udp.setblocking(False)
        try:
            self._tcp = socket.create_connection((host, port), timeout=connect_timeout_s)
        except OSError as exc:
            self._udp.close()
            raise DeviceConnectionError(
                f"cannot reach the Franka Hand at {host}:{port}: {exc}"
            ) from None
        self._tcp.settimeout(None)  # waits go through select(), so sends never time out
        self._tcp.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        try:
            self._handshake(connect_timeout_s)
        except BaseException:
            self.close()
            raise

    def _handshake(self, timeout_s: float) -> None:
        udp_port = self._udp.getsockname()[1]
        answer = self.reply(self.send(Command.CONNECT, _CONNECT.pack(VERSION, udp_port)), timeout_s)
        if answer is None or len(answer) < _CONNECT.size:
            raise DeviceConnectionError(f"the Franka Hand at {self.host} did not answer Connect")
        status, server_version = _CONNECT.unpack_from(answer)
        if status != 0:
            raise DeviceConnectionError(
                f"the Franka Hand at {self.host} speaks protocol version {server_version}, "
                f"this driver version {VERSION}"
            )
        self.server_version = server_version

    # -- commands -------------------------------------------------------------------------------
    def send(self, command: Command, payload: bytes = b"") -> int:
        """Send a command; returns its id, for ``reply``."""
        with self._send_lock:
            command_id = next(self._ids)
            with self._answers:
                self._awaited[command_id] = None
            message = _HEADER.pack(command, command_id, _HEADER.size + len(payload)) + payload
            try:
                self._tcp.sendall(message)
            except OSError as exc:
                raise self._lose(f"sending {command.name}: {exc}") from None
        return command_id

    def reply(self, command_id: int, timeout_s: float) -> bytes | None:
        """The answer's payload to command ``command_id``, or None if none came within
        ``timeout_s`` (ask again, or ``forget`` it). A command that an acknowledged Stop ended
        without its own answer (franky-sim sends none) is answered ABORTED."""
        deadline = time.monotonic() + timeout_s
        while True:
            with self._answers:
                answer = self._awaited.get(command_id)
                if answer is not None:
                    del self._awaited[command_id]
                    return answer
                if command_id <= self._stopped_through:
                    self._awaited.pop(command_id, None)  # absent once forgotten
                    return _STATUS.pack(Status.ABORTED)
                if self.lost is not None:
                    raise DeviceConnectionError(f"the Franka Hand link is lost ({self.lost})")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                if self._reading:
                    self._answers.wait(remaining)
                    continue
                self._reading = True
            try:
                self._receive(remaining)
            finally:
                with self._answers:
                    self._reading = False
                    self._answers.notify_all()

    def forget(self, command_id: int) -> None:
        """No one waits for this command any more: drop its answer when it comes."""
        with self._answers:
            self._awaited.pop(command_id, None)

    def status(self, answer: bytes) -> Status:
        """The status in a command's answer."""
        if len(answer) < _STATUS.size or answer[0] > max(Status) or answer[1]:
            raise DeviceConnectionError(f"the Franka Hand at {self.host} answered {answer!r}")
        return Status(answer[0])

    def stop(self, timeout_s: float) -> bool:
        """Stop whatever the hand does. True once the hand acknowledged it within
        ``timeout_s``; the commands sent before it then count as ended."""
        stop_id = self.send(Command.STOP)
        answer = self.reply(stop_id, timeout_s)
        if answer is None:
            self.forget(stop_id)
            return False
        return True

    def _receive(self, timeout_s: float) -> None:
        """Read what the socket has (waiting at most ``timeout_s``), and file every whole
        message under its command id."""
        try:
            readable, _, _ = select.select([self._tcp], [], [], timeout_s)
            if not readable:
                return
            chunk = self._tcp.recv(65536)
        except (OSError, ValueError) as exc:
            raise self._lose(f"receiving: {exc}") from None
        if not chunk:
            raise self._lose("server closed connection")
        self._inbox += chunk
        while len(self._inbox) >= _HEADER.size:
            command, command_id, size = _HEADER.unpack_from(self._inbox)
            if size < _HEADER.size:
                raise self._lose(f"malformed message header (size {size})")
            if len(self._inbox) < size:
                return
            payload = bytes(self._inbox[_HEADER.size : size])
            del self._inbox[:size]
            with self._answers:
                if command_id in self._awaited:
                    self._awaited[command_id] = payload
                if command == Command.STOP and payload[:2] == _STATUS.pack(Status.SUCCESS):
                    # Filed here, by the reader, so that its own next look sees it.
                    self._stopped_through = max(self._stopped_through, command_id - 1)

    # -- state ----------------------------------------------------------------------------------
    def read_state(self) -> HandState:
        """The first state the hand sends after this call. (What is queued may be old: once
        the socket's buffer is full, the kernel drops the newest datagrams.) Raises
        DeviceTimeoutError when none comes within ``state_timeout_s``."""
        with self._state_lock:
            self._drain()
            deadline = time.monotonic() + self._state_timeout
            while (remaining := deadline - time.monotonic()) > 0:
                try:
                    readable, _, _ = select.select([self._udp], [], [], remaining)
                except (OSError, ValueError) as exc:
                    raise self._lose(f"receiving state: {exc}") from None
                fresh = self._drain() if readable else None
                if fresh is not None:
                    message_id, width, max_width, grasped, temperature = fresh
                    return HandState(message_id * 1e-3, width, max_width, grasped, temperature)
            # Transient: the commands' TCP link, not the state stream, says whether the hand
            # is there (a busy host can hold a datagram up), so the link is not lost.
            raise DeviceTimeoutError(
                f"the Franka Hand at {self.host} sent no state for {self._state_timeout} s"
            )

    def _drain(self) -> tuple[int, float, float, bool, int] | None:
        newest = None
        while True:
            try:
                datagram = self._udp.recv(256)
            except BlockingIOError:
                return newest
            except OSError as exc:
                raise self._lose(f"receiving state: {exc}") from None
            if len(datagram) == _STATE.size:  # anything else is not the hand's state
                newest = _STATE.unpack(datagram)

    # -- lifetime -------------------------------------------------------------------------------
    def _lose(self, why: str) -> DeviceConnectionError:
        with self._answers:
            if self.lost is None:
                self.lost = why
            self._answers.notify_all()
            return DeviceConnectionError(f"the Franka Hand at {self.host}: {self.lost}")

    def close(self) -> None:
        with self._answers:
            if self.lost is None:
                self.lost = "closed"
            self._answers.notify_all()
        tcp = getattr(self, "_tcp", None)  # absent when connecting failed
        if tcp is not None:
            try:
                tcp.shutdown(socket.SHUT_RDWR)  # wakes a thread waiting in select()
            except OSError:
                pass  # not connected any more
            tcp.close()
        self._udp.close()
