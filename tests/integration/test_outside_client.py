"""What a client written from ``tether.proto`` alone (protobuf and zenoh, no client library)
can do to a daemon: crash it, lock up its services, move the arm with the wrong message, apply
stale commands after a stall, take the arm from another client. Each was possible once; each
test here is the attack, run against a daemon of its own."""

from __future__ import annotations

import os
import random
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh

from controller.client import RequestRejectedError, TetherClient
from controller.protocol import tether_pb2 as pb
from sim.plugin import sim_pb2 as spb
from sim.plugin.client import SimClient
from tests.integration.conftest import settle, wait_event, wait_for
from tether.daemon_process import DaemonProcess

#: The encodings an outside client puts, as docs/protocol.md spells them.
TWIST = zenoh.Encoding("application/protobuf;tether.v1.TwistCommand")
RECORD_START = zenoh.Encoding("application/protobuf;tether.v1.RecordStartRequest")


@pytest.fixture(scope="module")
def victim(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DaemonProcess]:
    folder = tmp_path_factory.mktemp("victim-recordings")
    args = ["--backend", "sim", "--scene", "empty", "--pace", "realtime", "--no-camera"]
    process = DaemonProcess([*args, "--record-dir", str(folder)]).start()
    yield process
    process.stop()


@pytest.fixture
def robot(victim: DaemonProcess) -> Iterator[TetherClient]:
    assert victim.alive, "the daemon died in an earlier test"
    with TetherClient(transport=victim.transport, name="owner") as client:
        SimClient(client).reset(seed=0)
        wait_for(lambda: client.state().mode == "hold", 5.0)
        yield client


@pytest.fixture
def outsider(victim: DaemonProcess) -> Iterator[zenoh.Session]:
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", f'["{victim.endpoint}"]')
    session = zenoh.open(config)
    time.sleep(0.3)  # let the peers meet
    yield session
    session.close()


def _twist(values: list[float], seq: int, client: str = "outsider", age_s: float = 0.0) -> bytes:
    msg = pb.TwistCommand(seq=seq, twist=values, deadline_ms=100, client=client)
    msg.stamp.FromNanoseconds(time.time_ns() - int(age_s * 1e9))
    return msg.SerializeToString()


def _alive(client: TetherClient, victim: DaemonProcess) -> None:
    assert victim.alive
    first = client.state()
    time.sleep(0.05)
    assert client.state().seq > first.seq


def test_a_burst_of_huge_twists_does_not_end_the_daemon(
    robot: TetherClient, victim: DaemonProcess, outsider: zenoh.Session
) -> None:
    key = robot.keys.cmd_twist
    with robot.events() as events:
        for seq in range(1, 26):
            outsider.put(key, _twist([1e308, 0, 0, 0, 0, 0], seq), encoding=TWIST)
        event = wait_event(events, lambda e: e.kind == "REJECTED" and e.source == "cmd/twist")
    assert event.details["field"] == "twist[0:3]"
    time.sleep(0.5)
    _alive(robot, victim)
    assert robot.state().mode == "hold"


def test_far_or_pending_stops_at_a_time_never_lock_up_the_services(
    robot: TetherClient, victim: DaemonProcess
) -> None:
    """Four record/stop requests with at_time_s 1e9 held every service worker: srv/info and
    srv/stop then timed out for 120 s."""
    for _ in range(4):
        with pytest.raises(RequestRejectedError) as far:
            robot.call("record/stop", pb.RecordStopRequest(at_time_s=1e9), pb.RecordingSummary, 2.0)
        assert far.value.field == "at_time_s"
    # A stop at a time, with nothing recording, says so at once instead of waiting for it.
    began = time.monotonic()
    with pytest.raises(RequestRejectedError, match="0 recordings running"):
        soon = robot.state().time_s + 4.0
        robot.call("record/stop", pb.RecordStopRequest(at_time_s=soon), pb.RecordingSummary)
    assert time.monotonic() - began < 1.0
    # Valid stops at a device time a few seconds ahead wait in the slow lane; they fill it,
    # and the rest of the daemon answers at once all the same.
    robot.start_recording("lane.mcap", ["state"])
    soon = robot.state().time_s + 4.0
    answers: list[str] = []

    def stop_later() -> None:
        try:
            request = pb.RecordStopRequest(name="lane.mcap", at_time_s=soon)
            robot.call("record/stop", request, pb.RecordingSummary, 20.0)
            answers.append("ok")
        except RequestRejectedError as exc:
            answers.append(exc.error)

    waiting = [threading.Thread(target=stop_later) for _ in range(8)]
    for thread in waiting:
        thread.start()
    time.sleep(0.5)
    for call in (robot.info, lambda: robot.stop_confirmed("still answers"), robot.stats):
        began = time.monotonic()
        call()
        assert time.monotonic() - began < 1.0
    for thread in waiting:
        thread.join(20.0)
    assert len(answers) == 8
    assert sum("busy" in a for a in answers) == 2  # the lane takes 6 at once
    assert answers.count("ok") == 1  # one stop took it; the others say what they found
    assert sum("not recording to" in a for a in answers) == 5


