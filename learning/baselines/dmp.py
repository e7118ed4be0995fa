"""DMP baselines (RA-L Sec. VII-A): learn the demonstrated end-effector motion as a
Cartesian DMP (position and orientation) and replay it from the new grasp.

``DMP without force`` tracks the generated poses with a stiff impedance (position control).
``DMP with force`` adds the demonstrated force profile as feed-forward (position/force
control). Both generalise the DMP's way: start at the new grasp, with the goal moved by the
same offset as the start.
"""

from __future__ import annotations

import numpy as np
from movement_primitives.dmp import CartesianDMP
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from controller.trajectory import CartesianTrajectory
from drivers.spatial import quat_wxyz_from_xyzw, quat_xyzw_from_wxyz

#: Weights per dimension: enough to reproduce a few-second lock demonstration closely.
N_WEIGHTS = 40


def _pose_rows_wxyz(
    positions: NDArray[np.float64], rotations: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(N, 7) rows of position and quaternion (w, x, y, z), as movement_primitives uses."""
    quat_wxyz = quat_wxyz_from_xyzw(Rotation.from_matrix(rotations).as_quat())
    # Keep consecutive quaternions on one hemisphere so the DMP sees a continuous signal.
    for i in range(1, len(quat_wxyz)):
        if quat_wxyz[i] @ quat_wxyz[i - 1] < 0:
            quat_wxyz[i] *= -1
    return np.hstack([positions, quat_wxyz])


def dmp_trajectory(
    times_s: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    start_position: NDArray[np.float64],
    start_rotation: NDArray[np.float64],
    applied_forces: NDArray[np.float64] | None = None,
    dt_s: float = 0.01,
) -> CartesianTrajectory:
    """Fit a DMP to the demonstrated poses and roll it out from the new start.

    Args:
        times_s, positions, rotations: The demonstration: (N,), (N, 3) [m], (N, 3, 3).
        start_position, start_rotation: The new grasp (3,), (3, 3).
        applied_forces: (N, 3) [N] forces the demonstrator applied, replayed as feed-forward
            over the same normalised time (DMP with force), or None (DMP without force).
        dt_s: DMP integration step of the rollout [s].
    """
    t = np.asarray(times_s, dtype=np.float64) - float(times_s[0])
    rows = _pose_rows_wxyz(positions, rotations)
    dmp = CartesianDMP(
        execution_time=float(t[-1]), dt=dt_s, n_weights_per_dim=N_WEIGHTS, int_dt=0.001
    )
    dmp.imitate(t, rows)
    start = _pose_rows_wxyz(start_position[None, :], start_rotation[None, :, :])[0]
    goal = rows[-1].copy()
    goal[:3] = start[:3] + (rows[-1, :3] - rows[0, :3])
    # Orientation goal: the demonstrated change of orientation, applied to the new start.
    change = Rotation.from_matrix(rotations[-1]) * Rotation.from_matrix(rotations[0]).inv()
    goal_rot = change * Rotation.from_matrix(start_rotation)
    goal[3:] = quat_wxyz_from_xyzw(goal_rot.as_quat())
    dmp.configure(start_y=start, goal_y=goal)
    out_t, out_y = dmp.open_loop()
    rot = Rotation.from_quat(quat_xyzw_from_wxyz(out_y[:, 3:])).as_matrix()
    wrenches = None
    if applied_forces is not None:
        scaled = np.interp(out_t / out_t[-1], t / t[-1], np.arange(len(t)))
        force = np.column_stack(
            [np.interp(scaled, np.arange(len(t)), applied_forces[:, i]) for i in range(3)]
        )
        wrenches = np.hstack([force, np.zeros_like(force)])
    return CartesianTrajectory.resample(out_t, out_y[:, :3], rot, wrenches)
