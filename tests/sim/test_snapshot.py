"""The scene camera's pictures (sim.snapshot): the scene as it is now, rendered off the
loop, a new one after the world changes, and a bad size refused by name."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from sim.backends.arm import SimArm


@pytest.fixture()
def arm() -> Iterator[SimArm]:
    with SimArm(world="snapshot-test", scene="latch_lock_1", pace="fast", seed=0) as a:
        yield a


def test_a_snapshot_shows_the_scene_and_follows_the_lock(arm: SimArm) -> None:
    arm.reset_simulation(seed=0, start="free")  # the hand off the lock, so it may be moved
    _, before = arm.scene_snapshot(160, 120)
    assert before.shape == (120, 160, 3) and before.dtype == np.uint8
    assert before.std() > 10  # a scene, not a blank
    assert np.array_equal(before, arm.scene_snapshot(160, 120)[1])  # noiseless: same state
    arm.move_mechanism(0.08, -0.08, 0.6)  # a person pushes the lock aside
    _, after = arm.scene_snapshot(160, 120)
    assert np.abs(after.astype(int) - before.astype(int)).mean() > 1.0


def test_a_snapshot_of_a_bad_size_is_refused_naming_it(arm: SimArm) -> None:
    with pytest.raises(ValueError, match="4:3"):
        arm.scene_snapshot(100, 100)
