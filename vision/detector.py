"""The grasp detector of the augmentation paper (Sec. IV): a Faster R-CNN with one class
("grasp") and a layer that estimates the grasp's yaw ψ for each detection.

The input is colour and depth (``inputs="rgbd"``, the default): a fourth channel of inverse
depth, ``DEPTH_REFERENCE_M / z``, which is proportional to the size in pixels of whatever is
at depth z, so a box is sized by how far the grasp is. From colour alone the detector sized
boxes by how thick the knob looked, which on latch lock 1 stood for the distance: on lock 2
(a thicker knob) its boxes came out 14–19 % too large, on lock 3 (a thinner one) 10 % too
small, and AP50 there was 0.64–0.80. With the depth channel, on the same training and test
sets, all three locks score 0.99 or more (the README's "Visual augmentation and the grasp
detector"); the paper's closing remark points the same way, its lock 3 failures being for
want of 3-D information. Training punches holes in the depth (``vision.training``), without
which the detector failed wherever the depth did. ``inputs="rgb"`` keeps the paper's
colour-only network.

The yaw head is a small MLP on the box head's features of a region. It predicts
(cos 2ψ, sin 2ψ), so ψ and ψ + π (the same grasp for a parallel gripper) are one output by
construction; ψ = atan2(s, c) / 2, wrapped to [-π/2, π/2). Its loss is smooth-L1 on that
vector, so it has the same symmetry.

Sized for a 2-core CPU: ``fasterrcnn_mobilenet_v3_large_320_fpn`` takes ~120 ms per
inference and ~1.9 s per training step at batch 2 there, against budgets of 60 ms a frame and
30 minutes for all of training on 2500 images. The default is a plain CNN of five 3×3
conv-BN-ReLU layers (16-32-32-64-64 channels) to one stride-8 map, on the frame halved to
160×120 (anchors 16-64 px there, 32-128 px in the frame, 3 ratios); few proposals (300 → 64
at training, 150 → 32 at inference), 32 sampled regions per image, RoIAlign with one sample
per cell (its CPU backward was a third of a step with torchvision's two), and a 256-wide box
head. ``tether bench vision`` on the shared 2-core host (torch 2.14.1, one thread, load
average ~3; each step at batch 4, images decoded):

==========================  =============  ================  ==============================
backbone (160×120 input)    inference p50  train step, bs 4  2500 images: epoch, 8 epochs
==========================  =============  ================  ==============================
compact (the default)       29 ms          0.23 s            2.4 min, 19 min
mobilenet_v3_small to /16   64 ms          0.50 s            5.2 min, 42 min
==========================  =============  ================  ==============================

On a quieter moment the compact one took 16 ms and 0.14 s. Keeping the full 320×240 frame
(stride-8 map of 40×30) cost 28-39 ms and 0.35 s a step. Two threads on that host were 5-6×
slower than one whenever another process was busy (OpenMP's workers spin for a core that is
taken), which is why the bench reports both. Every model here is trained from scratch (no
pretrained weights can be had).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import torch
from pydantic import Field
from torch import Tensor, nn
from torchvision.models import mobilenet_v3_small
from torchvision.models.detection import FasterRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.roi_heads import RoIHeads, fastrcnn_loss
from torchvision.ops import MultiScaleRoIAlign

from drivers.schema import Count, Finite, Model

#: Background and "grasp".
NUM_CLASSES = 2
#: The inverse-depth channel is this over the depth [m]: 1 at 0.1 m, 0.25 at the cone's
#: farthest 0.4 m (``vision/cone.py``).
DEPTH_REFERENCE_M = 0.1
#: Per-channel input normalization: ImageNet's colour statistics (torchvision's default),
#: then the inverse depth's over the cone's distances.
IMAGE_MEAN = (0.485, 0.456, 0.406, 0.35)
IMAGE_STD = (0.229, 0.224, 0.225, 0.15)

Fraction = Annotated[Finite, Field(gt=0.0, le=1.0)]
Threshold = Annotated[Finite, Field(ge=0.0, le=1.0)]


class DetectorConfig(Model):
    """The detector's architecture and its sampling and suppression settings."""

    #: ``rgbd``: colour and inverse depth (``depth_channel``), so a box's size in pixels
    #: follows from how far the grasp is, not from how large the knob looks; ``rgb``: the
    #: paper's colour alone.
    inputs: Literal["rgb", "rgbd"] = "rgbd"
    #: ``compact``: a plain 5-layer CNN to stride 8; ``mobilenet_v3_small``: its features
    #: to stride 16.
    backbone: Literal["compact", "mobilenet_v3_small"] = "compact"
    #: The network's input: the shorter side is scaled to ``min_size_px`` unless the longer
    #: would exceed ``max_size_px`` (torchvision's rule); 240/320 keeps a 320×240 frame as is.
    #: 120/160 halves a 320×240 frame (boxes come back in the frame's pixels).
    min_size_px: Count = 120
    max_size_px: Count = 160
    #: Anchor sides on the network's input [px] (so 32-128 px of a 320×240 frame), all at
    #: the one stride-8 feature map.
    anchor_sizes_px: tuple[Count, ...] = (16, 32, 64)
    anchor_aspect_ratios: tuple[Annotated[Finite, Field(gt=0)], ...] = (0.5, 1.0, 2.0)
    rpn_pre_nms_top_n_train: Count = 300
    rpn_post_nms_top_n_train: Count = 64
    rpn_pre_nms_top_n_test: Count = 150
    rpn_post_nms_top_n_test: Count = 32
    rpn_nms_iou: Threshold = 0.7
    rpn_batch_size_per_image: Count = 64
    rpn_positive_fraction: Fraction = 0.5
    #: Regions sampled per image for the box and yaw heads at training.
    box_batch_size_per_image: Count = 32
    box_positive_fraction: Fraction = 0.25
    box_nms_iou: Threshold = 0.5
    box_detections_per_image: Count = 10
    #: Detections below this score are dropped at inference.
    score_threshold: Threshold = 0.05
    #: Width of the box head's two fully connected layers, and of the yaw MLP's hidden layer.
    box_head_width: Count = 256
    yaw_head_width: Count = 128
    #: Side of the pooled region [cells] fed to the box head.
    roi_output_size: Count = 7
    #: Bilinear samples per pooled cell and axis; 1 keeps RoIAlign's backward (the single
    #: dearest op of a training step on the CPU) a quarter of torchvision's 2.
    roi_sampling_ratio: Count = 1
    #: Weight of the yaw loss beside the box losses.
    yaw_loss_weight: Annotated[Finite, Field(ge=0.0)] = 1.0


