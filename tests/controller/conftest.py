"""The control loop on the sim rig (empty scene, fast pace), shared by the loop and skill tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from controller.daemon.skills import registry as skill_registry
from sim.backends.arm import SimArm
from sim.backends.force_torque import SimForceTorque
from tests.controller.loop_harness import Harness, make_loop, world_name


@pytest.fixture
def sim() -> Iterator[Harness]:
    world = world_name()
    arm = SimArm(world=world, scene="empty", pace="fast", seed=0).connect()
    sensor = SimForceTorque(world=world).connect()
    harness = make_loop(arm, sensor)
    yield harness
    harness.loop.arm.stop_control()
    sensor.close()
    arm.close()


@pytest.fixture(autouse=True)
def isolated_skill_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    """Skill types a test registers are gone after it: the registry is the test's own copy."""
    monkeypatch.setattr(skill_registry, "_registered", dict(skill_registry._registered))
