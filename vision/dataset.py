"""The grasp detector's dataset on disk: COCO with a yaw per box, a manifest, and the images.

::

    DIR/manifest.json      what the dataset is (format "tether-grasp-coco", version 1), where
                           the annotations are, how many images, and how they were taken
    DIR/annotations.json   COCO: "images" (with K, base_T_camera, the depth file, the stamp and
                           the appearance seed), "annotations" (bbox [x, y, w, h] in pixels,
                           area, iscrowd 0, yaw_rad), "categories" [{"id": 1, "name": "grasp"}]
    DIR/color/000000.png   RGB8
    DIR/depth/000000.png   uint16 depth in millimetres, 0 = no data

Boxes follow ``vision/labels.py`` (continuous pixel convention: the image spans [0, W] x
[0, H]); matrices are row-major lists (K 9 floats, base_T_camera 16). An image has one
annotation or, when the grasp is out of view, none. Image ids count from 0 like the file
names; annotation ids count from 1, because COCO's evaluation takes a matched id of 0 for
"no match".

``DatasetWriter`` writes the JSON files atomically (a temporary file, then ``os.replace``)
every ``flush_every`` images and on close, so an interrupted collection keeps the images it
took up to the last flush, and a reader never sees half a file. Images are written before the
JSON that lists them. ``read_dataset`` checks everything and raises ``DatasetError`` naming
the file and the field.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Annotated, Any, Literal, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image
from pydantic import Field

from drivers.schema import Finite, Integer, Model, Text, validate
from drivers.spec_error import SpecError
from vision.labels import Box

FORMAT = "tether-grasp-coco"
VERSION = 1
MANIFEST = "manifest.json"
ANNOTATIONS = "annotations.json"
CATEGORY_ID = 1
CATEGORY_NAME = "grasp"
#: Depth unit of the PNGs [m]; the largest depth they hold is 65.535 m.
DEPTH_SCALE_M = 0.001
#: How far a box may pass the image's edge before it counts as outside [px] (float rounding).
EDGE_TOLERANCE_PX = 1e-6


#: The manifest's keys that DatasetWriter fills in, never its caller.
_WRITER_KEYS = frozenset({"format", "version", "annotations", "images", "created_unix_s"})


class DatasetError(SpecError):
    """A dataset folder is wrong: ``source`` is the file, ``field`` the value in it."""


NonNegative = Annotated[Integer, Field(ge=0)]


class Manifest(Model):
    """``manifest.json``."""

    key_noun = "key"
    format: Literal["tether-grasp-coco"]
    version: Literal[1]
    annotations: Text
    images: NonNegative
    mechanism: Text
    demo: Text
    created_unix_s: Finite
    camera: dict[str, Any]
    cone: dict[str, Any]
    randomization: dict[str, Any]
    notes: Text = ""


class CocoImage(Model):
    key_noun = "key"
    id: NonNegative
    file_name: Text
    depth_file: Text
    width: Annotated[Integer, Field(gt=0)]
    height: Annotated[Integer, Field(gt=0)]
    camera_matrix: Annotated[list[Finite], Field(min_length=9, max_length=9)]
    base_T_camera: Annotated[list[Finite], Field(min_length=16, max_length=16)]
    stamp_ns: NonNegative
    appearance_seed: Integer


class CocoAnnotation(Model):
    key_noun = "key"
    id: Annotated[Integer, Field(ge=1)]
    image_id: NonNegative
    category_id: Integer
    bbox: tuple[Finite, Finite, Finite, Finite]
    area: Annotated[Finite, Field(ge=0)]
    iscrowd: Literal[0]
    yaw_rad: Finite


class CocoCategory(Model):
    key_noun = "key"
    id: Integer
    name: Text
    supercategory: Text = ""


class CocoFile(Model):
    key_noun = "key"
    images: list[CocoImage]
    annotations: list[CocoAnnotation]
    categories: list[CocoCategory]
    info: dict[str, Any] = Field(default_factory=dict)
    licenses: list[Any] = Field(default_factory=list)


@dataclass(frozen=True)
class GraspSample:
    """One image of a dataset and its label (``box`` and ``yaw_rad`` None: a negative)."""

    image_id: int
    color_path: Path
    depth_path: Path
    width: int
    height: int
    camera_matrix: NDArray[np.float64]  # (3, 3)
    base_T_camera: NDArray[np.float64]
    box: Box | None
    yaw_rad: float | None
    stamp_ns: int
    appearance_seed: int


@dataclass(frozen=True)
class GraspDataset:
    """A dataset folder as read: its manifest and its samples in the order they were taken."""

    root: Path
    manifest: Manifest
    samples: tuple[GraspSample, ...]

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> GraspSample:
        return self.samples[index]

    def __iter__(self) -> Iterator[GraspSample]:
        return iter(self.samples)


def depth_to_mm(depth_m: NDArray[np.floating[Any]]) -> NDArray[np.uint16]:
    """Depth [m] (H, W) to uint16 millimetres: NaN, inf, <= 0 or beyond 65.535 m are 0."""
    mm = np.rint(np.nan_to_num(depth_m.astype(np.float64), nan=0.0) / DEPTH_SCALE_M)
    mm[~np.isfinite(mm) | (mm <= 0) | (mm > np.iinfo(np.uint16).max)] = 0
    return mm.astype(np.uint16)


def load_color(sample: GraspSample) -> NDArray[np.uint8]:
    """The sample's colour image (H, W, 3) uint8 RGB."""
    with Image.open(sample.color_path) as image:
        return np.asarray(image.convert("RGB"), dtype=np.uint8)


