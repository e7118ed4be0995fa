"""The grasp detector: its losses on a tiny batch, what it returns at inference, the yaw's
π-symmetry, and that a few steps on two images teach it something."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from vision.detector import (
    DetectorConfig,
    YawFasterRCNN,
    build_detector,
    depth_channel,
    model_input,
    yaw_from_vector,
    yaw_loss,
    yaw_vector,
)

H, W = 240, 320


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)  # a shared 2-core host: two threads can be 10x slower
    torch.manual_seed(0)


def _batch(yaws: tuple[float, ...] = (0.3, -1.0)) -> tuple[list[torch.Tensor], list[dict]]:
    images, targets = [], []
    for i, yaw in enumerate(yaws):
        image = torch.rand(4, H, W) * 0.3 + 0.5  # colour, then inverse depth
        x0, y0 = 60 + 80 * i, 70
        image[:, y0 : y0 + 40, x0 : x0 + 60] = 0.05  # a dark "knob"
        image[3, y0 : y0 + 40, x0 : x0 + 60] = 0.9  # nearer than what is around it
        images.append(image)
        targets.append(
            {
                "boxes": torch.tensor([[x0, y0, x0 + 60.0, y0 + 40.0]]),
                "labels": torch.tensor([1]),
                "yaws": torch.tensor([yaw]),
            }
        )
    return images, targets


def _negative() -> dict[str, torch.Tensor]:
    return {
        "boxes": torch.zeros((0, 4)),
        "labels": torch.zeros((0,), dtype=torch.int64),
        "yaws": torch.zeros((0,)),
    }


def test_training_losses_are_finite_include_the_yaw_and_backpropagate() -> None:
    model = build_detector()
    model.train()
    images, targets = _batch()
    losses = model(images, targets)
    assert {"loss_classifier", "loss_box_reg", "loss_objectness", "loss_rpn_box_reg"} <= set(losses)
    assert "loss_yaw" in losses
    assert all(torch.isfinite(v) for v in losses.values())
    assert losses["loss_yaw"] > 0
    _total(losses).backward()
    yaw_grad = next(model.roi_heads.yaw_head.parameters()).grad
    stem_grad = next(model.backbone.parameters()).grad  # the first conv
    assert yaw_grad is not None and yaw_grad.abs().sum() > 0
    assert stem_grad is not None and stem_grad.abs().sum() > 0


def test_images_without_a_grasp_train_as_negatives_with_no_yaw_loss() -> None:
    model = build_detector()
    model.train()
    images, _ = _batch()
    losses = model(images, [_negative(), _negative()])
    assert losses["loss_yaw"] == 0
    assert all(torch.isfinite(v) for v in losses.values())
    _total(losses).backward()  # the zero yaw loss still has a graph


def test_training_without_yaws_is_refused() -> None:
    model = build_detector()
    model.train()
    images, targets = _batch()
    for t in targets:
        del t["yaws"]
    with pytest.raises(ValueError, match="yaws"):
        model(images, targets)


def test_inference_gives_boxes_scores_and_wrapped_yaws_per_image() -> None:
    model = build_detector(DetectorConfig(score_threshold=0.0))
    model.eval()
    images, _ = _batch()
    with torch.no_grad():
        out = model(images)
    assert len(out) == 2
    for det in out:
        n = len(det["boxes"])
        assert n > 0  # untrained, with no threshold: something is found
        assert det["boxes"].shape == (n, 4)
        assert det["scores"].shape == det["yaws"].shape == det["labels"].shape == (n,)
        assert torch.all((det["yaws"] >= -math.pi / 2) & (det["yaws"] < math.pi / 2))
        # Boxes come back in the frame's pixels although the network sees half of it.
        assert torch.all(det["boxes"][:, 2] <= W) and torch.all(det["boxes"][:, 3] <= H)


def test_an_image_with_nothing_found_gets_empty_yaws() -> None:
    model = build_detector(DetectorConfig(score_threshold=1.0)).eval()
    with torch.no_grad():
        out = model([torch.rand(4, H, W), torch.rand(4, 200, 300)])
    assert [len(d["yaws"]) for d in out] == [0, 0]
    assert out[0]["boxes"].shape == (0, 4)


def test_the_yaw_loss_is_the_same_for_a_yaw_and_the_yaw_turned_by_pi() -> None:
    predicted = torch.randn(16, 2)
    yaws = torch.linspace(-3.0, 3.0, 16)
    for turn in (math.pi, -math.pi, 2 * math.pi):
        assert torch.allclose(yaw_loss(predicted, yaws), yaw_loss(predicted, yaws + turn))
    assert not torch.allclose(yaw_loss(predicted, yaws), yaw_loss(predicted, yaws + 0.5))


def test_the_yaw_vector_round_trips_to_the_wrapped_yaw() -> None:
    yaws = torch.linspace(-6.0, 6.0, 101, dtype=torch.float64)
    back = yaw_from_vector(yaw_vector(yaws))
    wrapped = torch.remainder(yaws + math.pi / 2, math.pi) - math.pi / 2
    assert torch.allclose(back, wrapped, atol=1e-9)
    assert torch.all((back >= -math.pi / 2) & (back < math.pi / 2))
    assert torch.allclose(yaw_from_vector(yaw_vector(yaws + math.pi)), back, atol=1e-9)


def test_an_empty_set_of_regions_has_zero_yaw_loss() -> None:
    predicted = torch.zeros((0, 2), requires_grad=True)
    loss = yaw_loss(predicted, torch.zeros(0))
    assert loss == 0
    loss.backward()


def test_the_config_refuses_unknown_keys_and_backbones() -> None:
    with pytest.raises(ValidationError):
        DetectorConfig.model_validate({"backbon": "compact"})
    with pytest.raises(ValidationError):
        DetectorConfig.model_validate({"backbone": "resnet50"})


def test_the_mobilenet_backbone_builds_and_trains_a_step() -> None:
    model = build_detector(DetectorConfig(backbone="mobilenet_v3_small"))
    assert isinstance(model, YawFasterRCNN)
    model.train()
    images, targets = _batch()
    losses = model(images, targets)
    _total(losses).backward()
    assert all(torch.isfinite(v) for v in losses.values())


def test_a_few_steps_on_two_images_lower_the_losses() -> None:
    model = build_detector()
    model.train()
    images, targets = _batch()
    optimizer = torch.optim.AdamW(model.parameters(), lr=2e-3)
    first: dict[str, float] = {}
    last: dict[str, float] = {}
    for step in range(25):
        losses = model(images, targets)
        optimizer.zero_grad()
        _total(losses).backward()
        optimizer.step()
        values = {k: float(v.detach()) for k, v in losses.items()}
        first = values if step == 0 else first
        last = values
    assert last["loss_yaw"] < 0.5 * first["loss_yaw"]
    assert sum(last.values()) < 0.7 * sum(first.values())


def test_the_depth_channel_is_inverse_depth_with_holes_as_far() -> None:
    depth = np.array([[0.1, 0.2, 0.4], [0.05, 0.0, np.nan], [np.inf, -1.0, 1.0]])
    channel = depth_channel(depth).numpy()
    expected = np.array([[1.0, 0.5, 0.25], [1.0, 0.0, 0.0], [0.0, 0.0, 0.1]], np.float32)
    assert np.allclose(channel, expected)


def test_an_rgbd_detector_needs_the_depth_and_an_rgb_one_ignores_it() -> None:
    color = np.zeros((H, W, 3), np.uint8)
    with pytest.raises(ValueError, match="depth"):
        model_input(DetectorConfig(), color, None)
    with pytest.raises(ValueError, match=r"\(H, W\)"):
        model_input(DetectorConfig(), color, np.ones((H, W - 1)))
    assert model_input(DetectorConfig(), color, np.full((H, W), 0.2)).shape == (4, H, W)
    assert model_input(DetectorConfig(inputs="rgb"), color, None).shape == (3, H, W)


def test_a_colour_only_detector_takes_three_channels() -> None:
    model = build_detector(DetectorConfig(inputs="rgb"))
    model.train()
    images, targets = _batch()
    losses = model([image[:3] for image in images], targets)
    assert all(torch.isfinite(v) for v in losses.values())
    with pytest.raises(RuntimeError):
        model(images, targets)  # four channels into a three-channel stem


def _total(losses: dict[str, torch.Tensor]) -> torch.Tensor:
    """The losses' sum, a tensor (``sum`` starts from the int 0)."""
    return torch.stack(list(losses.values())).sum()
