"""The F/T sample in the robot's base frame, for the loop's tick (compiled with numba).

In numpy this was a 4×4 product, two 3×3 products, a concatenation and a norm: six array
calls (some 8 µs a tick) for 45 multiplications.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray


def wrench_in_base(
    ee_pose: NDArray[np.float64],
    ee_to_sensor: NDArray[np.float64],
    force_n: NDArray[np.float64],
    torque_nm: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float]:
    """([force; torque] (6,) in the base frame, the force's magnitude [N]) of a sample taken
    in the sensor frame, with the hand at ``ee_pose`` (4, 4) and the sensor at
    ``ee_to_sensor`` (4, 4) from the end effector. The torque stays about the sensor's
    origin: only the axes turn."""
    out = np.empty(6)
    magnitude = _rotate(ee_pose, ee_to_sensor, force_n, torque_nm, out)
    return out, float(magnitude)


@njit(cache=True)
def _rotate(ee_pose, ee_to_sensor, force, torque, out):
    rot = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            rot[i, j] = (
                ee_pose[i, 0] * ee_to_sensor[0, j]
                + ee_pose[i, 1] * ee_to_sensor[1, j]
                + ee_pose[i, 2] * ee_to_sensor[2, j]
            )
    for i in range(3):
        out[i] = rot[i, 0] * force[0] + rot[i, 1] * force[1] + rot[i, 2] * force[2]
        out[3 + i] = rot[i, 0] * torque[0] + rot[i, 1] * torque[1] + rot[i, 2] * torque[2]
    return np.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2)
