"""The daemon with its loop in a process of its own (``--processes split``): the client sees
the same daemon, the loop process loads no wire library, and when either process is killed
the arm holds or its controller is gone, and the client is told."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

from controller.client import ClientError, RequestRejectedError, TetherClient
from controller.ipc.ring import NAME_PREFIX
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import encoding_of
from controller.recording import read_messages
from controller.streams import Stream
from learning.demonstration import load_demonstration
from sim.plugin.client import SimClient
from tests.integration.conftest import PROCESSES, servo_to, settle, wait_event, wait_for
from tests.integration.test_crash import alive, children
from tether.daemon_process import DaemonProcess
from tether.demos.record import DAEMON_ARGS as DEMO_ARGS
from tether.demos.record import DemoSummary, record_demo

SPLIT_ARGS = ["--backend", "sim", "--scene", "empty", "--pace", "realtime", "--camera-hz", "5"]
SPLIT_ARGS += ["--processes", "split"]
#: The shortest demonstration.
DEMO_SCENE = "chain_lock_3"


def loop_process(daemon: DaemonProcess) -> tuple[int, int]:
    """(pid, start time) of the daemon's loop process."""
    found = [c for c in children(daemon.pid) if "loop_process" in _cmdline(c[0])]
    assert len(found) == 1, f"one loop process, not {found}"
    return found[0]


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.fixture(scope="module")
def split(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[DaemonProcess]:
    """The package's daemon where it is split (the default), else one of this module's: a
    second daemon beside the first would share a 2-core host's cores with it."""
    if PROCESSES == "split":
        yield request.getfixturevalue("daemon")
        return
    folder = tmp_path_factory.mktemp("split")
    process = DaemonProcess([*SPLIT_ARGS, "--record-dir", str(folder)]).start()
    yield process
    process.stop()


@pytest.fixture(scope="module")
def client(split: DaemonProcess) -> Iterator[TetherClient]:
    with TetherClient(transport=split.transport, name="split-test") as c:
        yield c


def test_the_loop_process_maps_no_zenoh_nor_protobuf(split: DaemonProcess) -> None:
    pid, _ = loop_process(split)
    maps = Path(f"/proc/{pid}/maps").read_text()
    assert "zenoh" not in maps and "_upb" not in maps and "protobuf" not in maps
    own = Path(f"/proc/{split.pid}/maps").read_text()
    assert "zenoh" in own  # the I/O process has them: the check can see them


def test_state_streams_at_1_khz_and_a_twist_stream_moves_the_arm(client: TetherClient) -> None:
    with client.subscribe_state(capacity=5000) as states:
        time.sleep(1.0)
        received = states.drain()
    # One state per ms of device time (a loaded host slows the sim's clock, not the rate
    # per tick), numbered without a gap from the loop's records; zenoh may drop a few under
    # load (the state topic drops rather than blocks, as with the loop in one process).
    span_ms = (received[-1].time_s - received[0].time_s) * 1e3
    assert span_ms > 100 and len(received) >= 0.9 * (span_ms + 1)
    seqs = [s.seq for s in received]
    assert seqs == sorted(seqs) and len(seqs) >= 0.9 * (seqs[-1] - seqs[0] + 1)
    start = settle(client).position_m.copy()
    goal = start + np.array([0.0, 0.03, 0.0])
    servo_to(client, goal, 5e-4, 10.0)
    wait_for(lambda: client.state().mode == "hold", 5.0, "hold after the stream")
    assert np.linalg.norm(settle(client).position_m - goal) < 0.002


def test_a_skill_runs_and_reports_in_the_loop_process(client: TetherClient) -> None:
    start = settle(client).position_m.copy()
    result = client.run_skill(
        {
            "type": "move_to_pose",
            "params": {"offset_m": [0.0, 0.0, -0.02], "max_speed_m_per_s": 0.1},
        },
        timeout_s=10.0,
    )
    assert result.status == "done"
    assert result.result["final_position_error_m"] < 0.002
    assert np.allclose(
        result.result["target_position_m"], start + np.array([0.0, 0.0, -0.02]), atol=1e-4
    )
    with pytest.raises(RequestRejectedError) as refused:
        client.start_skill({"type": "no_such_skill"})
    assert refused.value.field == "skill.type" and "unknown skill" in refused.value.error


def test_a_garbled_twist_is_rejected_by_name_and_the_loop_ticks_on(
    client: TetherClient,
) -> None:
    with client.events() as events:
        encoding = encoding_of(pb.TwistCommand)
        client.session.put(client.keys.cmd_twist, b"\xff\x00garbage", encoding=encoding)
        event = wait_event(events, lambda e: e.kind == "REJECTED" and e.source == "cmd/twist")
    assert event.details["field"] == "payload"
    before = client.stats().ticks
    time.sleep(0.2)
    assert client.stats().ticks > before


def test_stats_part_a_twist_s_latency_into_its_arrival_and_the_rest(
    client: TetherClient,
) -> None:
    settle(client)
    client.stats(reset=True)
    with client.twist_streamer() as twists:
        for _ in range(50):
            twists.send([0.0] * 6)
            time.sleep(0.004)
    time.sleep(0.1)
    stats = client.stats()
    arrival, applied = stats.command_arrival_us, stats.command_latency_us
    assert arrival.count == 50  # each twist, as the I/O process took it off zenoh
    assert 0 < arrival.p50 < applied.p50  # then the wait for the tick, and the tick's work


def test_a_recording_holds_state_events_and_the_commands(
    client: TetherClient, split: DaemonProcess, tmp_path: Path
) -> None:
    client.start_recording("split.mcap", ["state", "events", "cmd/twist"])
    servo_to(client, settle(client).position_m + np.array([0.01, 0.0, 0.0]), 1e-3, 5.0)
    summary = client.stop_recording("split.mcap")
    assert summary.counts["tether/panda/state"] > 100
    assert summary.counts["tether/panda/cmd/twist"] > 10
    assert summary.dropped == 0


def test_the_sims_services_go_through_the_loop_process(client: TetherClient) -> None:
    sim = SimClient(client)
    info = client.info()
    assert info.backends["arm"] == "sim" and "sim/demonstrate" in info.services
    reply = sim.reset(seed=1)
    assert reply.scene == "empty" and client.state().seq > reply.state_seq
    truth = sim.ground_truth()
    assert truth.scene == "empty" and truth.time_s >= 0.0
    with pytest.raises(RequestRejectedError, match="no mechanism") as refused:
        sim.reset(start="free")  # the empty scene has no mechanism to start free of
    assert refused.value.field == "start"
    image = sim.snapshot(64, 48)
    assert image.shape == (48, 64, 3) and image.std() > 0
    look = sim.appearance(seed=3, randomize=True)
    assert look.randomized and client.state().seq > look.state_seq
    sim.appearance(randomize=False, distractors=0)  # the scene's own look back
    wait_for(lambda: client.state().mode == "hold", 5.0, "hold after the reloads")


def test_a_seeded_demonstration_records_the_same_states_as_in_one_process(
    tmp_path: Path,
) -> None:
    """The sim's scene load and demonstration through the loop process: the recording
    begins with the reset scene, as in one process, so a seeded one holds the very same
    states (bit for bit) and the same events at the same device times, however the host's
    load delays the loop process' events pipe."""
    one, split = (_record_demo(tmp_path, processes) for processes in ("one", "split"))
    assert one.opened and split.opened
    a, b = load_demonstration(one.path), load_demonstration(split.path)
    assert np.array_equal(a.times_s, b.times_s) and a.times_s[0] == pytest.approx(0.01)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.forces_base, b.forces_base)
    listed = {name: _events(s.path) for name, s in (("one", one), ("split", split))}
    # The recorder's own word comes from the I/O side, at the newest state it published.
    told = {name: [e for e in got if e[1] != "recorder"] for name, got in listed.items()}
    if told["one"] != told["split"]:
        pytest.fail(  # in full: an assertion's message would be cut short
            "the recordings' events differ:\n"
            + "\n".join(f"{name}: {e}" for name, got in listed.items() for e in got)
        )
    assert [e[1] for e in listed["split"]].count("recorder") == 1
    # Teach mode began with the reset world, before its first recorded state.
    teach = [e[0] for e in told["one"] if e[1:] == ("mode", "hold -> teach (requested)")]
    assert len(teach) == 1 and teach[0] < a.times_s[0]


