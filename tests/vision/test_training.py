"""Training on dataset folders: the model file and its reading back, determinism for a seed,
label-keeping augmentation, and evaluation of a model over a dataset."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from tether.cli import main
from vision.dataset import DatasetWriter, load_depth_m, read_dataset
from vision.detector import depth_channel
from vision.evaluation import evaluate
from vision.labels import Box
from vision.training import (
    GraspImages,
    TrainConfig,
    depth_holes,
    hflip,
    load_model,
    photometric_jitter,
    to_target,
    train,
)

H, W = 240, 320
FIELDS = {"mechanism": "test_knob", "demo": "none", "camera": {}, "cone": {}, "randomization": {}}


def fast(**changes: object) -> TrainConfig:
    """A one-epoch config for four images, on one thread."""
    base = {"epochs": 1, "batch_size": 2, "threads": 1, "warmup_steps": 1}
    return TrainConfig.model_validate({**base, **changes})


def write_dataset(path: Path, n: int = 4, size: tuple[int, int] = (W, H)) -> Path:
    """``n`` images, a dark block in each but the last (a negative)."""
    width, height = size
    rng = np.random.default_rng(0)
    with DatasetWriter(path, FIELDS) as writer:
        for i in range(n):
            color = rng.integers(120, 200, (height, width, 3), dtype=np.uint8)
            depth = np.full((height, width), 0.3)
            depth[:5, :5] = np.nan  # a hole
            box = None
            if i < n - 1:
                x0, y0 = 40 + 30 * i, 60
                color[y0 : y0 + 40, x0 : x0 + 60] = 20
                depth[y0 : y0 + 40, x0 : x0 + 60] = 0.25
                box = Box(x0, y0, x0 + 60, y0 + 40)
            writer.add(color, depth, np.eye(3), np.eye(4), box, 0.4, i, i)
    return path


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def test_train_writes_a_model_that_loads_back_with_its_configs(tmp_path: Path) -> None:
    data = write_dataset(tmp_path / "data")
    config = fast(epochs=2)
    summary = train([data], tmp_path / "out" / "model.pt", config, progress=False)
    assert (summary.images, summary.positives, summary.negatives) == (4, 3, 1)
    assert summary.steps == 4 and len(summary.history) == 2
    assert all(math.isfinite(e["loss"]) and e["seconds"] > 0 for e in summary.history)
    record = torch.load(tmp_path / "out" / "model.pt", weights_only=True)
    assert {"state_dict", "detector_config", "train_config", "datasets", "history"} <= set(record)
    assert record["datasets"][0]["manifest"]["mechanism"] == "test_knob"
    model, loaded = load_model(tmp_path / "out" / "model.pt")
    assert loaded.train == config
    assert loaded.history == summary.history
    assert not model.training
    result = evaluate(model, read_dataset(data))
    assert result.images == 4 and result.grasps == 3 and result.negative_images == 1


def test_the_same_seed_trains_the_same_weights(tmp_path: Path) -> None:
    data = write_dataset(tmp_path / "data")
    weights = []
    for run in ("a", "b"):
        train([data], tmp_path / f"{run}.pt", fast(), progress=False)
        weights.append(torch.load(tmp_path / f"{run}.pt", weights_only=True)["state_dict"])
    assert all(torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_a_frame_of_another_size_is_refused(tmp_path: Path) -> None:
    data = write_dataset(tmp_path / "data", n=2, size=(160, 120))
    with pytest.raises(ValueError, match="160x120"):
        train([data], tmp_path / "m.pt", fast(), progress=False)


def test_no_dataset_or_no_cuda_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no dataset"):
        train([], tmp_path / "m.pt", fast(), progress=False)
    if not torch.cuda.is_available():
        data = write_dataset(tmp_path / "data", n=2)
        with pytest.raises(ValueError, match="CUDA"):
            train([data], tmp_path / "m.pt", fast(device="cuda"), progress=False)


def test_the_config_is_checked() -> None:
    with pytest.raises(ValidationError):
        TrainConfig(device="gpu")
    with pytest.raises(ValidationError):
        TrainConfig.model_validate({"epoch": 3})
    assert TrainConfig.model_validate(TrainConfig().model_dump(mode="json")) == TrainConfig()


def test_a_flip_mirrors_the_box_and_negates_the_yaw() -> None:
    image = torch.zeros(3, H, W)
    image[:, 60:100, 40:100] = 1.0
    target = {
        "boxes": torch.tensor([[40.0, 60.0, 100.0, 100.0]]),
        "labels": torch.tensor([1]),
        "yaws": torch.tensor([0.4]),
    }
    flipped, moved = hflip(image, target)
    assert torch.equal(moved["boxes"], torch.tensor([[W - 100.0, 60.0, W - 40.0, 100.0]]))
    x0, y0, x1, y1 = (int(v) for v in moved["boxes"][0])
    assert flipped[:, y0:y1, x0:x1].min() == 1.0  # the block is where the box says
    assert moved["yaws"].item() == pytest.approx(-0.4)
    back, again = hflip(flipped, moved)
    assert torch.equal(back, image) and torch.allclose(again["boxes"], target["boxes"])
    # A yaw of -π/2 (= π/2) stays itself, in [-π/2, π/2).
    _, edge = hflip(image, {**target, "yaws": torch.tensor([-math.pi / 2])})
    assert edge["yaws"].item() == pytest.approx(-math.pi / 2)


def test_jitter_keeps_the_image_in_range_and_the_labels_as_they_are(tmp_path: Path) -> None:
    data = read_dataset(write_dataset(tmp_path / "data", n=2))
    plain = GraspImages(data.samples, TrainConfig(hflip_probability=0.0))
    jittered = GraspImages(
        data.samples, TrainConfig(hflip_probability=0.0), np.random.default_rng(1)
    )
    (a, ta), (b, tb) = plain[0], jittered[0]
    assert not torch.equal(a, b) and 0.0 <= b.min() and b.max() <= 1.0
    assert all(torch.equal(ta[k], tb[k]) for k in ta)
    assert photometric_jitter(a, 0.0, np.random.default_rng(0)) is a
    negative = to_target(data.samples[1])
    assert negative["boxes"].shape == (0, 4) and negative["yaws"].shape == (0,)


def test_with_depth_the_fourth_channel_is_inverse_depth_and_jitter_leaves_it(
    tmp_path: Path,
) -> None:
    data = read_dataset(write_dataset(tmp_path / "data", n=2))
    config = TrainConfig(hflip_probability=0.0, depth_hole_probability=0.0)
    plain = GraspImages(data.samples, config, depth=True)
    jittered = GraspImages(data.samples, config, np.random.default_rng(1), depth=True)
    (a, _), (b, _) = plain[0], jittered[0]
    assert a.shape == (4, 240, 320)
    expected = depth_channel(load_depth_m(data.samples[0]))
    assert torch.allclose(a[3], expected, atol=1e-6)
    assert torch.equal(a[3], b[3]) and not torch.equal(a[:3], b[:3])
    holed = GraspImages(
        data.samples,
        config.model_copy(update={"depth_hole_probability": 1.0}),
        np.random.default_rng(1),
        depth=True,
    )[0][0]
    lost = (holed[3] == 0) & (a[3] > 0)
    assert 0.0025 < lost.float().mean() < 0.5  # some depth, never all of it, is gone
    assert torch.equal(holed[3][~lost], a[3][~lost])


def test_depth_holes_are_rectangles_of_no_data() -> None:
    depth = torch.full((240, 320), 0.4)
    depth_holes(depth, np.random.default_rng(3))
    rows, cols = (depth == 0).any(dim=1), (depth == 0).any(dim=0)
    assert 0 < rows.sum() < 240 and 0 < cols.sum() < 320
    assert depth.unique().tolist() == [0.0, pytest.approx(0.4)]


def test_the_commands_train_and_evaluate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = write_dataset(tmp_path / "data")
    model = tmp_path / "model.pt"
    args = ["--data", str(data), "--out", str(model), "--epochs", "1", "--batch-size", "2"]
    assert main(["vision", "train", *args, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["images"] == 4
    assert main(["vision", "eval", "--model", str(model), "--data", str(data), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["grasps"] == 3 and "yaw_error_median_deg" in result
    assert main(["vision", "eval", "--model", str(model), "--data", str(data)]) == 0
    assert "AP50" in capsys.readouterr().out
    assert main(["vision", "train", *args, "--batch-size", "0"]) == 2  # refused, named
    assert "--batch-size" in capsys.readouterr().err
    colour = tmp_path / "colour.pt"
    assert (
        main(["vision", "train", *args[:2], "--out", str(colour), *args[4:], "--inputs", "rgb"])
        == 0
    )
    assert load_model(colour)[1].detector.inputs == "rgb"
    assert load_model(model)[1].detector.inputs == "rgbd"
    # A file from before the detector took depth says nothing of its inputs: colour.
    record = torch.load(colour, weights_only=True)
    del record["detector_config"]["inputs"]
    torch.save(record, colour)
    assert load_model(colour)[1].detector.inputs == "rgb"
