"""One grasp demonstration, recorded through the daemon as ``tether demo record --grasp``
does, for the tests of what is built on it (collection, the servo)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.vision.demo_setup import SCENE, SEED
from tether.demos.record import record_demo


@pytest.fixture(scope="session")
def grasp_demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "grasp.mcap"
    summary = record_demo(SCENE, "expert", out, seed=SEED, task="grasp")
    assert summary.opened  # the fingers closed on the knob
    return out