def _record_demo(tmp_path: Path, processes: str) -> DemoSummary:
    """The seeded demonstration of ``DEMO_SCENE``, recorded by a daemon of ``processes``."""
    args = [*DEMO_ARGS, "--processes", processes, "--camera-hz", "5"]
    with DaemonProcess([*args, "--record-dir", str(tmp_path / processes)]) as daemon:
        with TetherClient(transport=daemon.transport, name=f"{processes}-demo") as c:
            return record_demo(DEMO_SCENE, "expert", tmp_path / f"{processes}.mcap", 5, client=c)


def _events(path: Path) -> list[tuple[float, str, str]]:
    """(log time [s], source, message) of each event recorded at ``path``."""
    return [
        (m.log_time_ns * 1e-9, m.message.source, m.message.message)
        for m in read_messages(path, ["tether/panda/events"])
    ]


def test_a_world_reset_and_a_tare_go_through_the_loop_process(client: TetherClient) -> None:
    servo_to(client, settle(client).position_m + np.array([0.0, 0.0, 0.02]), 1e-3, 5.0)
    moved = client.state().position_m.copy()
    reply = client.reset_world("test")
    assert reply.how.startswith("the sim reset") and reply.state_seq > 0
    first = client.state()  # after the reset's last old state: the world as it started
    assert first.seq > reply.state_seq
    assert np.linalg.norm(first.position_m - moved) > 0.005  # back at the scene's start
    tare = client.bias_ft(50)
    assert tare.samples == 50 and abs(tare.force.z) < 1.0


