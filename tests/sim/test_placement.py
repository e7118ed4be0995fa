"""Moving a mechanism mid-trial (``SimArm.move_mechanism``): the whole lock goes, turned about
its grasp and shifted, its joints with it; a reset puts it back; a move out of range, or
with the hand on the knob, is refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.backends.arm import SimArm


def _grasp_frame(arm: SimArm) -> np.ndarray:
    return np.array(arm.ground_truth()["grasp_frame"])


def test_the_lock_moves_turned_about_its_grasp_and_a_reset_puts_it_back() -> None:
    with SimArm(world="placement-a", scene="latch_lock_1", pace="fast", seed=1) as arm:
        arm.reset_simulation(1, start="free")
        before = _grasp_frame(arm)
        joints = arm.ground_truth()["joints"]
        moved_to = arm.move_mechanism(0.03, -0.02, math.radians(20.0))
        after = _grasp_frame(arm)
        assert np.allclose(after[:3, 3], before[:3, 3] + [0.03, -0.02, 0.0], atol=1e-9)
        assert np.allclose(moved_to, after[:3, 3])
        turn = math.degrees(
            math.atan2(after[1, 0], after[0, 0]) - math.atan2(before[1, 0], before[0, 0])
        )
        assert turn == pytest.approx(20.0, abs=1e-6)
        assert arm.ground_truth()["joints"] == pytest.approx(joints)  # closed as it was
        arm.reset_simulation(1, start="free")
        assert np.allclose(_grasp_frame(arm), before)


def test_a_bad_move_or_one_with_the_hand_on_the_knob_is_refused() -> None:
    with SimArm(world="placement-b", scene="latch_lock_1", pace="fast", seed=1) as arm:
        arm.reset_simulation(1)  # the hand closed on the knob
        with pytest.raises(ValueError, match="hand touches"):
            arm.move_mechanism(0.02, 0.0, 0.0)
        arm.reset_simulation(1, start="free")
        with pytest.raises(ValueError, match="dx_m"):
            arm.move_mechanism(0.5, 0.0, 0.0)
        with pytest.raises(ValueError, match="dyaw_rad"):
            arm.move_mechanism(0.0, 0.0, float("nan"))
    with SimArm(world="placement-c", scene="empty", pace="fast") as arm:
        with pytest.raises(ValueError, match="no mechanism"):
            arm.move_mechanism(0.01, 0.0, 0.0)
