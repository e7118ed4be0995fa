"""``tether demo record`` and ``tether demo show``: a simulated kinesthetic demonstration
as MCAP, reopened with the mcap library and with the learning reader."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from controller.protocol import Keys
from learning.demonstration import color_frames, load_demonstration
from tether.cli import build_parser, main
from tether.commands import demo
from tether.demos.recording import METADATA

SCENE = "chain_lock_3"  # the shortest demonstration
TOPICS = {
    "tether/panda/state": "tether.v1.ArmState",
    "tether/panda/wrench": "tether.v1.Wrench",
    "tether/panda/tf": "foxglove.FrameTransforms",
    "tether/panda/robot_description": "foxglove.SceneUpdate",
    "tether/panda/events": "tether.v1.Event",
    "tether/panda/camera/wrist/color": "foxglove.RawImage",
    "tether/panda/camera/wrist/depth": "foxglove.RawImage",
    "tether/panda/camera/wrist/info": "foxglove.CameraCalibration",
}


@cache
def _record(directory: Path, name: str, seed: int | None) -> Path:
    out = directory / f"{name}.mcap"
    argv = ["demo", "record", "--scene", SCENE, "--teacher", "expert", "--out", str(out)]
    if seed is not None:
        argv += ["--seed", str(seed)]
    assert main(argv) == 0  # 0: the teacher opened it
    return out


@pytest.fixture(scope="module")
def recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("demos")


def test_a_recorded_demo_reopens_with_every_channel_and_its_schema(recordings: Path) -> None:
    path = _record(recordings, "seeded-a", 5)
    with path.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        channels = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        assert {topic: schema.name for topic, schema in channels.items()} == TOPICS
        assert all(schema.encoding == "protobuf" and schema.data for schema in channels.values())
        assert summary.statistics is not None
        counts = {
            summary.channels[i].topic: n
            for i, n in summary.statistics.channel_message_counts.items()
        }
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    assert all(counts[topic] > 0 for topic in TOPICS)
    demo_meta = metadata["tether.demo"]
    assert demo_meta["scene"] == SCENE and demo_meta["teacher"] == "expert"
    assert demo_meta["seed"] == "5" and demo_meta["opened"] == "true"
    assert {"tether_version", "mujoco_version", "python_version"} <= set(demo_meta)
    duration = float(demo_meta["duration_s"])
    assert abs(counts["tether/panda/state"] - 100 * duration) < 0.02 * 100 * duration + 2
    # At most 5 Hz; at fast pace the renderer drops the frames it cannot keep up with.
    assert 2 * duration <= counts["tether/panda/camera/wrist/color"] <= 5 * duration + 2


def test_the_learning_reader_gives_the_ra_l_arrays(recordings: Path) -> None:
    path = _record(recordings, "seeded-a", 5)
    demo_ = load_demonstration(path)
    n = len(demo_)
    assert demo_.positions.shape == (n, 3) and demo_.forces_base.shape == (n, 3)
    assert demo_.rotations.shape == (n, 3, 3)
    assert np.allclose(np.diff(demo_.times_s), 0.01, atol=1e-6)  # 100 Hz
    assert np.linalg.norm(demo_.positions[-1] - demo_.positions[0]) > 0.05  # it moved
    assert np.abs(demo_.forces_base).max() > 1.0  # and met the mechanism
    assert len(demo_.image_times_s) == len(demo_.image_state_index) > 0
    assert np.all(np.abs(demo_.times_s[demo_.image_state_index] - demo_.image_times_s) <= 0.01)
    phases = [e.details.get("phase") for e in demo_.events if e.source == "demonstrator"]
    assert "slide" in phases and "pull" in phases
    _, image = next(color_frames(path))
    assert image.dtype == np.uint8 and image.shape == (240, 320, 3) and image.std() > 5


def test_recording_is_deterministic_with_a_seed_and_varies_without(recordings: Path) -> None:
    a = load_demonstration(_record(recordings, "seeded-a", 5))
    b = load_demonstration(_record(recordings, "seeded-b", 5))
    assert np.array_equal(a.times_s, b.times_s)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.forces_base, b.forces_base)
    c = load_demonstration(_record(recordings, "unseeded", None))
    assert c.metadata["seed"] != "5"  # a fresh seed was drawn, and recorded
    assert len(c) != len(a) or not np.allclose(c.positions, a.positions)


def test_demo_show_plots_position_and_force(
    recordings: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _record(recordings, "seeded-a", 5)
    out = recordings / "plot.png"
    assert main(["demo", "show", str(path), "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert str(out) in capsys.readouterr().out


def test_demo_without_a_subcommand_still_runs_the_main_job() -> None:
    args = build_parser().parse_args(["demo", "--trials", "1"])
    assert args.run is demo.run_augmentation_demo and args.trials == 1
    ral = build_parser().parse_args(["demo", "ral", "--trials", "3", "--teacher", "expert"])
    assert ral.run is demo.run_learning_demo and (ral.trials, ral.teacher) == (3, "expert")
    record = build_parser().parse_args(["demo", "record", "--scene", SCENE, "--out", "x.mcap"])
    assert (
        record.run is not demo.run_learning_demo
        and record.teacher == "expert"
        and record.seed is None
    )


def test_an_unknown_scene_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.mcap"
    assert main(["demo", "record", "--scene", "latch_lock_9", "--out", str(out)]) == 2
    assert "unknown scene 'latch_lock_9'" in capsys.readouterr().err
    assert Keys().state == "tether/panda/state"


def test_a_demonstration_a_safety_stop_ends_is_kept_and_called_failed(tmp_path: Path) -> None:
    # Drawer 1's free start with seed 0 swings the wrist past 95 % of joint 5's speed limit
    # while the person reaches: the arm stops on its brakes and its clock stands still.
    out = tmp_path / "stopped.mcap"
    assert main(["demo", "record", "--grasp", "--scene", "drawer_handle_1", "--seed", "0",
                 "--out", str(out)]) == 1  # fmt: skip
    with out.open("rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    recorded = meta[METADATA]
    assert recorded["stopped"] == "true" and recorded["grasped"] == "false"
