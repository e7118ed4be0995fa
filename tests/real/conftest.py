"""Fixtures for the real backends' own tests: their wire-level stand-ins.

Each fixture skips, with the reason, when the stand-in's packages are missing.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

from tests.real import standins
from tests.real.standin_netft import FakeNetFt


@pytest.fixture(scope="package", autouse=True)
def _release_standins() -> Iterator[None]:
    """The shared stand-ins end with this package, not with the session."""
    yield
    standins.release_shared()


@pytest.fixture(scope="session")
def franky_sim() -> standins.FrankySim:
    """The shared franky-sim server."""
    try:
        return standins.shared_franky_sim()
    except standins.StandinUnavailableError as exc:
        pytest.skip(str(exc))


@pytest.fixture
def disposable_franky_sim() -> Iterator[standins.FrankySim]:
    """A franky-sim server of this test's own, free to be killed."""
    try:
        sim = standins.FrankySim(standins.DISPOSABLE_ROBOT_HOST)
    except standins.StandinUnavailableError as exc:
        pytest.skip(str(exc))
    try:
        yield sim
    finally:
        sim.stop()


@pytest.fixture
def fake_netft() -> Iterator[FakeNetFt]:
    with FakeNetFt(rate_hz=1000.0) as box:
        yield box


@pytest.fixture
def fake_ati_can() -> Iterator[Any]:
    try:
        standins.require("can")
    except standins.StandinUnavailableError as exc:
        pytest.skip(str(exc))
    from tests.real.standin_ati_can import FakeAtiCanBoard  # noqa: PLC0415

    with FakeAtiCanBoard() as board:
        yield board
