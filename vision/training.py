"""Training the grasp detector (``vision.detector``) on dataset folders (``vision.dataset``),
and reading a trained model back.

Augmentation keeps every label right:

- photometric jitter (brightness, contrast, saturation and a colour cast, each by up to
  ``jitter``): the boxes and yaws do not move;
- depth holes (an ``rgbd`` detector): with probability ``depth_hole_probability`` an image
  loses its depth in 1–4 rectangles, as a RealSense does on dark, shiny or oblique surfaces
  and at edges (the sim's depth has noise but no holes), so the detector does not rely on
  every pixel of depth;
- a horizontal flip with probability ``hflip_probability``: the box is mirrored about the
  image's centre (x -> W - x in the continuous pixel convention of ``vision/labels.py``) and
  the yaw, the in-image angle atan2(dv, du) of the closing axis, becomes atan2(dv, -du)
  = π - ψ, which is -ψ for a π-periodic yaw. The flipped view shows the mechanism
  mirrored; set the probability to 0 where that would be a different mechanism.

``model.pt`` is a ``torch.save``d dict of plain values, so ``load_model`` reads it with
``weights_only=True`` (a model file is never code): ``state_dict``, ``detector_config`` and
``train_config`` (their JSON dumps), ``datasets`` (each folder's path and manifest) and
``history`` (per epoch: the mean losses and the seconds it took).

On the CPU a run is deterministic for a seed, as far as torch's algorithms are
(``torch.use_deterministic_algorithms`` is on while it trains); the data order and the
augmentation draw from generators of their own, seeded from ``TrainConfig.seed``.
"""

from __future__ import annotations

import logging
import math
import os
import random
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import torch
from numpy.typing import NDArray
from pydantic import Field
from torch import Tensor
from torch.utils.data import DataLoader, Dataset
from tqdm import tqdm

from drivers.schema import Count, Finite, Flag, Model, Text, WholeNumber
from vision.dataset import (
    GraspDataset,
    GraspSample,
    depth_from_mm,
    load_color,
    load_depth_mm,
    read_dataset,
)
from vision.detector import DetectorConfig, YawFasterRCNN, build_detector, to_image_tensor
from vision.labels import wrap_yaw_rad

log = logging.getLogger(__name__)

Target = dict[str, Tensor]
Batch = list[tuple[Tensor, Target]]


class TrainConfig(Model):
    """How the detector is trained (the architecture is ``DetectorConfig``)."""

    epochs: Count = 8
    batch_size: Count = 4
    #: Peak learning rate, reached after ``warmup_steps`` and decayed to 0 on a cosine.
    lr: Annotated[Finite, Field(gt=0.0, le=1.0)] = 1e-3
    optimizer: Literal["adamw", "sgd"] = "adamw"
    weight_decay: Annotated[Finite, Field(ge=0.0)] = 1e-4
    warmup_steps: Annotated[WholeNumber, Field(ge=0)] = 100
    #: Gradients are clipped to this norm (training from scratch has large early steps).
    grad_clip_norm: Annotated[Finite, Field(gt=0.0)] = 10.0
    seed: WholeNumber = 0
    #: ``cpu``, ``cuda`` or ``cuda:N``.
    device: Annotated[Text, Field(pattern=r"^(cpu|cuda(:\d+)?)$")] = "cpu"
    #: Torch's CPU threads (None: as torch has them).
    threads: Annotated[WholeNumber, Field(gt=0)] | None = None
    #: The frames' (width, height) [px]: every image must have it (None: any), so a model
    #: is never trained on frames another camera setting took.
    image_size_px: tuple[Count, Count] | None = (320, 240)
    #: Keep the decoded frames in memory after the first epoch (2500 frames of 320×240 are
    #: 576 MB; decoding one costs 5-15 ms on the 2-core host, every epoch otherwise).
    cache_images: Flag = True
    hflip_probability: Annotated[Finite, Field(ge=0.0, le=1.0)] = 0.5
    #: Largest relative change of brightness, contrast, saturation and colour cast.
    jitter: Annotated[Finite, Field(ge=0.0, lt=1.0)] = 0.25
    #: Chance that an image's depth gets holes (``depth_holes``).
    depth_hole_probability: Annotated[Finite, Field(ge=0.0, le=1.0)] = 0.3


