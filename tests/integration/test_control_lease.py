"""The command lease on the loopback daemon, where a client's name is its own claim
(docs/security.md): a second client is refused while another holds the lease, may always
stop, and gets control after a release and after a lapse."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from controller.client import RequestRejectedError, TetherClient
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import encoding_of
from sim.plugin.client import SimClient
from tests.integration.lease_checks import check_the_lease, refused_by
from tether.daemon_process import DaemonProcess


@pytest.fixture
def second(daemon: DaemonProcess) -> Iterator[TetherClient]:
    with TetherClient(transport=daemon.transport, name="second") as client:
        yield client


def test_a_second_client_is_refused_while_the_lease_is_held(
    robot: TetherClient, second: TetherClient
) -> None:
    check_the_lease(robot, second)


def test_without_the_lease_a_live_stream_still_belongs_to_its_streamer(
    robot: TetherClient, second: TetherClient
) -> None:
    """Nobody acquired: commands work as before, and a client may not take the lease from
    under another one's live twist stream."""
    with robot.twist_streamer() as streamer:
        streamer.send([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        streamer.send([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        refused = refused_by(second.acquire_control, robot.name)
        assert "twist stream" in refused.error
    assert second.stop_confirmed() == "hold"  # the stream is over
    assert second.acquire_control().holder == "second"
    assert second.release_control()


@pytest.mark.parametrize(
    ("payload", "field"),
    [(b"", "client"), (b"\x00\xff garbage", ""), (b"\x7a\x03a b", "client")],
)
def test_a_malformed_acquire_is_refused_and_nothing_held(
    robot: TetherClient, payload: bytes, field: str
) -> None:
    """No client name, bytes that are no message, a name that is not one: refused, named,
    and nobody holds the lease; the daemon answers on."""
    with pytest.raises(RequestRejectedError) as refused:
        robot.call_raw(
            "control/acquire",
            payload,
            encoding_of(pb.ControlAcquireRequest),
            pb.ControlAcquireReply,
        )
    assert refused.value.field == field if field else refused.value.field, refused.value
    assert robot.info().control_holder == ""


def test_a_world_reset_by_another_client_is_refused_while_the_lease_is_held(
    robot: TetherClient, second: TetherClient
) -> None:
    """A sim reset or scene load moves the arm as surely as a twist: the plug-in's services
    and the daemon's own world reset are refused for anyone but the holder."""
    other_sim = SimClient(second)
    with robot.control():
        refused_by(other_sim.reset, robot.name)
        refused_by(lambda: other_sim.load_scene("empty"), robot.name)
        refused_by(lambda: second.reset_world("not mine"), robot.name)
        assert other_sim.ground_truth() is not None  # reading is not commanding
        SimClient(robot).reset()  # the holder may
    other_sim.reset()  # released: anyone may again
