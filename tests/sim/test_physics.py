"""The rig is physics: kinematics, sensing and limits checked against known answers."""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest

from controller.laws import CartesianImpedance, ModelTerms
from drivers.arm import ControlMode, JointVelocityCommand, TorqueCommand
from drivers.panda.kinematics import flange_pose, pose_jacobian
from drivers.panda.limits import PANDA_LIMITS
from sim.backends.arm import SimArm
from sim.backends.camera import SimCamera
from sim.backends.force_torque import NOISE_BLOCK_SAMPLES, SimForceTorque
from sim.rig.hand import flange_to_ee
from sim.rig.names import RigNames
from sim.world import SimWorld

_names = itertools.count()


@pytest.fixture
def world_name() -> str:
    return f"physics-{next(_names)}"


@pytest.fixture
def arm(world_name: str) -> Iterator[SimArm]:
    with SimArm(world=world_name, pace="fast", seed=1) as device:
        yield device


def test_forward_kinematics_matches_the_dh_chain() -> None:
    world = SimWorld(pace="fast", seed=0)
    m, d = world.model, world.data
    flange, ee = m.site(RigNames.FLANGE_SITE).id, m.site(RigNames.EE_SITE).id
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(100):
        q = rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad)
        d.qpos[world.arm_qpos] = q
        mujoco.mj_kinematics(m, d)
        dh = flange_pose(q)
        worst = max(worst, float(np.linalg.norm(d.site_xpos[flange] - dh[:3, 3])))
        dh_ee = dh @ flange_to_ee()
        worst = max(worst, float(np.linalg.norm(d.site_xpos[ee] - dh_ee[:3, 3])))
        assert np.allclose(d.site_xmat[ee].reshape(3, 3), dh_ee[:3, :3], atol=1e-6)
    assert worst < 1e-3
    world.close()


def test_sim_jacobian_matches_the_dh_jacobian(arm: SimArm) -> None:
    state = arm.read_state()
    _, expected = pose_jacobian(state.q, flange_to_ee())
    assert np.allclose(arm.model.ee_jacobian(state), expected, atol=1e-6)


def test_dh_jacobian_matches_finite_differences() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad)
    pose, jac = pose_jacobian(q, flange_to_ee())
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        moved, _ = pose_jacobian(q + dq, flange_to_ee())
        assert np.allclose((moved[:3, 3] - pose[:3, 3]) / eps, jac[:3, i], atol=1e-5)
        rot = moved[:3, :3] @ pose[:3, :3].T
        omega = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]]) / (
            2 * eps
        )
        assert np.allclose(omega, jac[3:, i], atol=1e-5)


def _hold(arm: SimArm, ticks: int, target: np.ndarray, law: CartesianImpedance) -> None:
    for _ in range(ticks):
        state = arm.read_once()
        arm.write_once(TorqueCommand(law.torques(state, ModelTerms.of(arm.model, state), target)))


def test_force_torque_reads_zero_at_rest_and_in_motion(world_name: str) -> None:
    with (
        SimArm(world=world_name, pace="fast", seed=2) as arm,
        SimForceTorque(world=world_name) as ft,
    ):
        arm.start_control(ControlMode.JOINT_VELOCITY)
        for _ in range(100):
            arm.read_once()
            arm.write_once(JointVelocityCommand(np.zeros(7)))
        ft.bias(100)
        rest = np.array([ft.read().force_n for _ in range(50)])
        assert np.abs(rest.mean(axis=0)).max() < 0.05
        # Swing the wrist: the hand's weight and inertia must stay compensated.
        worst = 0.0
        for i in range(600):
            arm.write_once(JointVelocityCommand(np.array([0, 0, 0, 0, 0.6, 0.8, 1.0]) * (i < 400)))
            arm.read_once()
            worst = max(worst, float(np.linalg.norm(ft.true_wrench()[:3])))
        assert worst < 0.05
        arm.stop_control()