def to_target(sample: GraspSample, device: torch.device | str = "cpu") -> Target:
    """The sample's label as torchvision's target: ``boxes`` (K, 4) [px] x_min y_min x_max
    y_max, ``labels`` (K,) and ``yaws`` (K,) [rad]; K = 0 for a negative."""
    if sample.box is None or sample.yaw_rad is None:
        return {
            "boxes": torch.zeros((0, 4), dtype=torch.float32, device=device),
            "labels": torch.zeros((0,), dtype=torch.int64, device=device),
            "yaws": torch.zeros((0,), dtype=torch.float32, device=device),
        }
    return {
        "boxes": torch.tensor([sample.box.xyxy], dtype=torch.float32, device=device),
        "labels": torch.ones((1,), dtype=torch.int64, device=device),
        "yaws": torch.tensor([sample.yaw_rad], dtype=torch.float32, device=device),
    }


def photometric_jitter(image: Tensor, strength: float, rng: np.random.Generator) -> Tensor:
    """(3, H, W) in [0, 1] with saturation, contrast, brightness and a per-channel gain each
    scaled by a factor in [1 - strength, 1 + strength]. Four whole-image operations: it
    runs on every image of every epoch, on the training CPU (pixel noise, at ~10 ms an
    image for torch's generator, cost more than the rest together and is left out)."""
    if strength == 0.0:
        return image
    f = 1.0 + rng.uniform(-strength, strength, size=6)
    grey = image.mean(dim=0, keepdim=True)
    image = torch.lerp(grey, image, float(f[0]))  # saturation
    mean = float(image.mean())
    gain = torch.tensor(f[5] * f[2:5] ** 0.25, dtype=image.dtype).view(3, 1, 1)  # a mild cast
    # Contrast about the mean, then brightness and gain, as one multiply-add.
    image = torch.addcmul(gain * mean * (1.0 - f[1]), image, gain * float(f[1]))
    return image.clamp_(0.0, 1.0)


def depth_holes(depth: Tensor, rng: np.random.Generator) -> Tensor:
    """(H, W) depth channel with 1–4 rectangles, each 5–35 % of the image's sides, set to 0
    (no data), in place."""
    height, width = depth.shape
    for _ in range(int(rng.integers(1, 5))):
        h = int(height * rng.uniform(0.05, 0.35))
        w = int(width * rng.uniform(0.05, 0.35))
        y, x = int(rng.integers(0, height - h + 1)), int(rng.integers(0, width - w + 1))
        depth[y : y + h, x : x + w] = 0.0
    return depth


def hflip(image: Tensor, target: Target) -> tuple[Tensor, Target]:
    """Mirror left-right: boxes x -> W - x, yaws ψ -> -ψ (π-periodic; see the module)."""
    width = image.shape[-1]
    boxes = target["boxes"].clone()
    boxes[:, [0, 2]] = width - target["boxes"][:, [2, 0]]
    yaws = torch.from_numpy(wrap_yaw_rad(-target["yaws"].double().numpy())).float()
    return image.flip(-1), {**target, "boxes": boxes, "yaws": yaws}


class GraspImages(Dataset[tuple[Tensor, Target]]):
    """The samples of grasp datasets as (image (C, H, W) float, target) pairs: colour in
    [0, 1], and the inverse depth (``vision.detector.depth_channel``) when ``depth``;
    augmented when ``augment`` is given a generator (drawn from in the order items are
    read, so one loader process keeps a run deterministic)."""

    def __init__(
        self,
        samples: Sequence[GraspSample],
        config: TrainConfig | None = None,
        augment: np.random.Generator | None = None,
        depth: bool = False,
    ) -> None:
        self.samples = list(samples)
        self.config = config or TrainConfig()
        self.rng = augment
        self.depth = depth
        self._decoded: dict[int, tuple[NDArray[np.uint8], NDArray[np.uint16] | None]] = {}

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, index: int) -> tuple[Tensor, Target]:
        sample = self.samples[index]
        decoded = self._decoded.get(index)
        if decoded is None:
            # Depth is kept as stored (uint16 mm, 150 kB a frame), converted per read.
            decoded = (load_color(sample), load_depth_mm(sample) if self.depth else None)
            if self.config.cache_images:
                self._decoded[index] = decoded
        color, depth_mm = decoded
        depth_m = None if depth_mm is None else depth_from_mm(depth_mm)
        image, target = to_image_tensor(color, depth_m), to_target(sample)
        if self.rng is not None:
            if self.rng.random() < self.config.hflip_probability:
                image, target = hflip(image, target)
            image[:3] = photometric_jitter(image[:3], self.config.jitter, self.rng)
            if self.depth and self.rng.random() < self.config.depth_hole_probability:
                depth_holes(image[3], self.rng)
        return image, target


