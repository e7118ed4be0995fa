"""The compiled F/T frame change against the plain numpy it replaced."""

import numpy as np
from scipy.spatial.transform import Rotation

from controller.daemon.wrench_frame import wrench_in_base


def _pose(rng: np.random.Generator) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    pose[:3, 3] = rng.normal(size=3)
    return pose


def test_wrench_in_base_turns_the_axes_of_force_and_torque() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        ee_pose, ee_to_sensor = _pose(rng), _pose(rng)
        force, torque = rng.normal(size=3) * 10, rng.normal(size=3)
        rot = (ee_pose @ ee_to_sensor)[:3, :3]
        out, magnitude = wrench_in_base(ee_pose, ee_to_sensor, force, torque)
        np.testing.assert_allclose(out, np.concatenate([rot @ force, rot @ torque]), atol=1e-12)
        assert magnitude == np.float64(np.linalg.norm(force)).item() or np.isclose(
            magnitude, np.linalg.norm(force)
        )