def load_depth_mm(sample: GraspSample) -> NDArray[np.uint16]:
    """The sample's depth image (H, W) as stored: uint16 millimetres, 0 = no data."""
    with Image.open(sample.depth_path) as image:
        if image.mode not in ("I;16", "I"):
            raise DatasetError(
                "", f"expected a 16-bit grey PNG, got mode {image.mode}", sample.depth_path
            )
        return np.asarray(image).astype(np.uint16)


def load_depth_m(sample: GraspSample) -> NDArray[np.float32]:
    """The sample's depth (H, W) [m], NaN where there is no data."""
    return depth_from_mm(load_depth_mm(sample))


def depth_from_mm(mm: NDArray[np.uint16]) -> NDArray[np.float32]:
    """Stored depth (uint16 millimetres, 0 = no data) to metres, NaN where there is none."""
    out = mm.astype(np.float32) * np.float32(DEPTH_SCALE_M)
    out[mm == 0] = np.nan
    return out


def _write_json_atomic(path: Path, doc: object) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _matrix(name: str, value: ArrayLike, shape: tuple[int, int]) -> list[float]:
    m = np.asarray(value, dtype=np.float64)
    if m.shape != shape or not np.all(np.isfinite(m)):
        raise ValueError(f"{name} must be a finite {shape} matrix, got shape {m.shape}")
    return [float(v) for v in m.reshape(-1)]