def _collate(batch: Batch) -> Batch:
    return batch


@dataclass
class TrainSummary:
    """What ``train`` did."""

    out_path: str
    images: int
    positives: int
    negatives: int
    epochs: int
    steps: int
    seconds: float
    final_loss: float
    history: list[dict[str, Any]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ModelRecord:
    """What a ``model.pt`` says besides its weights."""

    detector: DetectorConfig
    train: TrainConfig
    datasets: list[dict[str, Any]]
    history: list[dict[str, Any]]


def check_image_sizes(dataset: GraspDataset, size_px: tuple[int, int] | None) -> None:
    if size_px is None:
        return
    for sample in dataset.samples:
        if (sample.width, sample.height) != tuple(size_px):
            raise ValueError(
                f"{sample.color_path}: {sample.width}x{sample.height} px, the training "
                f"config expects {size_px[0]}x{size_px[1]} (TrainConfig.image_size_px)"
            )


@contextmanager
def _deterministic() -> Iterator[None]:
    was, warn_only = (
        torch.are_deterministic_algorithms_enabled(),
        torch.is_deterministic_algorithms_warn_only_enabled(),
    )
    torch.use_deterministic_algorithms(True, warn_only=True)
    try:
        yield
    finally:
        torch.use_deterministic_algorithms(was, warn_only=warn_only)


def _lr_factor(step: int, warmup: int, total: int) -> float:
    """Linear warm-up over ``warmup`` steps, then a cosine from 1 to 0 at ``total``."""
    if step < warmup:
        return (step + 1) / warmup
    progress = (step - warmup) / max(1, total - warmup)
    return 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress)))


def make_optimizer(model: torch.nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    params = [p for p in model.parameters() if p.requires_grad]
    if config.optimizer == "sgd":
        return torch.optim.SGD(params, lr=config.lr, momentum=0.9, weight_decay=config.weight_decay)
    return torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)


def train_step(
    model: YawFasterRCNN,
    optimizer: torch.optim.Optimizer,
    batch: Batch,
    device: torch.device,
    grad_clip_norm: float,
) -> dict[str, float]:
    """One optimisation step on ``batch``; returns its losses (``loss`` their sum)."""
    images = [image.to(device) for image, _ in batch]
    targets = [{k: v.to(device) for k, v in target.items()} for _, target in batch]
    losses = model(images, targets)
    loss = sum(losses.values(), torch.zeros((), device=device))
    if not torch.isfinite(loss):
        raise FloatingPointError(f"non-finite loss {loss.item()} ({_floats(losses)})")
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip_norm)
    optimizer.step()
    return {"loss": float(loss.detach()), **_floats(losses)}


def _floats(losses: dict[str, Tensor]) -> dict[str, float]:
    return {k: round(float(v.detach()), 6) for k, v in losses.items()}


