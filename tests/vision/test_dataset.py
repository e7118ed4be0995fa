"""The dataset folder: what is written reads back exactly (16-bit depth included), an
interrupted collection keeps its flushed images, and a broken folder is refused with an error
that names the file and the field."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from drivers.camera import D435I_640X480
from vision.dataset import (
    DatasetError,
    DatasetWriter,
    load_color,
    load_depth_m,
    load_depth_mm,
    read_dataset,
)
from vision.figures import augmented_grid_figure
from vision.labels import Box

W, H = 32, 24
K = D435I_640X480.scaled(W, H).matrix
FIELDS: dict[str, Any] = {
    "mechanism": "latch_lock_1",
    "demo": "demo.mcap",
    "camera": {"width": W, "height": H},
    "cone": {"half_angle_deg": 25.0},
    "randomization": {"lights": True},
    "notes": "test",
}


def frame(seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    color = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    mm = rng.integers(0, 65536, (H, W)).astype(np.uint16)
    mm[0, :4] = (0, 1, 65535, 300)
    depth_m = mm.astype(np.float64) * 0.001
    depth_m[mm == 0] = np.nan
    pose = np.eye(4)
    pose[:3, 3] = (0.1 * seed, 0.2, 0.3)
    return color, depth_m.astype(np.float32), pose


def write(root: Path, n: int = 3, **kwargs: Any) -> list[np.ndarray]:
    """``n`` frames, every third without a box; returns their depth in millimetres."""
    depths = []
    with DatasetWriter(root, FIELDS, **kwargs) as writer:
        for i in range(n):
            color, depth, pose = frame(i)
            box = None if i % 3 == 2 else Box(1.0 + i, 2.0, 20.5, 23.0)
            assert writer.add(color, depth, K, pose, box, 0.1 * i, 1000 * i, 7 + i) == i
            depths.append(np.rint(np.nan_to_num(depth) * 1000).astype(np.uint16))
    return depths


def test_round_trip(tmp_path: Path) -> None:
    depths = write(tmp_path / "ds")
    ds = read_dataset(tmp_path / "ds")
    assert len(ds) == 3 and ds.manifest.images == 3
    assert ds.manifest.mechanism == "latch_lock_1" and ds.manifest.format == "tether-grasp-coco"
    for i, sample in enumerate(ds):
        color, _, pose = frame(i)
        assert sample.image_id == i and sample.color_path.name == f"{i:06d}.png"
        assert np.array_equal(load_color(sample), color)
        assert np.array_equal(load_depth_mm(sample), depths[i])  # exact, 16 bits
        depth_m = load_depth_m(sample)
        assert np.all(np.isnan(depth_m) == (depths[i] == 0))
        assert np.allclose(depth_m[depths[i] > 0], depths[i][depths[i] > 0] * 0.001)
        assert np.array_equal(sample.camera_matrix, K)
        assert np.array_equal(sample.base_T_camera, pose)
        assert (sample.stamp_ns, sample.appearance_seed) == (1000 * i, 7 + i)
        if i == 2:
            assert sample.box is None and sample.yaw_rad is None
        else:
            assert sample.box == Box(1.0 + i, 2.0, 20.5, 23.0)
            assert sample.yaw_rad == pytest.approx(0.1 * i)
    assert load_depth_mm(ds[0])[0, :4].tolist() == [0, 1, 65535, 300]
    coco = json.loads((tmp_path / "ds" / "annotations.json").read_text())
    assert [a["id"] for a in coco["annotations"]] == [1, 2]  # COCO's evaluation: ids from 1
    assert coco["annotations"][0]["bbox"] == [1.0, 2.0, 19.5, 21.0]
    assert coco["categories"] == [{"id": 1, "name": "grasp"}]


def test_an_interrupted_collection_keeps_what_it_flushed(tmp_path: Path) -> None:
    writer = DatasetWriter(tmp_path / "ds", FIELDS, flush_every=2)
    for i in range(3):
        color, depth, pose = frame(i)
        writer.add(color, depth, K, pose, None, None, i, i)
    assert len(read_dataset(tmp_path / "ds")) == 2  # the third is not flushed yet
    writer.close()
    assert len(read_dataset(tmp_path / "ds")) == 3


def test_refuses_a_non_empty_folder_unless_told(tmp_path: Path) -> None:
    write(tmp_path / "ds", n=3)
    with pytest.raises(FileExistsError, match="not empty"):
        DatasetWriter(tmp_path / "ds", FIELDS)
    write(tmp_path / "ds", n=1, overwrite=True)
    assert len(read_dataset(tmp_path / "ds")) == 1
    assert not (tmp_path / "ds" / "color" / "000001.png").exists()


def test_writer_names_bad_input(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="manifest_fields: mechanism"):
        DatasetWriter(tmp_path / "a", {**FIELDS, "mechanism": 3})
    with pytest.raises(DatasetError, match="manifest_fields: colour"):
        DatasetWriter(tmp_path / "b", {**FIELDS, "colour": "red"})
    with pytest.raises(DatasetError, match="manifest_fields: format: is written by"):
        DatasetWriter(tmp_path / "b", {**FIELDS, "format": "coco"})
    color, depth, pose = frame(0)
    with DatasetWriter(tmp_path / "c", FIELDS) as writer:
        with pytest.raises(ValueError, match="depth_m"):
            writer.add(color, depth[:, :5], K, pose, None, None, 0, 0)
        with pytest.raises(ValueError, match="yaw_rad"):
            writer.add(color, depth, K, pose, Box(0, 0, 1, 1), math.nan, 0, 0)
        with pytest.raises(DatasetError, match="outside"):
            writer.add(color, depth, K, pose, Box(0, 0, W + 1, 1), 0.0, 0, 0)


def edit_json(name: str, change: Callable[[dict[str, Any]], None]) -> Callable[[Path], None]:
    def apply(root: Path) -> None:
        doc = json.loads((root / name).read_text())
        change(doc)
        (root / name).write_text(json.dumps(doc))

    return apply


def set_key(*path: Any, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(doc: Any) -> None:
        for key in path[:-1]:
            doc = doc[key]
        doc[path[-1]] = value

    return change


BROKEN = {
    "missing manifest": (
        lambda root: (root / "manifest.json").unlink(),
        ["manifest.json", "missing"],
    ),
    "manifest not JSON": (
        lambda root: (root / "manifest.json").write_text("{"),
        ["manifest.json", "not valid JSON"],
    ),
    "wrong format": (
        edit_json("manifest.json", set_key("format", value="coco")),
        ["manifest.json", "format", "tether-grasp-coco"],
    ),
    "wrong version": (
        edit_json("manifest.json", set_key("version", value=2)),
        ["manifest.json", "version"],
    ),
    "unknown manifest key": (
        edit_json("manifest.json", set_key("colour", value="red")),
        ["manifest.json", "colour"],
    ),
    "count mismatch": (
        edit_json("manifest.json", set_key("images", value=4)),
        ["manifest.json", "images", "says 4 images"],
    ),
    "annotations outside the folder": (
        edit_json("manifest.json", set_key("annotations", value="../x.json")),
        ["manifest.json", "annotations", "outside"],
    ),
    "unknown image": (
        edit_json("annotations.json", set_key("annotations", 1, "image_id", value=9)),
        ["annotations.json", "annotations[1].image_id", "no image has id 9"],
    ),
    "negative box size": (
        edit_json("annotations.json", set_key("annotations", 0, "bbox", value=[1, 2, -3, 4])),
        ["annotations.json", "annotations[0].bbox", "negative size"],
    ),
    "box outside the image": (
        edit_json("annotations.json", set_key("annotations", 0, "bbox", value=[20, 2, 13, 4])),
        ["annotations.json", "annotations[0].bbox", "outside the 32 x 24 image"],
    ),
    "yaw not finite": (
        edit_json("annotations.json", set_key("annotations", 1, "yaw_rad", value=math.nan)),
        ["annotations.json", "annotations[1].yaw_rad"],
    ),
    "short camera matrix": (
        edit_json("annotations.json", set_key("images", 2, "camera_matrix", value=[1.0] * 8)),
        ["annotations.json", "images[2].camera_matrix"],
    ),
    "colour image missing": (
        lambda root: (root / "color" / "000001.png").unlink(),
        ["annotations.json", "images[1].file_name", "missing"],
    ),
    "depth image missing": (
        lambda root: (root / "depth" / "000002.png").unlink(),
        ["annotations.json", "images[2].depth_file", "missing"],
    ),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_reader_names_what_is_wrong(tmp_path: Path, case: str) -> None:
    root = tmp_path / "ds"
    write(root)
    breaks, words = BROKEN[case]
    breaks(root)
    with pytest.raises(DatasetError) as raised:
        read_dataset(root)
    message = str(raised.value)
    for word in words:
        assert word in message, f"{case}: {word!r} not in {message!r}"


def test_grid_figure(tmp_path: Path) -> None:
    write(tmp_path / "ds", n=5)
    out = augmented_grid_figure(read_dataset(tmp_path / "ds"), tmp_path / "grid.png", n=4)
    assert out.stat().st_size > 5_000
