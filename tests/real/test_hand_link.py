"""The Franka Hand protocol against a scripted hand: framing, statuses, state datagrams, and
what a broken answer does. (franky-sim, in test_real_franka, plays the whole hand.)"""

from __future__ import annotations

import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator

import pytest

from drivers.errors import DeviceConnectionError, DeviceTimeoutError
from drivers.franka.hand_link import MOVE, VERSION, Command, HandLink, Status

HEADER = struct.Struct("<HII")
STATE = struct.Struct("<Idd?H")
Script = Callable[[socket.socket, int], None]


def answer(sock: socket.socket, command: int, command_id: int, payload: bytes) -> None:
    sock.sendall(HEADER.pack(command, command_id, HEADER.size + len(payload)) + payload)


def receive(sock: socket.socket) -> tuple[int, int, bytes]:
    command, command_id, size = HEADER.unpack(sock.recv(HEADER.size, socket.MSG_WAITALL))
    body = sock.recv(size - HEADER.size, socket.MSG_WAITALL) if size > HEADER.size else b""
    return command, command_id, body


class ScriptedHand:
    """Accepts one client, answers Connect, then hands the socket and the client's UDP port
    to ``script``."""

    def __init__(self, script: Script) -> None:
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.received: list[tuple[int, int, bytes]] = []
        self._script = script
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        sock, _ = self.server.accept()
        with sock:
            command, command_id, body = receive(sock)
            version, udp_port = struct.unpack("<HH", body)
            assert command == Command.CONNECT and version == VERSION
            answer(sock, command, command_id, struct.pack("<HH", 0, VERSION))
            self._script(sock, udp_port)

    def join(self) -> None:
        self._thread.join(5.0)
        self.server.close()


@pytest.fixture
def hand(request: pytest.FixtureRequest) -> Iterator[tuple[ScriptedHand, HandLink]]:
    scripted = ScriptedHand(request.param)
    link = HandLink("127.0.0.1", port=scripted.port, state_timeout_s=0.5)
    yield scripted, link
    link.close()
    scripted.join()


def split_answers(sock: socket.socket, udp_port: int) -> None:
    """Answers two moves in one segment cut mid-header, the second first."""
    first, second = receive(sock), receive(sock)
    data = HEADER.pack(first[0], second[1], 12) + struct.pack("<H", Status.UNSUCCESSFUL)
    data += HEADER.pack(first[0], first[1], 12) + struct.pack("<H", Status.SUCCESS)
    sock.sendall(data[:5])
    sock.sendall(data[5:])
    sock.recv(1)  # until the client closes


@pytest.mark.parametrize("hand", [split_answers], indirect=True)
def test_answers_are_matched_to_their_commands_across_segments(
    hand: tuple[ScriptedHand, HandLink],
) -> None:
    _, link = hand
    first = link.send(Command.MOVE, MOVE.pack(0.04, 0.1))
    second = link.send(Command.MOVE, MOVE.pack(0.02, 0.1))
    second_answer = link.reply(second, 2.0)
    first_answer = link.reply(first, 2.0)
    assert first_answer is not None and second_answer is not None
    assert link.status(first_answer) is Status.SUCCESS
    assert link.status(second_answer) is Status.UNSUCCESSFUL


def bad_status(sock: socket.socket, udp_port: int) -> None:
    command, command_id, _ = receive(sock)
    answer(sock, command, command_id, struct.pack("<H", 9))
    sock.recv(1)


@pytest.mark.parametrize("hand", [bad_status], indirect=True)
def test_an_unknown_status_is_a_clear_error(hand: tuple[ScriptedHand, HandLink]) -> None:
    _, link = hand
    reply = link.reply(link.send(Command.HOMING), 2.0)
    assert reply is not None
    with pytest.raises(DeviceConnectionError, match="answered"):
        link.status(reply)


def silent_then_hang_up(sock: socket.socket, udp_port: int) -> None:
    receive(sock)  # never answered


@pytest.mark.parametrize("hand", [silent_then_hang_up], indirect=True)
def test_a_hang_up_with_a_command_unanswered_loses_the_link(
    hand: tuple[ScriptedHand, HandLink],
) -> None:
    scripted, link = hand
    command_id = link.send(Command.MOVE, MOVE.pack(0.04, 0.1))
    scripted.join()  # the hand has hung up
    with pytest.raises(DeviceConnectionError, match="server closed connection"):
        link.reply(command_id, 2.0)
    assert link.lost == "server closed connection"


def streams_state(sock: socket.socket, udp_port: int) -> None:
    """Streams 300 states at about 1 kHz, with a stray datagram among them, then stops."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
        for message_id in range(1, 301):
            if message_id == 2:
                udp.sendto(b"not a state", ("127.0.0.1", udp_port))
            state = STATE.pack(message_id, 0.03, 0.08, message_id % 2 == 0, 25)
            udp.sendto(state, ("127.0.0.1", udp_port))
            time.sleep(0.001)


@pytest.mark.parametrize("hand", [streams_state], indirect=True)
def test_state_is_a_fresh_datagram_and_a_silent_hand_times_out(
    hand: tuple[ScriptedHand, HandLink],
) -> None:
    scripted, link = hand
    first = link.read_state()
    second = link.read_state()
    assert second.time_s > first.time_s  # message_id is the hand's clock in ms
    assert second.width_m == 0.03 and second.max_width_m == 0.08
    assert second.temperature_c == 25
    assert second.is_grasped == (round(second.time_s * 1000) % 2 == 0)
    scripted.join()  # the hand has gone quiet
    with pytest.raises(DeviceTimeoutError, match=r"sent no state for 0\.5 s"):
        link.read_state()
    assert link.lost is None  # a quiet state stream alone does not lose the link


def never_answers(sock: socket.socket, udp_port: int) -> None:
    receive(sock)
    sock.recv(1)  # until the client closes


@pytest.mark.parametrize("hand", [never_answers], indirect=True)
def test_closing_the_link_ends_a_wait_for_an_answer(hand: tuple[ScriptedHand, HandLink]) -> None:
    _, link = hand
    command_id = link.send(Command.MOVE, MOVE.pack(0.04, 0.1))
    closer = threading.Timer(0.2, link.close)
    closer.start()
    started = time.monotonic()
    with pytest.raises(DeviceConnectionError, match="closed"):
        link.reply(command_id, 30.0)
    assert time.monotonic() - started < 10.0  # woken by close, long before its timeout
    closer.join()