class DatasetWriter:
    """Writes a dataset folder at ``path`` (see the module). ``manifest_fields`` are the
    manifest's own keys: mechanism, demo, camera, cone, randomization, notes."""

    def __init__(
        self,
        path: str | Path,
        manifest_fields: Mapping[str, Any],
        *,
        overwrite: bool = False,
        flush_every: int = 50,
    ) -> None:
        if flush_every < 1:
            raise ValueError(f"flush_every must be >= 1, got {flush_every}")
        self.root = Path(path)
        self._fields = dict(manifest_fields)
        for key in sorted(_WRITER_KEYS & self._fields.keys()):
            raise DatasetError(key, "is written by DatasetWriter itself", "manifest_fields")
        self._created_unix_s = time.time()
        self._images: list[dict[str, Any]] = []
        self._annotations: list[dict[str, Any]] = []
        self._manifest()  # a wrong field fails now, before any image is taken
        if self.root.exists() and any(self.root.iterdir()):
            if not overwrite:
                raise FileExistsError(
                    f"{self.root} is not empty: pass overwrite=True to replace its dataset"
                )
            for name in ("color", "depth"):
                shutil.rmtree(self.root / name, ignore_errors=True)
            for name in (MANIFEST, ANNOTATIONS):
                (self.root / name).unlink(missing_ok=True)
        (self.root / "color").mkdir(parents=True, exist_ok=True)
        (self.root / "depth").mkdir(exist_ok=True)
        self._flush_every = flush_every
        self._closed = False
        self.flush()

    def _manifest(self) -> Manifest:
        doc = {
            "format": FORMAT,
            "version": VERSION,
            "annotations": ANNOTATIONS,
            "images": len(self._images),
            "created_unix_s": self._created_unix_s,
            "notes": "",
            **self._fields,
        }
        return validate(Manifest, doc, DatasetError, source="manifest_fields")

    def add(
        self,
        color: NDArray[np.uint8],
        depth_m: NDArray[np.floating[Any]],
        camera_matrix: ArrayLike,
        base_T_camera: ArrayLike,
        box: Box | None,
        yaw_rad: float | None,
        stamp_ns: int,
        appearance_seed: int,
    ) -> int:
        """Write one image (colour (H, W, 3) uint8 RGB, depth (H, W) [m], NaN or 0 = none) and
        its label (``box`` None: no annotation, and ``yaw_rad`` is ignored); returns its id."""
        if self._closed:
            raise ValueError(f"DatasetWriter for {self.root} is closed")
        color = np.asarray(color)
        if color.dtype != np.uint8 or color.ndim != 3 or color.shape[2] != 3:
            raise ValueError(f"color must be (H, W, 3) uint8, got {color.shape} {color.dtype}")
        height, width = color.shape[:2]
        depth = np.asarray(depth_m)
        if not np.issubdtype(depth.dtype, np.floating) or depth.shape != (height, width):
            raise ValueError(
                f"depth_m must be ({height}, {width}) float metres, got {depth.shape} {depth.dtype}"
            )
        image_id = len(self._images)
        image = {
            "id": image_id,
            "file_name": f"color/{image_id:06d}.png",
            "depth_file": f"depth/{image_id:06d}.png",
            "width": width,
            "height": height,
            "camera_matrix": _matrix("camera_matrix", camera_matrix, (3, 3)),
            "base_T_camera": _matrix("base_T_camera", base_T_camera, (4, 4)),
            "stamp_ns": int(stamp_ns),
            "appearance_seed": int(appearance_seed),
        }
        annotation = None
        if box is not None:
            if yaw_rad is None or not math.isfinite(yaw_rad):
                raise ValueError(f"yaw_rad must be finite for a box, got {yaw_rad}")
            _check_box_in_image(box.xywh, width, height)
            annotation = {
                "id": len(self._annotations) + 1,
                "image_id": image_id,
                "category_id": CATEGORY_ID,
                "bbox": list(box.xywh),
                "area": box.area,
                "iscrowd": 0,
                "yaw_rad": float(yaw_rad),
            }
        Image.fromarray(color).save(self.root / image["file_name"], format="PNG")
        Image.fromarray(depth_to_mm(depth)).save(self.root / image["depth_file"], format="PNG")
        self._images.append(image)
        if annotation is not None:
            self._annotations.append(annotation)
        if len(self._images) % self._flush_every == 0:
            self.flush()
        return image_id

    def flush(self) -> None:
        """Write annotations.json, then manifest.json, with the images added so far."""
        coco = {
            "info": {"description": f"{FORMAT} v{VERSION}", "version": str(VERSION)},
            "licenses": [],
            "images": self._images,
            "annotations": self._annotations,
            "categories": [{"id": CATEGORY_ID, "name": CATEGORY_NAME}],
        }
        _write_json_atomic(self.root / ANNOTATIONS, coco)
        _write_json_atomic(self.root / MANIFEST, self._manifest().model_dump())

    def close(self) -> None:
        if not self._closed:
            self.flush()
            self._closed = True

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()  # an interrupted collection keeps what it took


