"""``tether teach``: a person's demonstration through the daemon, step by step (here with
scripted answers on a sim daemon, whose arm nobody pushes), and the simulated teacher."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from controller.client import TetherClient
from controller.recording import read_metadata
from learning.demonstration import load_demonstration
from tether.cli import main
from tether.daemon_process import DaemonProcess
from tether.demos.teach import METADATA, teach


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TetherClient]:
    folder = tmp_path_factory.mktemp("daemon-recordings")
    args = ["--scene", "latch_lock_1", "--camera-hz", "5", "--record-dir", str(folder)]
    with DaemonProcess(args) as daemon, TetherClient(transport=daemon.transport) as client:
        yield client


def test_a_person_is_walked_through_and_the_file_comes_back(
    robot: TetherClient, tmp_path: Path
) -> None:
    asked: list[tuple[str, float | None]] = []
    modes: list[str] = []

    def ask(prompt: str, timeout_s: float | None) -> str | None:
        asked.append((prompt, timeout_s))
        modes.append(robot.state().mode)
        if timeout_s is not None:
            time.sleep(0.5)  # demonstrating
        return "n" if "open?" in prompt else ""

    said: list[str] = []
    out = tmp_path / "taught" / "demo.mcap"
    summary = teach(robot, out, ask, said.append, max_duration_s=3.0, mechanism="latch_lock_1")
    assert [p for p, _ in asked][-1].startswith("Did the mechanism open?")
    assert modes[:2] == ["teach", "teach"]  # guiding to the handle, then demonstrating
    assert asked[1][1] == 3.0  # the recording stops by itself at the most
    assert "step by step" in said[0] and "F/T sensor is tared" in said[0]
    assert robot.state().mode == "hold"
    assert summary.path == out and out.is_file() and not summary.opened
    meta = read_metadata(out)[METADATA]
    assert meta["teacher"] == "person" and meta["opened"] == "false"
    assert meta["scene"] == "latch_lock_1" and float(meta["state_rate_hz"]) == 1000.0
    demo = load_demonstration(out)
    assert len(demo) > 100 and demo.metadata["teacher"] == "person"


def test_the_recording_stops_by_itself_after_the_longest_time(
    robot: TetherClient, tmp_path: Path
) -> None:
    def ask(prompt: str, timeout_s: float | None) -> str | None:
        if "open?" in prompt:
            return "maybe" if not answers else answers.pop()
        return None if timeout_s is not None else ""  # nobody presses Enter in time

    answers = ["y"]
    said: list[str] = []
    summary = teach(robot, tmp_path / "d.mcap", ask, said.append, 1.0, grasp=False)
    assert summary.opened  # "maybe" was asked again
    assert any("1 s are up" in line for line in said)


def test_teach_checks_its_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["teach", "--out", "x.txt"]) == 2
    assert "must end in .mcap" in capsys.readouterr().err
    assert main(["teach", "--out", "x.mcap", "--scene", "latch_lock_1"]) == 2
    assert "go with --teacher" in capsys.readouterr().err
    assert main(["teach", "--out", "x.mcap", "--teacher", "expert"]) == 2
    assert "--scene: required" in capsys.readouterr().err
