"""Who may command the robot: a lab's mutual TLS and access control on a sim daemon. Peers
without a certificate, with one from another lab's CA, or listed only to observe, send
twists and service queries; nothing of them is applied, and the arm stays where it is. The
lab's commanding identity moves it; any listed identity may stop it. Two commanding
identities share the arm through the command lease, each known by its certificate."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import zenoh

from controller.client import DaemonNotFoundError, RequestRejectedError, TetherClient
from controller.daemon.daemon import check_exposure
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import encoding_of
from controller.security.access import grant
from controller.security.certs import identity, init_lab, issue
from controller.transport import TlsSettings, TransportConfig
from sim.plugin import sim_pb2 as spb
from tests.integration.conftest import put_until_event, settle, stream_twist, wait_for
from tests.integration.lease_checks import check_the_lease
from tether.daemon_process import DaemonProcess, free_endpoint

TWIST = encoding_of(pb.TwistCommand)


def _settings(lab: Path, name: str) -> TlsSettings:
    found = identity(lab, name)
    return TlsSettings(found.ca, found.certificate, found.key)


@dataclass
class Lab:
    path: Path
    other: Path  # another lab, whose CA the daemon does not know
    endpoint: str
    daemon: DaemonProcess

    def transport(self, name: str | None, lab: Path | None = None) -> TransportConfig:
        tls = None if name is None else _settings(lab or self.path, name)
        return TransportConfig(connect=(self.endpoint,), tls=tls)


#: The lab daemon's command lease [ms] (the default is 500).
LEASE_LAPSE_MS = 2000


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Lab]:
    path, other = tmp_path_factory.mktemp("lab"), tmp_path_factory.mktemp("other-lab")
    init_lab(path)
    issue(path, "robot-pc", ["127.0.0.1"])
    for name, rights in (("alice", ["command"]), ("bob", ["observe"]), ("carol", ["command"])):
        issue(path, name)
        grant(path, name, rights)
    init_lab(other)
    issue(other, "mallory")
    endpoint = "tls/" + free_endpoint().removeprefix("tcp/")
    # A lease that outlasts a few requests on a loaded 2-core host: the checks send several
    # in a row and must not see it lapse between two of them.
    config = path / "daemon.toml"
    config.write_text(f'[backend]\nname = "sim"\n[control]\nlease_lapse_ms = {LEASE_LAPSE_MS}\n')
    args = [
        *("--config", str(config)),
        *("--scene", "empty", "--pace", "realtime", "--no-camera"),
        *("--tls", "robot-pc", "--lab", str(path)),
        *("--record-dir", str(tmp_path_factory.mktemp("rec"))),
    ]
    daemon = DaemonProcess(args, endpoint=endpoint, client_tls=_settings(path, "alice"))
    with daemon:
        yield Lab(path, other, endpoint, daemon)


@pytest.fixture
def alice(lab: Lab) -> Iterator[TetherClient]:
    with TetherClient(transport=lab.transport("alice"), name="alice") as client:
        yield client


@pytest.fixture
def carol(lab: Lab) -> Iterator[TetherClient]:
    with TetherClient(transport=lab.transport("carol")) as client:  # named by its certificate
        yield client


def _flood(session: zenoh.Session, prefix: str, who: str) -> int:
    """1,000 twists and 100 service queries that would move the arm if applied; how many
    queries got any answer."""
    for seq in range(1, 1001):
        msg = pb.TwistCommand(seq=seq, twist=[0.05, 0, 0, 0, 0, 0], deadline_ms=100, client=who)
        msg.stamp.FromNanoseconds(time.time_ns())
        session.put(f"{prefix}/cmd/twist", msg.SerializeToString(), encoding=TWIST)
    answered = 0
    requests = [
        ("mode", pb.ModeRequest(mode="twist", client=who)),
        (
            "skill/start",
            pb.SkillStartRequest(
                skill_json='{"type": "move_to_pose", "params": {"offset_m": [0.05, 0, 0]}}',
                client=who,
            ),
        ),
        ("sim/reset", spb.ResetRequest(client=who)),
        ("world/reset", pb.WorldResetRequest(client=who)),
        ("record/start", pb.RecordStartRequest(name="x.mcap", client=who)),
    ]
    for i in range(100):
        service, request = requests[i % len(requests)]
        replies = session.get(
            f"{prefix}/srv/{service}",
            payload=request.SerializeToString(),
            encoding=encoding_of(type(request)),
            timeout=0.5,
        )
        answered += sum(1 for _ in replies)
    return answered


@pytest.mark.parametrize("who", ["nobody", "mallory", "bob"])
def test_an_unauthorised_peer_applies_nothing(lab: Lab, alice: TetherClient, who: str) -> None:
    """No certificate, a certificate of another CA, or a listed identity that may only
    observe: 1,000 twists and 100 queries, 0 applied, the arm within 0.1 mm."""
    before = settle(alice).position_m
    name = {"nobody": None, "mallory": "mallory", "bob": "bob"}[who]
    transport = lab.transport(name, lab.other if who == "mallory" else None)
    with alice.events() as events:
        session = transport.open("client")
        try:
            time.sleep(0.5)
            answered = _flood(session, alice.keys.prefix, who)
        finally:
            session.close()
        time.sleep(0.3)
        seen = events.drain()
    assert answered == 0  # refused by zenoh's access control: never reached the daemon
    assert not [e for e in seen if e.kind in ("MODE_CHANGED", "SKILL_STARTED", "REJECTED")]
    state = alice.state()
    assert state.mode == "hold"
    assert np.linalg.norm(state.position_m - before) < 1e-4


def test_peers_outside_the_lab_cannot_even_connect(lab: Lab) -> None:
    with pytest.raises(DaemonNotFoundError):
        TetherClient(transport=lab.transport(None), connect_timeout_s=1.0)
    with pytest.raises(DaemonNotFoundError):
        TetherClient(transport=lab.transport("mallory", lab.other), connect_timeout_s=1.0)


def test_an_observer_sees_and_may_stop_but_not_move(lab: Lab, alice: TetherClient) -> None:
    with TetherClient(transport=lab.transport("bob"), name="bob") as bob:
        assert bob.state().seq > 0 and bob.info().robot == "panda"
        assert bob.stop_confirmed("bob may always stop") == "hold"
        with pytest.raises(DaemonNotFoundError):  # refused by the access control: no answer
            bob.call("mode", pb.ModeRequest(mode="teach"), pb.ModeReply, timeout_s=1.0)
    assert alice.state().mode == "hold"


def test_the_commanding_identity_moves_the_arm(lab: Lab, alice: TetherClient) -> None:
    start = settle(alice).position_m
    # 30 mm asked for; 5 mm is enough to tell that it moved, on a loaded host too.
    with alice.events() as events:
        sent = stream_twist(alice, [0.0, 0.03, 0.0, 0.0, 0.0, 0.0], seconds=1.0)
        wait_for(lambda: alice.state().mode == "hold", 5.0, "hold after the stream")
        moved = settle(alice).position_m[1] - start[1]
        seen = [(e.kind, e.source, e.message) for e in events.drain()]
    assert moved > 0.005, f"{moved * 1e3:.1f} mm after {sent} twists; events: {seen}"
    with pytest.raises(RequestRejectedError):  # an authorised but bad request: refused, named
        alice.set_mode("flying")


def test_a_real_robot_listens_beyond_loopback_only_with_tls() -> None:
    exposed = TransportConfig(listen=("tcp/0.0.0.0:7447",))
    with pytest.raises(ValueError, match="only with mutual TLS"):
        check_exposure(exposed, real_devices=True)
    check_exposure(exposed, real_devices=False)  # the sim may (a demo on a LAN)
    check_exposure(TransportConfig(listen=("tcp/127.0.0.1:7447",)), real_devices=True)
    tls = TlsSettings(Path("ca.pem"), Path("me.pem"), Path("me.key"))
    mixed = TransportConfig(listen=("tls/0.0.0.0:7447", "tcp/0.0.0.0:7448"), tls=tls)
    with pytest.raises(ValueError, match="tls/ endpoints only"):
        check_exposure(mixed, real_devices=True)


def test_the_command_lease_names_certificates(
    lab: Lab, alice: TetherClient, carol: TetherClient
) -> None:
    """Carol, who may command too, is refused "controlled by alice" while alice holds the
    lease, may stop, and gets control after the release and after a lapse."""
    assert carol.name == "carol"
    check_the_lease(alice, carol)


def test_no_client_speaks_for_another_certificate(
    lab: Lab, alice: TetherClient, carol: TetherClient
) -> None:
    """A client is its certificate: the daemon reads who asks from the key, which only that
    certificate may use, and refuses a message whose client field says otherwise."""
    with TetherClient(transport=lab.transport("carol"), name="alice") as claimed:
        assert claimed.name == "carol"  # with TLS a client is its certificate
    prefix = alice.keys.prefix
    with alice.control():
        # On her own key, carol claiming to be alice: refused, naming her certificate.
        claim = pb.ControlAcquireRequest(client="alice").SerializeToString()
        with pytest.raises(RequestRejectedError, match="names carol"):
            carol.call_raw(
                "control/acquire",
                claim,
                encoding_of(pb.ControlAcquireRequest),
                pb.ControlAcquireReply,
            )
        twist = pb.TwistCommand(seq=1, twist=[0, 0.03, 0, 0, 0, 0], deadline_ms=100, client="alice")
        twist.stamp.FromNanoseconds(time.time_ns() + carol.clock_offset_ns())
        with carol.events() as events:
            refused = put_until_event(
                carol,
                events,
                f"{prefix}/cmd/twist/carol",
                twist.SerializeToString(),
                lambda e: e.kind == "REJECTED" and "names carol" in e.message,
                encoding=TWIST,
            )
        assert refused.details["field"] == "client"
        # On alice's keys: refused by the access control, never reaching the daemon.
        release = pb.ControlReleaseRequest(client="alice")
        replies = carol.session.get(
            f"{prefix}/srv/control/release/alice",
            payload=release.SerializeToString(),
            encoding=encoding_of(pb.ControlReleaseRequest),
            timeout=1.0,
        )
        assert not list(replies)
        assert alice.info().control_holder == "alice"
        assert alice.state().mode == "hold"
