"""The daemon with the franka backend, against franky-sim: ``tether controller --config
robot.toml`` connects, reads state, holds, moves 5 cm with a twist stream, opens and closes the
gripper, and reports its loop statistics. A client drives it over zenoh, as a user would."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.real import standins

pytest.importorskip("zenoh", reason="eclipse-zenoh not installed")
try:
    from controller.client import TetherClient
    from tests.integration.conftest import servo_to, settle, wait_for
    from tether.cli import main
    from tether.daemon_process import DaemonProcess
except ImportError as exc:  # the daemon lives in another part of the tree
    pytest.skip(f"the daemon is not available here ({exc})", allow_module_level=True)

#: A franky-sim of this module's own: the daemon holds its connection for the whole module.
HOST = "127.0.0.16"


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    try:
        sim = standins.FrankySim(HOST)
    except standins.StandinUnavailableError as exc:
        pytest.skip(str(exc))
    config = tmp_path_factory.mktemp("rig") / "robot.toml"
    config.write_text(
        f'robot = "panda"\n[arm]\nbackend = "franka"\nrobot_ip = "{HOST}"\nrealtime = "ignore"\n'
        f'[gripper]\nbackend = "franka"\nrobot_ip = "{HOST}"\n'
    )
    process = DaemonProcess(["--config", str(config), "--no-camera"])
    try:
        yield process.start(timeout_s=90.0)
    finally:
        process.stop()
        sim.stop()


@pytest.fixture(scope="module")
def robot(daemon: Any) -> Iterator[Any]:
    with TetherClient(transport=daemon.transport, name="pytest-real") as client:
        yield client


def test_the_daemon_connects_and_reports_the_franka_backends(robot: Any) -> None:
    info = robot.info()
    assert info.backends["arm"] == "franka" and info.backends["gripper"] == "franka"
    assert "sim/reset" not in info.services and not info.backend_info  # no sim words here
    state = robot.state()
    assert state.q.shape == (7,) and np.isfinite(state.q).all()


def test_the_daemon_holds_the_robot(robot: Any) -> None:
    robot.set_mode("hold")
    wait_for(lambda: robot.state().mode == "hold", 5.0, "hold")
    start = settle(robot).position_m.copy()
    time.sleep(1.0)
    assert np.linalg.norm(robot.state().position_m - start) < 0.002


def test_a_twist_stream_moves_the_end_effector_5_cm(robot: Any) -> None:
    robot.set_mode("hold")
    start = settle(robot).position_m.copy()
    goal = start + np.array([0.0, 0.05, 0.0])
    servo_to(robot, goal, 3e-4, 15.0)
    wait_for(lambda: robot.state().mode == "hold", 5.0, "hold after the stream")
    final = settle(robot).position_m
    assert np.linalg.norm(final - goal) < 0.003


def test_the_daemon_opens_and_closes_the_gripper(robot: Any) -> None:
    assert robot.gripper_move(0.07, 0.1)
    wait_for(lambda: abs(robot.state().gripper_width_m - 0.07) < 0.003, 5.0, "open")
    assert robot.gripper_move(0.01, 0.1)
    wait_for(lambda: abs(robot.state().gripper_width_m - 0.01) < 0.003, 5.0, "closed")


def test_the_daemon_reports_its_loop_statistics(robot: Any) -> None:
    stats = robot.stats()  # the loop's own timing, as the daemon reports it
    assert stats.ticks > 0 and stats.paced
    assert stats.period_us.HasField("p99") and stats.period_us.p99 > 0


#: A policy learned (``tether learn``) from the seeded forceful sim demonstration on
#: latch_lock_1: `tether demo record --scene latch_lock_1 --teacher forceful --seed 0`.
SIM_POLICY = Path(__file__).parent / "data" / "latch_lock_1_policy.json"


def test_a_policy_from_sim_runs_on_the_robot_and_reports_its_own_outcome(
    robot: Any, daemon: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    """``tether run --connect`` to a real robot's daemon: the ECEs run on the arm (franky-sim
    has no mechanism, so the skill ends by its own events or its timeout), the outcome is
    the skill's, and no sim service is ever asked for (the daemon has none to answer)."""
    robot.set_mode("hold")
    with robot.events() as events:
        code = main(
            [
                *("run", "--policy", str(SIM_POLICY), "--connect", daemon.endpoint),
                *("--json", "--skill-timeout-s", "8", "--timeout-s", "120"),
            ]
        )
        seen = events.drain()
    printed = capsys.readouterr()
    assert printed.out, printed.err
    outcome = json.loads(printed.out)
    assert outcome["status"] in ("done", "failed") and "open" not in outcome
    assert code == (0 if outcome["status"] == "done" else 1)
    assert outcome["succeeded"] is (outcome["status"] == "done")
    started = [e for e in seen if e.kind == "SKILL_STARTED"]
    assert started and started[0].details["type"] == "hybrid_automaton"
    assert not [e for e in seen if e.kind == "REJECTED"]  # nothing it asked was refused


@pytest.mark.parametrize("processes", ["one", "split"])
def test_a_robot_toml_arm_is_not_exposed_without_tls(
    processes: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The exposure check knows the arm of the robot.toml before anything opens, the loop
    process too: no robot (none at this address) is ever reached."""
    config = tmp_path / "robot.toml"
    config.write_text('robot = "panda"\n[arm]\nbackend = "franka"\nrobot_ip = "127.0.0.99"\n')
    argv = ["controller", "--config", str(config), "--no-camera", "--processes", processes]
    assert main([*argv, "--listen", "tcp/0.0.0.0:17447"]) != 0
    assert "only with mutual TLS" in capsys.readouterr().err
