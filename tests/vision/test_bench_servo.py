"""``tether bench servo`` times the servo's frames through a sim daemon and says what it
measured; an untrained detector costs what a trained one does, and what the servo then does
is no matter."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tether.cli import main


def test_the_servo_bench_times_frame_to_twist_beside_the_detector_and_the_reference(
    grasp_demo: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["bench", "servo", "--demo", str(grasp_demo), "--runs", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["trained_model"] is False and len(result["statuses"]) == 1
    latency = result["frame_to_twist_ms"]
    assert latency["count"] > 5 and 0 < latency["p50"] <= latency["p99"]
    assert result["detector_ms"]["count"] == 30 and result["host_reference"]["conv_ms"] > 0
