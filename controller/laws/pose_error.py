"""Pose error between a target and the current end-effector pose, at loop rate.

The compiled kernels' forms (~1 µs) of ``drivers.spatial.rotation_error`` and
``drivers.spatial.pose_error``, which define the maths (and are what to call off the 1 kHz
path); ``tests/test_spatial.py`` checks that they agree."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from controller.laws import kernels


def rotation_error(
    target: NDArray[np.float64], current: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Rotation vector (3,) [rad] that turns ``current`` (3, 3) into ``target`` (3, 3), in the
    base frame: axis · angle of target · currentᵀ."""
    return kernels.rotation_error(  # type: ignore[no-any-return]
        np.ascontiguousarray(target, dtype=np.float64),
        np.ascontiguousarray(current, dtype=np.float64),
    )


def pose_error(target: NDArray[np.float64], current: NDArray[np.float64]) -> NDArray[np.float64]:
    """[position error (3) m; rotation error (3) rad] (6,) from ``current`` to ``target``,
    both (4, 4) poses in the base frame."""
    return kernels.pose_error(  # type: ignore[no-any-return]
        np.ascontiguousarray(target, dtype=np.float64),
        np.ascontiguousarray(current, dtype=np.float64),
    )
