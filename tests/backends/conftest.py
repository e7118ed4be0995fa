"""Fixtures that run each suite test once per backend of the device kind."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from drivers.arm import Arm
from drivers.camera import RgbdCamera
from drivers.device import Device
from drivers.force_torque import ForceTorqueSensor
from drivers.gripper import Gripper
from tests.backends.factories import FACTORIES
from tests.real import standins


@pytest.fixture(scope="package", autouse=True)
def _release_standins() -> Iterator[None]:
    """The real backends' shared stand-ins end with this package, not with the session."""
    yield
    standins.release_shared()


def _connected(kind: str, name: str) -> Iterator[Device]:
    device = FACTORIES[kind][name]()
    device.connect()
    try:
        yield device
    finally:
        device.close()


@pytest.fixture(params=sorted(FACTORIES["arm"]))
def arm(request: pytest.FixtureRequest) -> Iterator[Arm]:
    yield from _connected("arm", request.param)  # type: ignore[misc]


@pytest.fixture(params=sorted(FACTORIES["gripper"]))
def gripper(request: pytest.FixtureRequest) -> Iterator[Gripper]:
    yield from _connected("gripper", request.param)  # type: ignore[misc]


@pytest.fixture(params=sorted(FACTORIES["force_torque"]))
def force_torque(request: pytest.FixtureRequest) -> Iterator[ForceTorqueSensor]:
    yield from _connected("force_torque", request.param)  # type: ignore[misc]


@pytest.fixture(params=sorted(FACTORIES["camera"]))
def camera(request: pytest.FixtureRequest) -> Iterator[RgbdCamera]:
    yield from _connected("camera", request.param)  # type: ignore[misc]


@pytest.fixture(params=sorted(FACTORIES["arm"]))
def arm_factory(request: pytest.FixtureRequest) -> object:
    return FACTORIES["arm"][request.param]