def _check_box_in_image(
    xywh: tuple[float, float, float, float],
    width: int,
    height: int,
    field: str = "bbox",
    source: Path | str | None = None,
) -> None:
    x, y, w, h = xywh
    if w < 0 or h < 0:
        raise DatasetError(field, f"negative size (w, h) = ({w}, {h})", source)
    tol = EDGE_TOLERANCE_PX
    if x < -tol or y < -tol or x + w > width + tol or y + h > height + tol:
        raise DatasetError(
            field, f"[x, y, w, h] = {list(xywh)} lies outside the {width} x {height} image", source
        )


def _read_json(path: Path) -> object:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise DatasetError("", "missing", path) from None
    except OSError as exc:
        raise DatasetError("", f"cannot read: {exc.strerror or exc}", path) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetError("", f"not valid JSON: {exc}", path) from None


def _inside(root: Path, relative: str, field: str, source: Path) -> Path:
    """``root / relative``, which must stay inside ``root`` and exist."""
    path = (root / relative).resolve()
    if Path(relative).is_absolute() or not path.is_relative_to(root.resolve()):
        raise DatasetError(field, f"{relative!r} is outside the dataset folder", source)
    if not path.is_file():
        raise DatasetError(field, f"file {relative!r} is missing", source)
    return path


def read_dataset(path: str | Path) -> GraspDataset:
    """The dataset folder at ``path``, checked; ``DatasetError`` names what is wrong."""
    root = Path(path)
    manifest_path = root / MANIFEST
    if not manifest_path.is_file():
        raise DatasetError("", "missing: not a tether-grasp-coco dataset folder", manifest_path)
    manifest = validate(Manifest, _read_json(manifest_path), DatasetError, source=manifest_path)
    coco_path = _inside(root, manifest.annotations, "annotations", manifest_path)
    coco = validate(CocoFile, _read_json(coco_path), DatasetError, source=coco_path)
    if manifest.images != len(coco.images):
        raise DatasetError(
            "images",
            f"says {manifest.images} images, {coco_path.name} lists {len(coco.images)}",
            manifest_path,
        )
    categories = {c.id for c in coco.categories}
    images: dict[int, CocoImage] = {}
    for i, image in enumerate(coco.images):
        if image.id in images:
            raise DatasetError(f"images[{i}].id", f"id {image.id} appears twice", coco_path)
        if image.base_T_camera[12:] != [0.0, 0.0, 0.0, 1.0]:
            raise DatasetError(
                f"images[{i}].base_T_camera", "its last row is not [0, 0, 0, 1]", coco_path
            )
        images[image.id] = image
    labels: dict[int, CocoAnnotation] = {}
    for i, ann in enumerate(coco.annotations):
        where = f"annotations[{i}]"
        owner = images.get(ann.image_id)
        if owner is None:
            raise DatasetError(f"{where}.image_id", f"no image has id {ann.image_id}", coco_path)
        if ann.category_id not in categories:
            raise DatasetError(
                f"{where}.category_id", f"no category has id {ann.category_id}", coco_path
            )
        if ann.image_id in labels:
            raise DatasetError(
                f"{where}.image_id", f"image {ann.image_id} has a second annotation", coco_path
            )
        _check_box_in_image(ann.bbox, owner.width, owner.height, f"{where}.bbox", coco_path)
        labels[ann.image_id] = ann
    samples = []
    for i, image in enumerate(coco.images):
        label = labels.get(image.id)
        box = None
        if label is not None:
            x, y, w, h = label.bbox
            box = Box(x, y, x + w, y + h)
        samples.append(
            GraspSample(
                image_id=image.id,
                color_path=_inside(root, image.file_name, f"images[{i}].file_name", coco_path),
                depth_path=_inside(root, image.depth_file, f"images[{i}].depth_file", coco_path),
                width=image.width,
                height=image.height,
                camera_matrix=np.array(image.camera_matrix).reshape(3, 3),
                base_T_camera=np.array(image.base_T_camera).reshape(4, 4),
                box=box,
                yaw_rad=None if label is None else label.yaw_rad,
                stamp_ns=image.stamp_ns,
                appearance_seed=image.appearance_seed,
            )
        )
    return GraspDataset(root, manifest, tuple(samples))
