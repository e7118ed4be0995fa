"""Bad input files get one error line that names the file and what is wrong, and a non-zero
exit, never a traceback: ``tether learn`` on a cut-off or non-MCAP demonstration, ``tether
run`` on a policy with an unknown key, a wrong type or no JSON at all (checked before any
daemon starts)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from controller.protocol import tether_pb2 as pb
from controller.recording import McapRecorder
from learning.ece import Ece
from learning.policy import Policy
from tether import daemon_process
from tether.cli import main


def error_line(capsys: pytest.CaptureFixture[str]) -> str:
    """The one line on stderr."""
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    return err.strip()


def test_learn_names_a_cut_off_demonstration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demo = tmp_path / "demo.mcap"
    with McapRecorder(demo, {"tether/panda/state": pb.ArmState}) as rec:
        for i in range(200):
            rec.write("tether/panda/state", pb.ArmState(q=[float(i)] * 7), i)
    demo.write_bytes(demo.read_bytes()[:-100])  # the summary and footer are gone
    assert main(["learn", "--demo", str(demo), "--out", str(tmp_path / "p.json")]) == 2
    line = error_line(capsys)
    assert line.startswith(f"tether learn: error: {demo} is cut off")
    assert line.endswith(f"run `tether record recover {demo}`")
    assert not (tmp_path / "p.json").exists()


def test_learn_names_a_file_that_is_not_mcap(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("these are not the recordings you are looking for\n")
    assert main(["learn", "--demo", str(notes), "--out", str(tmp_path / "p.json")]) == 2
    assert error_line(capsys) == (
        f"tether learn: error: {notes} is not an MCAP file "
        "(it does not start with the MCAP magic bytes)"
    )


def policy_doc() -> dict[str, Any]:
    return Policy([Ece(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0]))]).to_json()


@pytest.fixture
def no_daemon(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bad policy must be refused before a daemon is started."""

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("tether run started a daemon for a bad policy")

    monkeypatch.setattr(daemon_process, "DaemonProcess", refuse)


def run_policy(path: Path) -> int:
    return main(["run", "--policy", str(path), "--scene", "latch_lock_1"])


@pytest.mark.usefixtures("no_daemon")
def test_run_rejects_an_unknown_key_and_lists_the_valid_ones(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "policy.json"
    path.write_text(json.dumps({**policy_doc(), "gain": {"K_m": 300.0}}))  # not "gains"
    assert run_policy(path) == 2
    assert error_line(capsys) == (
        f"tether run: error: {path}: gain: unknown key; "
        "valid: eces, format, gains, pfo, skill, source, version"
    )


@pytest.mark.usefixtures("no_daemon")
@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("gains", "fast", "gains: expected an object"),
        ("eces", {"motion": [1, 0, 0]}, "eces: expected a non-empty list"),
        ("version", "1", "version: expected 1, got '1'"),
        ("source", [], "source: expected an object"),
    ],
)
def test_run_names_the_file_and_the_field_of_a_wrong_type(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], key: str, value: Any, expected: str
) -> None:
    path = tmp_path / "policy.json"
    path.write_text(json.dumps({**policy_doc(), key: value}))
    assert run_policy(path) == 2
    assert error_line(capsys) == f"tether run: error: {path}: {expected}"


@pytest.mark.usefixtures("no_daemon")
@pytest.mark.parametrize("content", [b"{not json", b"\xff\xfe\x00binary"])
def test_run_names_a_policy_file_that_is_not_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes
) -> None:
    path = tmp_path / "policy.json"
    path.write_bytes(content)
    assert run_policy(path) == 2
    assert error_line(capsys).startswith(f"tether run: error: {path}: not JSON (")