def test_the_gripper_moves_and_its_state_streams(client: TetherClient) -> None:
    with Stream(client.session, f"{client.keys.prefix}/gripper", _gripper, 100) as states:
        reply = client.gripper(pb.GripperRequest(action="move", width_m=0.03, speed_m_per_s=0.1))
        assert reply.ok and abs(reply.width_m - 0.03) < 0.003
        wait_for(lambda: len(states.drain()) > 0, 5.0, "a gripper state")
    wait_for(lambda: abs(client.state().gripper_width_m - 0.03) < 0.003, 5.0, "width in state")
    assert client.gripper_move(0.08, 0.1)
    with pytest.raises(RequestRejectedError) as refused:
        client.gripper_move(0.5)
    assert refused.value.field == "width_m"


def _gripper(data: bytes, received_ns: int) -> pb.GripperState:
    return pb.GripperState.FromString(data)


def test_the_camera_streams_from_its_renderer_through_the_frame_ring(client: TetherClient) -> None:
    key = f"{client.keys.prefix}/camera/wrist/color"
    with Stream(client.session, key, lambda data, ns: RawImage.FromString(data), 20) as frames:
        wait_for(lambda: len(frames.drain()) >= 1, 10.0, "a first frame")
        time.sleep(1.0)
        got = frames.drain()
    assert 3 <= len(got) <= 7  # 5 Hz
    assert (got[-1].width, got[-1].height, got[-1].encoding) == (320, 240, "rgb8")
    assert client.info().camera_started


MOCK_SPLIT_ARGS = ["--backend", "mock", "--processes", "split"]


def test_a_real_kind_of_camera_streams_from_a_process_of_its_own() -> None:
    # The mock camera, as a RealSense would be, is built again in a capture process.
    daemon = DaemonProcess(MOCK_SPLIT_ARGS).start()
    try:
        with TetherClient(transport=daemon.transport, name="capture") as client:
            key = f"{client.keys.prefix}/camera/wrist/depth"
            with Stream(client.session, key, lambda d, ns: RawImage.FromString(d), 8) as frames:
                wait_for(lambda: len(frames.drain()) >= 1, 10.0, "a first frame")
                time.sleep(0.5)
                got = frames.drain()
            assert len(got) >= 5  # 30 Hz
            depth = np.frombuffer(got[-1].data, np.uint16)
            assert depth.size == got[-1].width * got[-1].height and (depth == 500).all()
            assert client.info().camera_started  # the mock's wall is 0.5 m away
            capture = [c for c in children(loop_process(daemon)[0]) if _capture(c[0])]
            assert len(capture) == 1, "one capture process, the loop process' child"
    finally:
        daemon.stop()


