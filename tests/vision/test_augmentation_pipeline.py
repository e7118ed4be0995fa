"""Visual augmentation end to end, through the daemon as a user runs it: a grasp
demonstration recorded (``tether demo record --grasp``), read back, and a few labelled views
collected in the cone with the scene's look randomized (``tether vision collect``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from sim.backends.arm import SimArm
from tests.vision.demo_setup import SCENE, SEED
from tether.commands.vision_collect import run_collect
from vision.dataset import read_dataset
from vision.grasp_demo import load_grasp_demonstration


def _args(**given: object) -> argparse.Namespace:
    defaults: dict[str, object] = {
        "images": 6,
        "seed": 0,
        "scene": None,
        "randomize": False,
        "distractors": 2,
        "parts": [],
        "appearance_every": 3,
        "roll_deg": 90.0,
        "half_angle_deg": 25.0,
        "from_demo": False,
        "overwrite": False,
        "connect": None,
        "json": True,
        "tls": False,
        "tls_ca": None,
        "tls_cert": None,
        "tls_key": None,
    }
    return argparse.Namespace(**(defaults | given))


def test_a_grasp_demonstration_holds_the_grasp_pose_and_about_fifty_approach_images(
    grasp_demo: Path,
) -> None:
    demo = load_grasp_demonstration(grasp_demo)
    assert demo.metadata["task"] == "grasp"
    assert 35 <= len(demo.frames) <= 80
    # The pose at which the fingers closed is the knob's grasp, to a few millimetres (the
    # sim's grasp site, read here by the test only: the reader never sees it).
    with SimArm(world="grasp-check", scene=SCENE, pace="fast", seed=SEED) as arm:
        arm.reset_simulation(SEED)
        grasp_site = arm.world.data.site_xpos[arm.world.model.site("ee").id].copy()
    assert np.linalg.norm(demo.base_T_tcp_grasp[:3, 3] - grasp_site) < 0.005
    assert 0.005 < demo.grasp_width_m < 0.03  # closed on a 20 mm knob, not on nothing
    # The camera approached: its first view is 20-50 cm from the grasp point, its last close.
    first = np.linalg.norm(demo.frames[0].base_T_camera[:3, 3] - grasp_site)
    last = np.linalg.norm(demo.frames[-1].base_T_camera[:3, 3] - grasp_site)
    assert 0.2 < first < 0.5 and last < 0.15


def test_collected_views_are_labelled_from_proprioception_with_the_look_randomized(
    grasp_demo: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "views"
    assert run_collect(_args(demo=grasp_demo, out=out, randomize=True)) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["images"] == 6
    assert summary["failed_sweeps"] == 0
    assert summary["appearance_changes"] >= 2  # a new look before each sweep of 3 views
    dataset = read_dataset(out)
    assert len(dataset) == 6
    labelled = [s for s in dataset.samples if s.box is not None]
    assert len(labelled) >= 5  # the cone keeps the grasp in view
    for sample in labelled:
        x0, y0, x1, y1 = sample.box.xyxy  # type: ignore[union-attr]
        assert 0 <= x0 < x1 <= sample.width and 0 <= y0 < y1 <= sample.height
        assert sample.yaw_rad is not None and -np.pi / 2 <= sample.yaw_rad < np.pi / 2
    seeds = {s.appearance_seed for s in dataset.samples}
    assert len(seeds) >= 2
    # Taken in motion, each view from its own pose (the state at the frame's exposure).
    positions = np.array([s.base_T_camera[:3, 3] for s in dataset.samples])
    assert np.min(np.linalg.norm(np.diff(positions, axis=0), axis=1)) > 1e-4
    assert (out / "grid.png").stat().st_size > 0 and (out / "cone.png").stat().st_size > 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["randomization"]["appearance_every"] == 3  # what the looks drew, too
    assert set(manifest["randomization"]) >= {"parts", "distractors"}


def test_the_demonstration_s_own_images_make_the_baseline_s_training_set(
    grasp_demo: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "demo-only"
    assert run_collect(_args(demo=grasp_demo, out=out, from_demo=True)) == 0
    dataset = read_dataset(out)
    assert len(dataset) == len(load_grasp_demonstration(grasp_demo).frames)
    assert sum(s.box is not None for s in dataset.samples) >= 20
