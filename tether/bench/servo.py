"""``tether bench servo``: camera frame to twist sent, for the grasp servo
(``vision.servo``) on a sim daemon of its own at real-time pace, from a free start.

Each frame's time runs from its colour image's arrival in this process to its twist handed
to zenoh: decoding, pairing with depth, the detector, the grasp pose, the law and the send.
In the same run it times the detector alone on the frames' size (its share), and the fixed
conv reference of ``tether bench vision`` (so hosts compare as ratios). Without ``--model``
the detector is a fresh, untrained one of the default config: it costs the same, finds
nothing, and the servo holds, so only the timing means anything then.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from controller.client import TetherClient
from tether.bench.vision import host_reference
from tether.daemon_process import DaemonProcess
from vision.camera_feed import CameraFeed
from vision.detector import build_detector
from vision.grasp_demo import load_grasp_demonstration
from vision.servo import ModelDetector, latency_ms, servo_to_pregrasp
from vision.servo_law import ServoConfig
from vision.training import load_model


def _percentiles(values_ms: list[float]) -> dict[str, float | None]:
    return {**latency_ms(values_ms), "count": len(values_ms)}


def run_servo_bench(demo_path: Path, model_path: Path | None, runs: int) -> dict[str, Any]:
    """``runs`` servo runs (each from its own free start) and what they timed."""
    torch.set_num_threads(1)
    demo = load_grasp_demonstration(demo_path)
    model = load_model(model_path)[0] if model_path else build_detector().eval()
    detector = ModelDetector(model)
    scene, seed = demo.metadata.get("scene", "latch_lock_1"), demo.metadata.get("seed", "0")
    latencies: list[float] = []
    inference: list[float] = []
    statuses: list[str] = []
    load_1min = os.getloadavg()[0]
    own = ("--scene", scene, "--seed", seed, "--camera-hz", "15")
    with DaemonProcess(own) as daemon, TetherClient(transport=daemon.transport) as client:
        with client.control(), CameraFeed(client.session, client.keys) as feed:
            for run in range(runs):
                client.extension("sim").reset(seed=1000 + run, start="free")
                client.set_mode("hold")
                config = ServoConfig(give_up_s=2.0)
                result = servo_to_pregrasp(client, feed, detector, demo, config, timeout_s=10.0)
                latencies += result.frame_to_twist_ms
                statuses.append(result.status)
            frame = feed.frame(timeout_s=5.0)
            for _ in range(30):
                began = time.perf_counter()
                detector(frame, np.eye(4))
                inference.append((time.perf_counter() - began) * 1e3)
    reference = host_reference()
    frame_to_twist = _percentiles(latencies)
    p50 = frame_to_twist["p50"]
    return {
        "load_average_1min": round(load_1min, 2),
        "trained_model": model_path is not None,
        "runs": runs,
        "statuses": statuses,
        "frame_to_twist_ms": frame_to_twist,
        "detector_ms": _percentiles(inference),
        "host_reference": reference,
        "frame_to_twist_p50_over_conv_ref": (
            None if p50 is None else round(p50 / reference["conv_ms"], 2)
        ),
    }