def _capture(pid: int) -> bool:
    """Whether ``pid`` is the camera's process, a renderer or a capture process (a spawned
    one: not the loop's)."""
    return "spawn_main" in _cmdline(pid)


def test_killing_the_loop_process_stops_the_daemon_with_an_event_saying_so() -> None:
    daemon = DaemonProcess(SPLIT_ARGS).start()
    try:
        with TetherClient(transport=daemon.transport, name="kill-loop") as client:
            loop = loop_process(daemon)
            wait_for(lambda: len(children(loop[0])) >= 1, 30.0, "the render worker")
            renderers = children(loop[0])
            with client.events() as events:
                os.kill(loop[0], signal.SIGKILL)
                event = wait_event(events, lambda e: e.kind == "SAFETY_STOP", timeout_s=5.0)
            assert event.details["condition"] == "process_died"
            assert event.details["process"] == "loop" and "SIGKILL" in event.message
            assert daemon.process is not None
            assert daemon.process.wait(10.0) != 0  # the daemon exits, and says it failed
            wait_for(lambda: not any(alive(r) for r in renderers), 10.0, "the renderer to exit")
    finally:
        daemon.stop()


def _rings_in_shm() -> set[str]:
    return {name for name in os.listdir("/dev/shm") if name.startswith(NAME_PREFIX)}


@pytest.mark.parametrize("with_helpers", [False, True], ids=["alone", "with-its-helpers"])
def test_killing_the_io_process_makes_the_loop_hold_end_control_and_exit(
    with_helpers: bool,
) -> None:
    before = _rings_in_shm()
    daemon = DaemonProcess(SPLIT_ARGS).start()
    try:
        with TetherClient(transport=daemon.transport, name="kill-io") as client:
            loop = loop_process(daemon)
            assert client.state().mode == "hold"
            assert _rings_in_shm() - before  # the I/O process made the rings
            # With its helpers (multiprocessing's resource tracker), as a killed process
            # group or an OOM kill of the cgroup would take them: then nothing it started
            # removes the rings, and the loop process must.
            helpers = [c for c in children(daemon.pid) if c[0] != loop[0]] if with_helpers else []
            for pid in [daemon.pid, *(c[0] for c in helpers)]:
                os.kill(pid, signal.SIGKILL)
            # The loop holds for its shutdown ticks, ends control and exits on its own.
            wait_for(lambda: not alive(loop), 10.0, "the loop process to exit")
            with pytest.raises(ClientError):
                client.info()
            wait_for(lambda: not _rings_in_shm() - before, 5.0, "the rings to be removed")
    finally:
        daemon.stop()


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (SPLIT_ARGS, ["renderer died"]),  # the sim camera's renderer
        (MOCK_SPLIT_ARGS, ["camera stopped", "SIGKILL"]),  # a capture process
    ],
    ids=["renderer", "capture"],
)
def test_killing_the_camera_s_process_is_reported_and_the_arm_holds_on(
    args: list[str], said: list[str]
) -> None:
    daemon = DaemonProcess(args).start()
    try:
        with TetherClient(transport=daemon.transport, name="kill-camera") as client:
            loop = loop_process(daemon)
            key = f"{client.keys.prefix}/camera/wrist/color"
            with Stream(client.session, key, lambda data, ns: data, 4) as frames:
                wait_for(lambda: len(frames.drain()) >= 1, 30.0, "the camera streaming")
            camera = next(c for c in children(loop[0]) if _capture(c[0]))
            with client.events() as events:
                os.kill(camera[0], signal.SIGKILL)
                event = wait_event(events, lambda e: e.source == "camera", timeout_s=10.0)
            assert all(words in event.message for words in said), event.message
            before = client.state()
            time.sleep(0.5)
            after = client.state()
            assert after.mode == "hold" and after.time_s > before.time_s  # it ticks on
            assert alive(loop)
    finally:
        daemon.stop()
