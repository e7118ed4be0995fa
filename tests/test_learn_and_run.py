"""The RA-L commands end to end: ``tether demo record`` a forceful demonstration,
``tether learn`` it into a policy (with the Fig. 3 plot), and ``tether run`` it through a
daemon on the same lock (with the Fig. 6 particle plot)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from learning.policy import load_policy
from tether.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


def record_and_learn(directory: Path, scene: str, *learn_args: str) -> Path:
    """``tether demo record`` a forceful seeded demonstration on ``scene``, then ``tether
    learn`` it (with ``learn_args``); the policy's path."""
    demo = directory / "demo.mcap"
    argv = ["demo", "record", "--scene", scene, "--teacher", "forceful"]
    assert main([*argv, "--seed", "0", "--out", str(demo)]) == 0
    out = directory / "policy.json"
    assert main(["learn", "--demo", str(demo), "--out", str(out), *learn_args]) == 0
    return out


@pytest.fixture(scope="module")
def policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("ral")
    plot = directory / "segments.png"
    out = record_and_learn(directory, "latch_lock_1", "--plot", str(plot))
    assert plot.read_bytes()[:8] == PNG
    return out


def test_learn_writes_a_hybrid_automaton_of_the_latch_lock(policy: Path) -> None:
    learned = load_policy(policy)
    # Slide, lift, pass the slot, lower: at least three constraint changes.
    assert 3 <= len(learned.eces) <= 8
    assert learned.source["scene"] == "latch_lock_1"
    assert all(abs(sum(v * v for v in ece.motion) - 1.0) < 1e-6 for ece in learned.eces)


def test_run_opens_the_demonstrated_lock_and_plots_the_particles(
    policy: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plot = tmp_path / "particles.png"
    argv = ["run", "--policy", str(policy), "--scene", "latch_lock_1", "--seed", "1"]
    code = main([*argv, "--json", "--plot-particles", str(plot)])
    outcome = json.loads(capsys.readouterr().out)
    assert outcome["open"] is True and code == 0, outcome
    assert outcome["status"] == "done" and len(outcome["events"]) >= 3
    assert "snapshots" not in outcome
    assert plot.read_bytes()[:8] == PNG and plot.stat().st_size > 10_000


def test_run_rejects_a_broken_policy_file_before_starting(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "tether.policy", "eces": [')
    assert main(["run", "--policy", str(broken)]) == 2
    assert "broken.json" in capsys.readouterr().err


@pytest.fixture(scope="module")
def cabinet_policy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return record_and_learn(tmp_path_factory.mktemp("cabinet"), "cabinet_handle_drawer")


def test_the_handle_drawer_demo_learns_the_paper_s_two_ecs(cabinet_policy: Path) -> None:
    """RA-L Sec. VII-E: turn the handle (pulling, so the drawer giving way ends it by
    breaking contact), then pull the drawer out."""
    eces = load_policy(cabinet_policy).eces
    assert [ece.end for ece in eces] == ["breaking", "making"]
    turn, pull = (np.asarray(ece.motion) for ece in eces)
    assert turn[2] < -0.8  # the lever goes down
    assert pull[0] < -0.9  # the drawer comes toward the robot (base -x)
    assert float(np.asarray(eces[0].force) @ pull) > 0.9  # the turn pulls where the drawer goes


def test_the_handle_drawer_policy_opens_the_cabinet_door(
    cabinet_policy: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--policy", str(cabinet_policy), "--scene", "cabinet_door", "--seed", "3"]
    # The experiments' force limit (experiments/ral_worker.py says why not the daemon's 40 N):
    # a trial that a safety stop ends fails, whatever state it left the door in.
    code = main([*argv, "--json", "--max-force-n", "60"])
    outcome = json.loads(capsys.readouterr().out)
    assert outcome["open"] is True and code == 0, outcome
