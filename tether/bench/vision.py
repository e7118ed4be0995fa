"""``tether bench vision``: what the grasp detector (``vision.detector``, default config)
costs on this host: inference per 320×240 frame, a training step at the training batch
size, and the training time that projects to for 2500 images.

In the same run, on the same threads, it times a fixed reference, a 3×3 convolution of 32 to
32 channels on a 160×120 map and a 512×512 matrix product, so numbers from two hosts compare
as ratios to their own reference. Torch's threads are the CPU count unless ``threads`` says
otherwise, and everything is measured again on one thread (``one_thread``): on a 2-core host
that other processes share, two threads were up to 6× slower than one (OpenMP's workers
spin waiting for a core that is busy), so the load average at the start is reported too.
Images are synthetic (a dark block on noise) and already decoded: PNG decoding (~2 ms a
frame) is not in the training step.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from vision.detector import DetectorConfig, build_detector, input_channels
from vision.training import TrainConfig, make_optimizer, train_step

FRAME_W, FRAME_H = 320, 240
#: The paper's dataset size, and the budgets the default detector is sized for.
DATASET_IMAGES = 2500
INFERENCE_BUDGET_MS = 60.0
TRAINING_BUDGET_MIN = 30.0


def _times_s(run: Callable[[], object], repeats: int, warmup: int) -> np.ndarray:
    for _ in range(warmup):
        run()
    times = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        run()
        times[i] = time.perf_counter() - t0
    return times


def host_reference() -> dict[str, float]:
    """The fixed conv [ms, GMAC/s] and matmul [GFLOP/s] of this host, median of 20."""
    conv = torch.nn.Conv2d(32, 32, 3, padding=1)
    x = torch.rand(1, 32, 120, 160)
    a, b = torch.rand(512, 512), torch.rand(512, 512)
    with torch.no_grad():
        conv_s = float(np.median(_times_s(lambda: conv(x), 20, 3)))
        matmul_s = float(np.median(_times_s(lambda: a @ b, 20, 3)))
    macs = 120 * 160 * 32 * 32 * 9
    return {
        "conv_ms": round(conv_s * 1e3, 3),
        "conv_gmac_per_s": round(macs / conv_s / 1e9, 2),
        "matmul_gflop_per_s": round(2 * 512**3 / matmul_s / 1e9, 2),
    }


def _frame(rng: np.random.Generator, x0: int, channels: int) -> torch.Tensor:
    """Colour noise (and inverse depth for a fourth channel) with a dark, near block."""
    image = torch.from_numpy(rng.uniform(0.3, 0.8, (channels, FRAME_H, FRAME_W)).astype(np.float32))
    image[:, 80:120, x0 : x0 + 60] = 0.05
    if channels == 4:
        image[3] = 0.3
        image[3, 80:120, x0 : x0 + 60] = 0.4
    return image


def _measure(threads: int, frames: int, steps: int, config: DetectorConfig) -> dict[str, Any]:
    """Inference and training-step times of a fresh detector on ``threads``."""
    torch.set_num_threads(threads)
    reference = host_reference()
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    train_config = TrainConfig()
    model = build_detector(config)
    model.eval()
    channels = input_channels(config)
    frame = [_frame(rng, 100, channels)]
    with torch.no_grad():
        infer_ms = _times_s(lambda: model(frame), frames, 5) * 1e3
    model.train()
    batch = [
        (
            _frame(rng, 40 + 40 * i, channels),
            {
                "boxes": torch.tensor([[40.0 + 40 * i, 80.0, 100.0 + 40 * i, 120.0]]),
                "labels": torch.tensor([1]),
                "yaws": torch.tensor([0.3 * i]),
            },
        )
        for i in range(train_config.batch_size)
    ]
    optimizer = make_optimizer(model, train_config)
    cpu = torch.device("cpu")
    step_s = float(
        np.median(
            _times_s(
                lambda: train_step(model, optimizer, batch, cpu, train_config.grad_clip_norm),
                steps,
                2,
            )
        )
    )
    epoch_min = math.ceil(DATASET_IMAGES / train_config.batch_size) * step_s / 60.0
    infer_p50 = float(np.percentile(infer_ms, 50))
    return {
        "threads": threads,
        "inference_ms": {
            "p50": round(infer_p50, 2),
            "p99": round(float(np.percentile(infer_ms, 99)), 2),
            "mean": round(float(infer_ms.mean()), 2),
        },
        "train_step_s": round(step_s, 4),
        "projected_epoch_min": round(epoch_min, 2),
        "projected_training_min": round(epoch_min * train_config.epochs, 2),
        "host_reference": reference,
        "inference_p50_over_conv_ref": round(infer_p50 / reference["conv_ms"], 2),
        "train_step_over_conv_ref": round(step_s * 1e3 / reference["conv_ms"], 2),
    }


def run_vision_bench(
    frames: int = 30, steps: int = 6, threads: int | None = None, backbone: str | None = None
) -> dict[str, Any]:
    """The numbers at ``threads`` (default: the CPU count) and, when that is more than one,
    at one thread as well, beside the host reference; the default detector, or the default
    with ``backbone``."""
    threads = threads or os.cpu_count() or 1
    load_1min = os.getloadavg()[0]
    config = DetectorConfig.model_validate({"backbone": backbone} if backbone else {})
    train_config = TrainConfig()
    main = _measure(threads, frames, steps, config)
    result: dict[str, Any] = {
        "load_average_1min": round(load_1min, 2),
        "backbone": config.backbone,
        "inputs": config.inputs,
        "network_input_px": [config.max_size_px, config.min_size_px],
        "frame_px": [FRAME_W, FRAME_H],
        "frames": frames,
        "batch_size": train_config.batch_size,
        "epochs": train_config.epochs,
        "dataset_images": DATASET_IMAGES,
        "inference_budget_ms": INFERENCE_BUDGET_MS,
        "training_budget_min": TRAINING_BUDGET_MIN,
        **main,
    }
    if threads > 1:
        result["one_thread"] = _measure(1, frames, steps, config)
    return result
