"""srv/sim/appearance against the shared daemon: a seeded look, the arm held where it was,
refusals that name the field, and the scene's own look back at the end."""

from __future__ import annotations

import time

import numpy as np
import pytest

from controller.client import RequestRejectedError, TetherClient
from sim.plugin.client import SimClient
from tests.integration.conftest import settle


def test_a_seeded_look_is_applied_and_undone_with_the_arm_held(
    robot: TetherClient, sim: SimClient
) -> None:
    before = settle(robot)
    try:
        start = time.monotonic()
        first = sim.appearance(seed=12, distractors=3)
        took_s = time.monotonic() - start
        assert first.randomized and first.seed == 12 and first.distractors == 3
        assert set(first.parts) == {"table", "mechanism", "background", "lighting", "camera"}
        assert "distractors" in first.applied and "lighting" in first.applied
        assert took_s < 20.0  # a model compile and a renderer restart (seconds on 2 cores)
        after = settle(robot)
        assert after.mode == "hold"
        assert np.abs(np.asarray(after.q) - np.asarray(before.q)).max() < 0.01
        again = sim.appearance(seed=12, distractors=3)
        assert dict(again.applied) == dict(first.applied)
        other = sim.appearance(seed=13, distractors=0, parts=["lighting"])
        assert list(other.parts) == ["lighting"] and other.distractors == 0
        fresh = sim.appearance(None, distractors=1)
        assert fresh.randomized and fresh.seed >= 0
    finally:
        own = sim.appearance(randomize=False)
    assert not own.randomized and not own.applied
    assert sim.scene() == "empty"


def test_a_bad_appearance_request_is_refused_naming_the_field(
    robot: TetherClient, sim: SimClient
) -> None:
    with pytest.raises(RequestRejectedError) as too_many:
        sim.appearance(seed=1, distractors=50)
    assert too_many.value.field == "distractors"
    with pytest.raises(RequestRejectedError) as bad_part:
        sim.appearance(seed=1, parts=["sky"])
    assert bad_part.value.field.startswith("parts")
    with pytest.raises(RequestRejectedError) as no_knob:  # the empty scene has no lock
        sim.appearance(seed=1, parts=["knob"])
    assert no_knob.value.field == "parts" and "knob" in str(no_knob.value)
    with pytest.raises(RequestRejectedError) as bad_seed:
        sim.appearance(seed=-1)
    assert bad_seed.value.field == "seed"