def train(
    data_dirs: Sequence[str | Path],
    out_path: str | Path,
    config: TrainConfig | None = None,
    progress: bool = True,
    detector_config: DetectorConfig | None = None,
) -> TrainSummary:
    """Train a fresh detector on the datasets in ``data_dirs`` and write ``out_path``
    (``model.pt``, see the module); tqdm shows the progress on stderr when ``progress``."""
    config = config or TrainConfig()
    detector_config = detector_config or DetectorConfig()
    if not data_dirs:
        raise ValueError("train: no dataset folder given")
    datasets = [read_dataset(d) for d in data_dirs]
    for dataset in datasets:
        check_image_sizes(dataset, config.image_size_px)
    samples = [s for d in datasets for s in d.samples]
    if not samples:
        raise ValueError(f"train: the datasets {[str(d) for d in data_dirs]} hold no image")
    device = torch.device(config.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {config.device}: CUDA is not available here")
    if config.threads is not None:
        torch.set_num_threads(config.threads)
    random.seed(config.seed)
    np.random.seed(config.seed)
    torch.manual_seed(config.seed)
    order = torch.Generator().manual_seed(config.seed)
    loader = DataLoader(
        GraspImages(
            samples,
            config,
            np.random.default_rng(config.seed),
            depth=detector_config.inputs == "rgbd",
        ),
        batch_size=config.batch_size,
        shuffle=True,
        generator=order,
        collate_fn=_collate,
        num_workers=0,  # one process: the augmentation's draws stay in order
    )
    model = build_detector(detector_config).to(device)
    model.train()
    optimizer = make_optimizer(model, config)
    total_steps = config.epochs * len(loader)
    schedule = torch.optim.lr_scheduler.LambdaLR(
        optimizer, lambda s: _lr_factor(s, config.warmup_steps, total_steps)
    )
    positives = sum(s.box is not None for s in samples)
    log.info("training on %d images (%d with a grasp) on %s", len(samples), positives, device)
    history: list[dict[str, Any]] = []
    began = time.monotonic()
    with _deterministic():
        for epoch in range(config.epochs):
            history.append(
                _train_epoch(model, optimizer, schedule, loader, device, config, epoch, progress)
            )
    seconds = time.monotonic() - began
    _save(out_path, model, detector_config, config, datasets, history)
    return TrainSummary(
        out_path=str(out_path),
        images=len(samples),
        positives=positives,
        negatives=len(samples) - positives,
        epochs=config.epochs,
        steps=total_steps,
        seconds=round(seconds, 2),
        final_loss=history[-1]["loss"],
        history=history,
    )


def _train_epoch(
    model: YawFasterRCNN,
    optimizer: torch.optim.Optimizer,
    schedule: torch.optim.lr_scheduler.LRScheduler,
    loader: DataLoader[tuple[Tensor, Target]],
    device: torch.device,
    config: TrainConfig,
    epoch: int,
    progress: bool,
) -> dict[str, Any]:
    began = time.monotonic()
    sums: dict[str, float] = {}
    bar = tqdm(
        loader,
        desc=f"epoch {epoch + 1}/{config.epochs}",
        unit="batch",
        disable=not progress,
        dynamic_ncols=True,
    )
    for batch in bar:
        losses = train_step(model, optimizer, batch, device, config.grad_clip_norm)
        schedule.step()
        for k, v in losses.items():
            sums[k] = sums.get(k, 0.0) + v
        bar.set_postfix(loss=f"{losses['loss']:.3f}", yaw=f"{losses['loss_yaw']:.3f}")
    means = {k: round(v / len(loader), 6) for k, v in sums.items()}
    seconds = round(time.monotonic() - began, 2)
    log.info("epoch %d: loss %.4f in %.1f s", epoch + 1, means["loss"], seconds)
    return {"epoch": epoch + 1, "seconds": seconds, **means}


def _save(
    out_path: str | Path,
    model: YawFasterRCNN,
    detector_config: DetectorConfig,
    config: TrainConfig,
    datasets: Sequence[GraspDataset],
    history: list[dict[str, Any]],
) -> None:
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    record = {
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "detector_config": detector_config.model_dump(mode="json"),
        "train_config": config.model_dump(mode="json"),
        "datasets": [
            {"path": str(d.root.resolve()), "manifest": d.manifest.model_dump(mode="json")}
            for d in datasets
        ],
        "history": history,
    }
    tmp = out.with_name(out.name + ".tmp")
    torch.save(record, tmp)
    os.replace(tmp, out)  # a reader never sees half a model


def load_model(
    path: str | Path, device: torch.device | str = "cpu"
) -> tuple[YawFasterRCNN, ModelRecord]:
    """The detector in ``path`` (a ``model.pt`` that ``train`` wrote), in eval mode on
    ``device``, and what the file says of how it was trained."""
    try:
        record = torch.load(Path(path), map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as exc:  # torch raises many kinds for a file that is not a model
        raise ValueError(f"{path}: not a model file ({type(exc).__name__}: {exc})") from None
    missing = {"state_dict", "detector_config", "train_config"} - set(record)
    if missing:
        raise ValueError(f"{path}: not a tether model file (missing {sorted(missing)})")
    # Models written before the detector took depth were colour-only.
    detector_config = DetectorConfig.model_validate({"inputs": "rgb", **record["detector_config"]})
    model = build_detector(detector_config)
    model.load_state_dict(record["state_dict"])
    model.to(device).eval()
    return model, ModelRecord(
        detector=detector_config,
        train=TrainConfig.model_validate(record["train_config"]),
        datasets=list(record.get("datasets", [])),
        history=list(record.get("history", [])),
    )