def test_force_torque_reads_a_known_force_on_the_hand(world_name: str) -> None:
    with (
        SimArm(world=world_name, pace="fast", seed=2) as arm,
        SimForceTorque(world=world_name) as ft,
    ):
        world = arm.world
        target = arm.read_state().ee_pose
        law = CartesianImpedance()
        arm.start_control(ControlMode.TORQUE)
        _hold(arm, 50, target, law)
        ft.bias(50)
        hand = world.model.body(RigNames.HAND).id
        applied = np.array([4.0, -6.0, 10.0])
        world.data.xfrc_applied[hand, :3] = applied
        _hold(arm, 600, target, law)
        readings = np.array([ft.read().force_n for _ in range(5)])
        arm.stop_control()
        sensor = world.data.site_xmat[world.model.site(RigNames.FT_SITE).id].reshape(3, 3)
        measured_base = sensor @ readings.mean(axis=0)
        assert np.linalg.norm(measured_base - applied) < 0.05 * np.linalg.norm(applied)


def test_depth_of_the_table_plane_is_exact_to_2_mm(world_name: str) -> None:
    with SimCamera(world=world_name, pace="realtime", seed=4, width=320, height=240) as camera:
        world = camera._world
        frame = camera.read(timeout_s=10.0)
        with world.lock:
            cam = world.model.camera(RigNames.CAMERA).id
            origin = world.data.cam_xpos[cam].copy()
            # Optical frame = MuJoCo camera frame turned 180° about x.
            rot = world.data.cam_xmat[cam].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
        k = frame.intrinsics
        v, u = np.mgrid[0 : k.height, 0 : k.width]
        rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, dtype=float)], -1)
        # z-depth t along the optical axis where each ray meets the table top (z = 0).
        expected = -origin[2] / (rays @ rot.T)[..., 2]
        measured = frame.depth_m()
        # The hand's fingers occlude the bottom of the image: compare where the table is seen.
        table = np.abs(measured - expected) < 0.02
        assert table.mean() > 0.5
        assert np.median(np.abs(measured - expected)[table]) < 0.002
        center = measured[
            k.height // 2 - 5 : k.height // 2 + 5, k.width // 2 - 5 : k.width // 2 + 5
        ]
        center_expected = expected[
            k.height // 2 - 5 : k.height // 2 + 5, k.width // 2 - 5 : k.width // 2 + 5
        ]
        assert abs(float(np.nanmean(center - center_expected))) < 0.002


def test_a_frame_in_flight_at_a_reset_does_not_hold_the_camera_back(world_name: str) -> None:
    """A render posted 3 s into a world and finished after the world was reset belongs to
    the old world: frames of the new one come at once, not once its clock passes 3 s."""
    with SimCamera(world=world_name, pace="fast", seed=2, width=64, height=48) as camera:
        world = camera._world
        for _ in range(3000):
            world.step()
        while not camera._worker.busy:
            world.step()
        world.reset()
        before = camera._frame.sequence if camera._frame is not None else 0
        while world.data.time < 1.0:
            world.step()
            time.sleep(0.0005)  # wall time for the renderer, ~2 s in all
            if camera._frame is not None and camera._frame.sequence > before:
                break
        assert camera._frame is not None and camera._frame.sequence > before
        assert camera._frame.time_s < 1.0


def test_torques_beyond_the_limits_never_reach_the_motors(arm: SimArm) -> None:
    world = arm.world
    assert np.allclose(world.model.actuator_ctrlrange[world.arm_ctrls, 1], PANDA_LIMITS.tau_max_nm)
    arm.start_control(ControlMode.TORQUE)
    arm.read_once()
    for _ in range(200):  # ramp up at 1 Nm/ms toward the wrist's 12 Nm limit
        arm.write_once(TorqueCommand(np.array([0, 0, 0, 0, 12.0, 0, 0])))
        try:
            arm.read_once()
        except Exception:
            break
    assert np.abs(world.data.actuator_force[world.arm_ctrls]).max() <= 12.0 + 1e-9