def test_a_request_put_on_cmd_twist_moves_nothing(
    robot: TetherClient, outsider: zenoh.Session
) -> None:
    before = settle(robot).position_m
    request = pb.RecordStartRequest(name="abc", topics=["x" * 48]).SerializeToString()
    with robot.events() as events:
        for encoding in (RECORD_START, TWIST, None):
            outsider.put(robot.keys.cmd_twist, request, encoding=encoding)
        time.sleep(0.3)
        fields = [e.details["field"] for e in events.drain() if e.kind == "REJECTED"]
    assert fields == ["encoding", "#1", "encoding"]
    assert robot.state().mode == "hold"
    assert np.linalg.norm(robot.state().position_m - before) < 1e-4


def test_random_and_cut_payloads_run_no_service(
    robot: TetherClient, outsider: zenoh.Session
) -> None:
    """2,240 random, truncated or wrong-type payloads once parsed as valid empty requests:
    about 250 world resets, 257 F/T re-tares and 227 stops ran."""
    rng = random.Random(7)
    payloads = [bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 40))) for _ in range(60)]
    start = robot.state().time_s
    with robot.events() as events:
        for service, request in (
            ("sim/reset", spb.ResetRequest(seed=1, client="x")),
            ("ft/bias", pb.FtBiasRequest(samples=5, client="x")),
            ("stop", pb.StopRequest(reason="cut", client="x")),
        ):
            whole = request.SerializeToString()
            encoding = zenoh.Encoding(f"application/protobuf;{request.DESCRIPTOR.full_name}")
            cut = [whole[:end] for end in range(len(whole))]
            wrong_type = [pb.TwistCommand(seq=1).SerializeToString()]
            for payload in [*payloads, *cut, *wrong_type]:
                for given in (encoding, None):
                    replies = list(
                        outsider.get(
                            robot.keys.srv(service), payload=payload, encoding=given, timeout=5.0
                        )
                    )
                    assert len(replies) == 1 and replies[0].err is not None, (service, payload)
        ran = [e for e in events.drain() if e.kind in ("MODE_CHANGED", "INFO")]
    assert not [e for e in ran if "reset" in e.message or "stop" in e.message]
    assert robot.state().time_s > start  # the world was never reset


def test_stale_twists_after_a_stall_are_never_applied(
    robot: TetherClient, victim: DaemonProcess
) -> None:
    """After a 2 s SIGSTOP, twists sent up to 2 s earlier were applied as fresh."""
    before = settle(robot).position_m
    sender = TetherClient(transport=victim.transport, name="stalled-sender")
    try:
        with robot.events() as events, sender.twist_streamer() as stream:
            os.kill(victim.pid, signal.SIGSTOP)
            try:
                end = time.monotonic() + 1.5
                while time.monotonic() < end:  # queued in the daemon's socket meanwhile
                    stream.send([0.03, 0, 0, 0, 0, 0])
                    time.sleep(0.01)
                time.sleep(0.5)
            finally:
                os.kill(victim.pid, signal.SIGCONT)
            event = wait_event(
                events, lambda e: e.kind == "REJECTED" and e.details.get("field") == "stamp"
            )
            time.sleep(0.5)
            moved = [e for e in events.drain() if e.kind == "MODE_CHANGED"]
    finally:
        sender.close()
    assert "too late" in event.message
    assert not [e for e in moved if e.details.get("to") == "twist"]
    assert np.linalg.norm(robot.state().position_m - before) < 1e-4


def test_a_second_client_cannot_take_the_arm_by_its_seq(
    robot: TetherClient, outsider: zenoh.Session
) -> None:
    """A second client sending seq 10^12 took over the arm, and the first was dropped
    without an event."""
    stop = threading.Event()

    def stream() -> None:
        with robot.twist_streamer() as streamer:
            while not stop.is_set():
                streamer.send([0.0, 0.02, 0, 0, 0, 0])
                time.sleep(0.005)

    streaming = threading.Thread(target=stream)
    streaming.start()
    try:
        wait_for(lambda: robot.state().mode == "twist", 5.0)
        with robot.events() as events:
            for n in range(20):
                outsider.put(
                    robot.keys.cmd_twist, _twist([-0.02, 0, 0, 0, 0, 0], 10**12 + n), encoding=TWIST
                )
                time.sleep(0.005)
            refused = wait_event(
                events, lambda e: e.kind == "REJECTED" and e.details.get("client") == "outsider"
            )
            time.sleep(0.2)
            twist = robot.state().ee_twist
    finally:
        stop.set()
        streaming.join(5.0)
    assert f"controlled by {robot.name}" in refused.message
    assert twist[1] > 0.01 and abs(twist[0]) < 0.005  # the first client still drives


def _listening_inodes() -> set[str]:
    """Inodes of this process's TCP sockets that listen."""
    own = set()
    for fd in Path("/proc/self/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            own.add(target[8:-1])
    listening = set()
    for table in ("/proc/self/net/tcp", "/proc/self/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A":  # TCP_LISTEN
                listening.add(fields[9])
    return own & listening


def test_a_client_listens_on_no_port(victim: DaemonProcess) -> None:
    """Client sessions listened on every interface, on a random port."""
    before = _listening_inodes()
    with TetherClient(transport=victim.transport, name="quiet") as client:
        client.state()
        assert _listening_inodes() == before
