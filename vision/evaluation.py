"""How well a grasp detector does on a dataset: AP50 of its boxes and the yaw error of the
grasps it found.

AP is PASCAL VOC's all-point interpolated average precision for the one class: all
detections of all images sorted by score (highest first); each is a true positive when its
best-overlapping ground-truth box of the same image overlaps it by at least ``iou`` and no
higher-scored detection took that box already, and a false positive otherwise (a duplicate of
a found grasp, or any detection in an image without a grasp). Precision is made monotone
from the right, and AP is the area under it over recall. The yaw error is taken over the true
positives, as the smallest π-periodic difference (``vision.labels.yaw_difference_rad``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from tqdm import tqdm

from vision.dataset import GraspDataset, GraspSample, load_color, load_depth_m
from vision.detector import YawFasterRCNN, model_input
from vision.labels import yaw_difference_rad


@dataclass(frozen=True)
class ImageDetections:
    """One image's detections: ``boxes`` (D, 4) [px] x_min y_min x_max y_max, ``scores``
    (D,), ``yaws_rad`` (D,)."""

    boxes: NDArray[np.float64]
    scores: NDArray[np.float64]
    yaws_rad: NDArray[np.float64]

    @classmethod
    def empty(cls) -> ImageDetections:
        return cls(np.zeros((0, 4)), np.zeros(0), np.zeros(0))


@dataclass(frozen=True)
class ImageLabel:
    """One image's label: a box (x_min, y_min, x_max, y_max) [px] and its yaw, or None."""

    box: tuple[float, float, float, float] | None
    yaw_rad: float | None = None

    @classmethod
    def of(cls, sample: GraspSample) -> ImageLabel:
        return cls(None if sample.box is None else sample.box.xyxy, sample.yaw_rad)


@dataclass(frozen=True)
class EvalResult:
    """The scores of a detector on a set of images (see the module)."""

    #: AP at ``iou_threshold`` (named for the usual 0.5); None when no image holds a grasp.
    ap50: float | None
    iou_threshold: float
    images: int
    #: Labelled grasps (one per image at most), and the images without one.
    grasps: int
    negative_images: int
    detections: int
    true_positives: int
    false_positives: int
    #: Labelled grasps no detection matched.
    missed: int
    #: Over the true positives [deg]; None without one.
    yaw_error_median_deg: float | None
    yaw_error_p90_deg: float | None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


def box_iou(box: Sequence[float], boxes: NDArray[np.float64]) -> NDArray[np.float64]:
    """IoU of one box with (N, 4) boxes, all x_min y_min x_max y_max [px]."""
    x0 = np.maximum(box[0], boxes[:, 0])
    y0 = np.maximum(box[1], boxes[:, 1])
    x1 = np.minimum(box[2], boxes[:, 2])
    y1 = np.minimum(box[3], boxes[:, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area = (box[2] - box[0]) * (box[3] - box[1])
    areas = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    union = area + areas - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def average_precision(true_positive: NDArray[np.bool_], grasps: int) -> float:
    """VOC all-point AP of detections already sorted by score (True: a true positive)."""
    tp = np.cumsum(true_positive)
    fp = np.cumsum(~true_positive)
    recall = tp / grasps
    precision = tp / np.maximum(tp + fp, 1)
    mrec = np.concatenate(([0.0], recall, [1.0]))
    mpre = np.concatenate(([0.0], precision, [0.0]))
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    changes = np.flatnonzero(mrec[1:] != mrec[:-1])
    return float(np.sum((mrec[changes + 1] - mrec[changes]) * mpre[changes + 1]))


def score_detections(
    detections: Sequence[ImageDetections], labels: Sequence[ImageLabel], iou: float = 0.5
) -> EvalResult:
    """AP and yaw errors of ``detections`` against ``labels``, one each per image."""
    if len(detections) != len(labels):
        raise ValueError(f"{len(detections)} images of detections for {len(labels)} labels")
    # (score, image, index in image) of every detection, highest score first; ties keep order.
    flat = [(float(s), i, j) for i, d in enumerate(detections) for j, s in enumerate(d.scores)]
    flat.sort(key=lambda t: -t[0])
    gt_boxes = [np.zeros((0, 4)) if t.box is None else np.array([t.box]) for t in labels]
    taken = [np.zeros(len(b), dtype=bool) for b in gt_boxes]
    hits = np.zeros(len(flat), dtype=bool)
    yaw_errors: list[float] = []
    for k, (_, i, j) in enumerate(flat):
        if len(gt_boxes[i]) == 0:
            continue
        overlaps = box_iou(detections[i].boxes[j], gt_boxes[i])
        best = int(np.argmax(overlaps))
        if overlaps[best] >= iou and not taken[i][best]:
            taken[i][best] = True
            hits[k] = True
            label_yaw = labels[i].yaw_rad
            if label_yaw is not None:
                error = yaw_difference_rad(float(detections[i].yaws_rad[j]), label_yaw)
                yaw_errors.append(math.degrees(error))
    n_gt = sum(len(b) for b in gt_boxes)
    tps = int(hits.sum())
    errors = np.array(yaw_errors)
    return EvalResult(
        ap50=average_precision(hits, n_gt) if n_gt else None,
        iou_threshold=iou,
        images=len(labels),
        grasps=n_gt,
        negative_images=sum(t.box is None for t in labels),
        detections=len(flat),
        true_positives=tps,
        false_positives=len(flat) - tps,
        missed=n_gt - tps,
        yaw_error_median_deg=round(float(np.median(errors)), 3) if len(errors) else None,
        yaw_error_p90_deg=round(float(np.percentile(errors, 90)), 3) if len(errors) else None,
    )


@torch.no_grad()
def detect(
    model: YawFasterRCNN,
    colors: Sequence[NDArray[np.uint8]],
    device: torch.device | str,
    depths_m: Sequence[NDArray[np.floating[Any]]] | None = None,
) -> list[ImageDetections]:
    """The model's detections on (H, W, 3) uint8 RGB images, in their pixels; an ``rgbd``
    model needs each image's depth (H, W) [m] in ``depths_m``."""
    if depths_m is not None and len(depths_m) != len(colors):
        raise ValueError(f"{len(colors)} colour images but {len(depths_m)} depth images")
    images = [
        model_input(model.config, c, None if depths_m is None else depths_m[i]).to(device)
        for i, c in enumerate(colors)
    ]
    out = model(images)
    return [
        ImageDetections(
            d["boxes"].double().cpu().numpy(),
            d["scores"].double().cpu().numpy(),
            d["yaws"].double().cpu().numpy(),
        )
        for d in out
    ]


def evaluate(
    model: YawFasterRCNN,
    dataset: GraspDataset | Sequence[GraspSample],
    iou: float = 0.5,
    batch_size: int = 8,
    progress: bool = False,
) -> EvalResult:
    """Run ``model`` (set to eval mode) over ``dataset`` and score it (see the module)."""
    samples = list(dataset.samples if isinstance(dataset, GraspDataset) else dataset)
    device = next(model.parameters()).device
    model.eval()
    detections: list[ImageDetections] = []
    starts = range(0, len(samples), batch_size)
    for start in tqdm(starts, desc="evaluating", unit="batch", disable=not progress):
        batch = samples[start : start + batch_size]
        depths = [load_depth_m(s) for s in batch] if model.config.inputs == "rgbd" else None
        detections += detect(model, [load_color(s) for s in batch], device, depths)
    return score_detections(detections, [ImageLabel.of(s) for s in samples], iou)
