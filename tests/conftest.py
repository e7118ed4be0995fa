"""Test-wide settings: offscreen rendering on the CPU, and a sim world per test."""

import os
from collections.abc import Iterator

import pytest

from controller.ipc import records
from controller.ipc.ring import RecordRing
from tests.frame_ring import CAPACITY, H, W

os.environ.setdefault("MUJOCO_GL", "egl")  # before any test imports MuJoCo


@pytest.fixture
def frame_ring() -> Iterator[RecordRing]:
    """A frame ring as the I/O process makes one, for the cameras that write into it."""
    ring = RecordRing.create(records.frame_dtype(H, W), CAPACITY)
    yield ring
    ring.close()
    ring.unlink()