def _conv_bn_relu(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class CompactBackbone(nn.Sequential):
    """Five 3×3 conv-BN-ReLU layers to one stride-8 map of ``out_channels`` channels."""

    def __init__(self, in_channels: int = 3, out_channels: int = 64) -> None:
        widths = [(in_channels, 16, 2), (16, 32, 2), (32, 32, 1), (32, out_channels, 2)]
        widths += [(out_channels, out_channels, 1)]
        super().__init__(*(_conv_bn_relu(i, o, s) for i, o, s in widths))
        self.out_channels = out_channels


class MobileNetSmallBackbone(nn.Sequential):
    """MobileNetV3-small's features up to stride 16 (48 channels), from scratch."""

    def __init__(self, in_channels: int = 3) -> None:
        features = mobilenet_v3_small(weights=None).features
        layers = list(features.children())[:9]
        first = layers[0][0]  # the stem's 3×3 stride-2 conv, widened to the input's channels
        layers[0][0] = nn.Conv2d(in_channels, first.out_channels, 3, 2, 1, bias=False)
        super().__init__(*layers)
        self.out_channels = 48


def build_backbone(name: str, in_channels: int = 3) -> CompactBackbone | MobileNetSmallBackbone:
    if name == "compact":
        return CompactBackbone(in_channels)
    if name == "mobilenet_v3_small":
        return MobileNetSmallBackbone(in_channels)
    raise ValueError(f"backbone {name!r}: not one of compact, mobilenet_v3_small")


def yaw_from_vector(vector: Tensor) -> Tensor:
    """(N, 2) predictions (cos 2ψ, sin 2ψ) -> (N,) ψ [rad] in [-π/2, π/2)."""
    psi = 0.5 * torch.atan2(vector[:, 1], vector[:, 0])
    return torch.remainder(psi + 0.5 * math.pi, math.pi) - 0.5 * math.pi


def yaw_vector(yaw_rad: Tensor) -> Tensor:
    """(N,) ψ [rad] -> (N, 2) (cos 2ψ, sin 2ψ): the same for ψ and ψ + π."""
    return torch.stack((torch.cos(2.0 * yaw_rad), torch.sin(2.0 * yaw_rad)), dim=1)


def yaw_loss(predicted: Tensor, target_yaw_rad: Tensor) -> Tensor:
    """Smooth-L1 between (N, 2) predicted vectors and the targets' (cos 2ψ, sin 2ψ), summed
    over the two components and averaged over the N regions (0 with a graph when N = 0)."""
    if predicted.shape[0] == 0:
        return predicted.sum() * 0.0
    target = yaw_vector(target_yaw_rad.to(predicted.dtype))
    return (
        nn.functional.smooth_l1_loss(predicted, target, beta=0.1, reduction="sum")
        / predicted.shape[0]
    )


class YawHead(nn.Module):
    """An MLP from the box head's features to (cos 2ψ, sin 2ψ)."""

    def __init__(self, in_features: int, width: int) -> None:
        super().__init__()
        self.layers = nn.Sequential(
            nn.Linear(in_features, width), nn.ReLU(inplace=True), nn.Linear(width, 2)
        )

    def forward(self, features: Tensor) -> Tensor:
        return self.layers(features)  # type: ignore[no-any-return]


class YawRoIHeads(RoIHeads):
    """torchvision's RoIHeads with a yaw head beside the box predictor, as its mask and
    keypoint branches sit beside it: the parent matches and samples the proposals, and its
    box loss and post-processing are used unchanged.

    Targets carry ``"yaws"`` (K,) [rad] beside ``"boxes"`` and ``"labels"``; detections
    carry ``"yaws"`` (D,) [rad] in [-π/2, π/2).
    """

    def __init__(
        self, *args: object, yaw_head: YawHead, yaw_loss_weight: float, **kwargs: object
    ) -> None:
        super().__init__(*args, **kwargs)
        self.yaw_head = yaw_head
        self.yaw_loss_weight = yaw_loss_weight

    def forward(
        self,
        features: dict[str, Tensor],
        proposals: list[Tensor],
        image_shapes: list[tuple[int, int]],
        targets: list[dict[str, Tensor]] | None = None,
    ) -> tuple[list[dict[str, Tensor]], dict[str, Tensor]]:
        if self.training:
            return [], self._training_losses(features, proposals, image_shapes, targets)
        box_features = self.box_head(self.box_roi_pool(features, proposals, image_shapes))
        class_logits, box_regression = self.box_predictor(box_features)
        boxes, scores, labels = self.postprocess_detections(
            class_logits, box_regression, proposals, image_shapes
        )
        # The final boxes differ from the proposals they came from, so pool them again.
        final_features = self.box_head(self.box_roi_pool(features, boxes, image_shapes))
        yaws = yaw_from_vector(self.yaw_head(final_features)).split([len(b) for b in boxes])
        result = [
            {"boxes": b, "labels": lab, "scores": s, "yaws": y}
            for b, lab, s, y in zip(boxes, labels, scores, yaws, strict=True)
        ]
        return result, {}

    def _training_losses(
        self,
        features: dict[str, Tensor],
        proposals: list[Tensor],
        image_shapes: list[tuple[int, int]],
        targets: list[dict[str, Tensor]] | None,
    ) -> dict[str, Tensor]:
        if targets is None or not all("yaws" in t for t in targets):
            raise ValueError("training needs targets with boxes, labels and yaws")
        proposals, matched_idxs, labels, regression_targets = self.select_training_samples(
            proposals, targets
        )
        box_features = self.box_head(self.box_roi_pool(features, proposals, image_shapes))
        class_logits, box_regression = self.box_predictor(box_features)
        loss_classifier, loss_box_reg = fastrcnn_loss(
            class_logits, box_regression, labels, regression_targets
        )
        # Only regions matched to a grasp (label > 0) have a yaw to learn.
        positive = torch.cat(labels) > 0
        target_yaws = torch.cat(
            [
                t["yaws"][m] if len(t["yaws"]) else t["yaws"].new_zeros(len(m))
                for t, m in zip(targets, matched_idxs, strict=True)
            ]
        )
        predicted = self.yaw_head(box_features[positive])
        loss_yaw = yaw_loss(predicted, target_yaws[positive])
        return {
            "loss_classifier": loss_classifier,
            "loss_box_reg": loss_box_reg,
            "loss_yaw": self.yaw_loss_weight * loss_yaw,
        }


class YawFasterRCNN(FasterRCNN):
    """A FasterRCNN whose ROI heads are ``YawRoIHeads``; built by ``build_detector``.

    ``model(images)`` in eval mode gives per image ``boxes`` (D, 4) [px, x_min y_min x_max
    y_max], ``scores`` (D,), ``labels`` (D,) and ``yaws`` (D,) [rad]; in training mode,
    ``model(images, targets)`` gives the losses, ``loss_yaw`` among them.
    """

    backbone: nn.Module
    roi_heads: YawRoIHeads

    def __init__(self, config: DetectorConfig) -> None:
        backbone = build_backbone(config.backbone, input_channels(config))
        anchors = AnchorGenerator(
            sizes=(tuple(config.anchor_sizes_px),),
            aspect_ratios=(tuple(config.anchor_aspect_ratios),),
        )
        pool = MultiScaleRoIAlign(
            ["0"], output_size=config.roi_output_size, sampling_ratio=config.roi_sampling_ratio
        )
        pooled = backbone.out_channels * config.roi_output_size**2
        box_head = TwoMLPHead(pooled, config.box_head_width)
        predictor = FastRCNNPredictor(config.box_head_width, NUM_CLASSES)
        super().__init__(
            backbone,
            min_size=config.min_size_px,
            max_size=config.max_size_px,
            rpn_anchor_generator=anchors,
            rpn_pre_nms_top_n_train=config.rpn_pre_nms_top_n_train,
            rpn_post_nms_top_n_train=config.rpn_post_nms_top_n_train,
            rpn_pre_nms_top_n_test=config.rpn_pre_nms_top_n_test,
            rpn_post_nms_top_n_test=config.rpn_post_nms_top_n_test,
            rpn_nms_thresh=config.rpn_nms_iou,
            rpn_batch_size_per_image=config.rpn_batch_size_per_image,
            rpn_positive_fraction=config.rpn_positive_fraction,
            box_roi_pool=pool,
            box_head=box_head,
            box_predictor=predictor,
            image_mean=IMAGE_MEAN[: input_channels(config)],
            image_std=IMAGE_STD[: input_channels(config)],
        )
        self.roi_heads = YawRoIHeads(
            pool,
            box_head,
            predictor,
            0.5,  # fg_iou_thresh: torchvision's
            0.5,  # bg_iou_thresh
            config.box_batch_size_per_image,
            config.box_positive_fraction,
            None,  # bbox_reg_weights: torchvision's (10, 10, 5, 5)
            config.score_threshold,
            config.box_nms_iou,
            config.box_detections_per_image,
            yaw_head=YawHead(config.box_head_width, config.yaw_head_width),
            yaw_loss_weight=config.yaw_loss_weight,
        )
        self.config = config


def build_detector(config: DetectorConfig | None = None) -> YawFasterRCNN:
    """A fresh, untrained detector (random weights) for ``config`` (default: the defaults)."""
    return YawFasterRCNN(config or DetectorConfig())


def input_channels(config: DetectorConfig) -> int:
    """3 for ``rgb``, 4 for ``rgbd``."""
    return 4 if config.inputs == "rgbd" else 3


def depth_channel(depth_m: np.ndarray) -> Tensor:
    """(H, W) depth [m] -> (H, W) float32 inverse depth ``DEPTH_REFERENCE_M / z`` clipped to
    [0, 1]; 0 where there is none (NaN, 0, negative or inf: as if far away). Inverse depth is
    proportional to the size in pixels of anything at that depth, which is what a box's
    regression needs."""
    z = np.asarray(depth_m, dtype=np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = np.float32(DEPTH_REFERENCE_M) / z
    inverse[~np.isfinite(inverse) | (inverse < 0)] = 0.0
    return torch.from_numpy(np.minimum(inverse, 1.0, out=inverse))


def to_image_tensor(color: np.ndarray, depth_m: np.ndarray | None = None) -> Tensor:
    """(H, W, 3) uint8 RGB -> (3, H, W) float32 in [0, 1], the detector's input; with
    ``depth_m`` (H, W) [m], a fourth channel of ``depth_channel`` for an ``rgbd`` model."""
    # A copy: a decoded image may be read-only, and torch wants to own what it wraps.
    image = torch.from_numpy(np.array(color, dtype=np.uint8)).permute(2, 0, 1).float() / 255.0
    if depth_m is None:
        return image
    if np.shape(depth_m) != tuple(image.shape[1:]):
        raise ValueError(
            f"depth is {np.shape(depth_m)}, the colour image {tuple(image.shape[1:])} (H, W)"
        )
    return torch.cat((image, depth_channel(depth_m)[None]))


def model_input(config: DetectorConfig, color: np.ndarray, depth_m: np.ndarray | None) -> Tensor:
    """The input tensor a detector of ``config`` takes; an ``rgbd`` one needs the depth."""
    if config.inputs == "rgb":
        return to_image_tensor(color)
    if depth_m is None:
        raise ValueError("this detector's inputs are rgbd: give it the depth image too")
    return to_image_tensor(color, depth_m)