def test_mechanical_stops_sit_just_beyond_the_software_limits(arm: SimArm) -> None:
    ranges = arm.world.model.jnt_range[:7]
    assert (ranges[:, 0] < PANDA_LIMITS.q_min_rad).all() and (
        ranges[:, 1] > PANDA_LIMITS.q_max_rad
    ).all()
    assert (ranges[:, 0] > PANDA_LIMITS.q_min_rad - 0.1).all()


def test_impedance_holds_a_pose_under_gravity_and_returns_after_a_push(arm: SimArm) -> None:
    world = arm.world
    target = arm.read_state().ee_pose
    law = CartesianImpedance()
    arm.start_control(ControlMode.TORQUE)
    _hold(arm, 2000, target, law)
    assert np.linalg.norm(arm.read_state().ee_pose[:3, 3] - target[:3, 3]) < 1e-3
    hand = world.model.body(RigNames.HAND).id
    world.data.xfrc_applied[hand, :3] = [0.0, 15.0, -10.0]
    _hold(arm, 300, target, law)
    pushed = np.linalg.norm(arm.read_state().ee_pose[:3, 3] - target[:3, 3])
    assert pushed > 5e-3  # the push really moved it
    world.data.xfrc_applied[hand, :3] = 0.0
    _hold(arm, 2000, target, law)
    assert np.linalg.norm(arm.read_state().ee_pose[:3, 3] - target[:3, 3]) < 1e-3
    arm.stop_control()


def test_noise_is_reproducible_from_the_seed() -> None:
    def first_readings(seed: int, name: str) -> np.ndarray:
        with SimArm(world=name, pace="fast", seed=seed) as arm, SimForceTorque(world=name) as ft:
            arm.start_control(ControlMode.TORQUE)
            out = []
            for _ in range(20):
                arm.read_once()
                arm.write_once(TorqueCommand(np.zeros(7)))
                out.append(ft.read().wrench)
            arm.stop_control()
            return np.array(out)

    a = first_readings(5, "seed-a")
    b = first_readings(5, "seed-b")
    c = first_readings(6, "seed-c")
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_the_noise_is_white_across_its_blocks_and_a_reset_starts_it_again_from_the_seed(
    world_name: str,
) -> None:
    # The noise is drawn NOISE_BLOCK_SAMPLES samples at a time: each block must be new
    # numbers of the documented spread, and a reset must restart them from the seed.
    def noise(arm: SimArm, ft: SimForceTorque, samples: int) -> np.ndarray:
        out = []
        for _ in range(samples):
            arm.read_once()
            arm.write_once(TorqueCommand(np.zeros(7)))
            sample = ft.read()
            out.append(sample.force_n - ft.true_wrench()[:3])
        return np.array(out)

    with (
        SimArm(world=world_name, pace="fast", seed=3) as arm,
        SimForceTorque(world=world_name, latency_s=0.0, drift_force_n_per_sqrt_s=0.0) as ft,
    ):
        arm.start_control(ControlMode.TORQUE)
        first = noise(arm, ft, 2 * NOISE_BLOCK_SAMPLES + 10)
        arm.stop_control()
        white = first - first.mean(axis=0)  # the power-on offset taken out
        assert np.allclose(white.std(axis=0), 0.03, rtol=0.1)
        blocks = white[: 2 * NOISE_BLOCK_SAMPLES].reshape(2, NOISE_BLOCK_SAMPLES, 3)
        assert abs(np.corrcoef(blocks[0].ravel(), blocks[1].ravel())[0, 1]) < 0.1
        arm.reset_simulation(seed=3)
        arm.start_control(ControlMode.TORQUE)
        again = noise(arm, ft, 20)
        arm.stop_control()
        assert np.allclose(again, first[:20], atol=1e-12)
