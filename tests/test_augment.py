"""``tether augment``: bad input gets one clear error line and leaves the daemon up (a
demonstration without motion, a cut-off MCAP, a demonstration of another scene), and on
latch lock 1 the augmented policy is written, with its report and Fig. 5, and opens the
lock under ``tether run``."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from controller.client import TetherClient
from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import pose_to_msg
from controller.recording import McapRecorder
from learning.policy import load_policy
from tether.cli import main
from tether.daemon_process import DaemonProcess

PNG = b"\x89PNG\r\n\x1a\n"
STATE = "tether/panda/state"


def write_demo(path: Path, positions: np.ndarray, scene: str, opened: str = "true") -> Path:
    """A demonstration MCAP of end-effector ``positions`` (N, 3) at 100 Hz."""
    meta = {"tether.demo": {"scene": scene, "teacher": "scripted", "seed": "0", "opened": opened}}
    with McapRecorder(path, {STATE: pb.ArmState}, meta) as rec:
        for i, p in enumerate(positions):
            pose = np.eye(4)
            pose[:3, 3] = p
            msg = pb.ArmState(
                header=pb.Header(seq=i + 1, time_s=0.01 * i), ee_pose=pose_to_msg(pose)
            )
            rec.write(STATE, msg, 10_000_000 * i)
    return path


def error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
    assert len(err) == 1, err
    return err[0]


@pytest.fixture(scope="module")
def daemon() -> Iterator[DaemonProcess]:
    process = DaemonProcess(["--scene", "latch_lock_2", "--pace", "fast", "--no-camera"]).start()
    yield process
    process.stop()


def augment_on(daemon: DaemonProcess, demo: Path, out: Path) -> int:
    return main(["augment", "--demo", str(demo), "--out", str(out), "--connect", daemon.endpoint])


def still_up(daemon: DaemonProcess) -> None:
    with TetherClient(transport=daemon.transport) as client:
        state = client.state(timeout_s=5.0)
        assert state.mode in ("hold", "idle") and not state.active_skill


def test_a_demonstration_without_motion_is_refused(
    daemon: DaemonProcess, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rng = np.random.default_rng(0)
    still = np.array([0.6, 0.05, 0.2]) + rng.normal(0, 0.0002, (600, 3))
    demo = write_demo(tmp_path / "still.mcap", still, "latch_lock_2")
    assert augment_on(daemon, demo, tmp_path / "p.json") == 2
    line = error_line(capsys)
    assert line.startswith("tether augment: error: the demonstration never moves"), line
    assert not (tmp_path / "p.json").exists()
    still_up(daemon)


def test_a_cut_off_demonstration_is_named(
    daemon: DaemonProcess, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = np.linspace([0.6, 0.05, 0.2], [0.6, 0.09, 0.2], 400)
    demo = write_demo(tmp_path / "cut.mcap", path, "latch_lock_2")
    demo.write_bytes(demo.read_bytes()[:-100])
    assert augment_on(daemon, demo, tmp_path / "p.json") == 2
    line = error_line(capsys)
    assert line.startswith(f"tether augment: error: {demo} is cut off"), line
    assert line.endswith(f"run `tether record recover {demo}`")
    still_up(daemon)


def test_a_demonstration_of_another_scene_is_refused(
    daemon: DaemonProcess, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = np.linspace([0.6, 0.05, 0.2], [0.6, 0.09, 0.2], 400)
    demo = write_demo(tmp_path / "lock1.mcap", path, "latch_lock_1", opened="false")
    assert augment_on(daemon, demo, tmp_path / "p.json") == 2
    err = capsys.readouterr().err
    assert f"tether augment: warning: {demo} says the mechanism did not open in it" in err
    assert [line for line in err.splitlines() if "error:" in line] == [
        f"tether augment: error: {demo} was recorded on latch_lock_1, the daemon runs "
        "latch_lock_2: load latch_lock_1 there (or record the demonstration on latch_lock_2)"
    ]
    still_up(daemon)


def test_learn_warns_of_a_demonstration_that_did_not_open(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    t = np.linspace(0.0, 1.0, 300)[:, None]
    path = np.array([0.6, 0.05, 0.2]) + t * [0.0, 0.05, 0.0]  # one straight push
    demo = write_demo(tmp_path / "failed.mcap", path, "latch_lock_1", opened="false")
    assert main(["learn", "--demo", str(demo), "--out", str(tmp_path / "p.json")]) == 0
    err = capsys.readouterr().err
    assert f"tether learn: warning: {demo} says the mechanism did not open in it" in err
    opened = write_demo(tmp_path / "opened.mcap", path, "latch_lock_1")
    assert main(["learn", "--demo", str(opened), "--out", str(tmp_path / "q.json")]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.slow
def test_a_taught_demonstration_augments_and_learns_into_policies_that_open_latch_lock_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demo = tmp_path / "demo.mcap"
    argv = ["teach", "--scene", "latch_lock_1", "--teacher", "expert", "--seed", "1"]
    assert main([*argv, "--out", str(demo)]) == 0
    capsys.readouterr()
    out, plot = tmp_path / "policy.json", tmp_path / "aug.png"
    assert (
        main(["augment", "--demo", str(demo), "--out", str(out), "--plot", str(plot), "--json"])
        == 0
    )
    report = json.loads(capsys.readouterr().out)
    # Slide, lift, slot, lower; the lift pushes toward the slot (the paper's m̂₃ for S2).
    assert len(report["segments"]) == 4
    assert report["chosen"][1] == "m̂ₖ₊₁"
    assert report["resets"] == 0
    for segment in report["segments"]:
        outcomes = [h["outcome"] for h in segment["hypotheses"]]
        assert outcomes.count("valid") <= 1 and segment["chosen"]
    assert json.loads((tmp_path / "policy.report.json").read_text())["chosen"] == report["chosen"]
    assert plot.read_bytes()[:8] == PNG
    policy = load_policy(out)
    assert policy.source["method"] == "augmentation" and len(policy.eces) == 4
    assert float(np.asarray(policy.eces[1].force) @ [0.0, 1.0, 0.0]) > 0.9  # toward the slot
    code = main(["run", "--policy", str(out), "--scene", "latch_lock_1", "--seed", "2", "--json"])
    outcome = json.loads(capsys.readouterr().out)
    assert outcome["open"] is True and code == 0, outcome
    # The RA-L extraction from the same taught demonstration opens the demonstrated lock too
    # (it is the other locks it does not carry over to: the augmentation's reason to be).
    learned = tmp_path / "learned.json"
    assert main(["learn", "--demo", str(demo), "--out", str(learned)]) == 0
    capsys.readouterr()
    argv = ["run", "--policy", str(learned), "--scene", "latch_lock_1", "--seed", "2", "--json"]
    code = main(argv)
    outcome = json.loads(capsys.readouterr().out)
    assert outcome["open"] is True and code == 0, outcome
