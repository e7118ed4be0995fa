"""The shared world: reset, reload, and devices that follow it."""

from __future__ import annotations

import numpy as np
import pytest

from drivers.arm import ControlMode, JointVelocityCommand
from sim.backends.arm import SimArm
from sim.backends.force_torque import SimForceTorque
from sim.control import SimulationControl


def test_reset_restores_the_initial_state_and_reseeds() -> None:
    with SimArm(world="reset-a", pace="fast", seed=3) as arm:
        assert isinstance(arm, SimulationControl)
        start = arm.read_state().q
        arm.start_control(ControlMode.JOINT_VELOCITY)
        for _ in range(300):
            arm.read_once()
            arm.write_once(JointVelocityCommand(np.array([0.3, 0, 0, 0, 0, 0, 0])))
        arm.stop_control()
        assert abs(arm.read_state().q[0] - start[0]) > 0.05
        arm.reset_simulation(seed=11)
        assert np.allclose(arm.read_state().q, start)
        assert arm.read_state().time_s == 0.0
        assert arm.world.seed == 11


def test_load_scene_rebinds_attached_devices() -> None:
    with (
        SimArm(world="reload-a", pace="fast", seed=3) as arm,
        SimForceTorque(world="reload-a") as ft,
    ):
        old_model = arm.world.model
        arm.load_scene("empty", seed=4)
        assert arm.world.model is not old_model
        assert arm.scene_name == "empty"
        arm.start_control(ControlMode.JOINT_VELOCITY)
        for _ in range(5):
            arm.read_once()
            arm.write_once(JointVelocityCommand(np.zeros(7)))
        assert np.isfinite(ft.read().force_n).all()
        arm.stop_control()
        assert arm.ground_truth()["scene"] == "empty"


def test_an_unknown_scene_is_rejected_and_the_old_one_stays() -> None:
    with SimArm(world="reload-b", pace="fast", seed=3) as arm:
        with pytest.raises(ValueError, match="unknown scene"):
            arm.load_scene("no_such_scene")
        assert arm.scene_name == "empty"
        assert arm.read_state().q.shape == (7,)
