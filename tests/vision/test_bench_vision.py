"""``tether bench vision`` runs the default (colour and depth) detector end to end and says
what it measured; the numbers themselves are the benchmark's, not a test's."""

from __future__ import annotations

import json

import pytest

from tether.cli import main


def test_the_vision_bench_reports_inference_training_and_the_reference(
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = ["bench", "vision", "--frames", "2", "--steps", "1", "--threads", "1", "--json"]
    assert main(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["inputs"] == "rgbd" and result["threads"] == 1
    assert 0 < result["inference_ms"]["p50"] <= result["inference_ms"]["p99"]
    assert result["train_step_s"] > 0 and result["host_reference"]["conv_ms"] > 0
    assert result["projected_training_min"] == pytest.approx(
        result["projected_epoch_min"] * result["epochs"], rel=0.02
    )
