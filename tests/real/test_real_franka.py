"""The franka arm and hand backends against franky-sim, a MuJoCo server speaking libfranka's
network protocol (with the Panda's reflexes and the hand's grasp emulated, see
franky_sim_server.py). Each test starts from the home pose."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from drivers.arm import (
    ArmState,
    CartesianVelocityCommand,
    ControlMode,
    JointVelocityCommand,
    TorqueCommand,
)
from drivers.config import ConfigError
from drivers.errors import (
    ControlError,
    DeviceConnectionError,
    DeviceTimeoutError,
    InvalidCommandError,
)
from drivers.franka.arm import FrankaArm
from drivers.franka.gripper import FrankaGripper
from drivers.registry import create
from drivers.spatial import rotation_error
from tests.real.standins import FrankySim

HOME_Q = np.array([0.0, 0.0, 0.0, -1.5708, 0.0, 1.5708, 0.785])
#: Cartesian impedance of the torque tests [N/m], [Nm/rad], and its damping ratio.
K_POS, K_ROT = 2500.0, 80.0


def go_home(arm: FrankaArm) -> None:
    """Servo the joints back to HOME_Q (franky-sim's wrist joint sticks a few mrad short)."""
    if arm.read_state().errors:
        arm.recover()
    arm.start_control(ControlMode.JOINT_VELOCITY)
    for _ in range(5000):
        state = arm.read_once()
        error = HOME_Q - state.q
        if np.abs(error).max() < 1e-2:
            break
        arm.write_once(JointVelocityCommand(np.clip(3.0 * error, -0.6, 0.6)))
    arm.stop_control()


@pytest.fixture
def arm(franky_sim: FrankySim) -> Iterator[FrankaArm]:
    device = FrankaArm(robot_ip=franky_sim.host, realtime="ignore").connect()
    try:
        go_home(device)
    except DeviceConnectionError:
        # franky-sim runs below real time on a loaded machine and can miss a UDP tick while
        # setting up; the link is then gone (as on a robot), so reconnect once.
        device.close()
        device = FrankaArm(robot_ip=franky_sim.host, realtime="ignore").connect()
        go_home(device)
    try:
        yield device
    finally:
        device.close()


@pytest.fixture
def gripper(franky_sim: FrankySim) -> Iterator[FrankaGripper]:
    with FrankaGripper(robot_ip=franky_sim.host) as device:
        yield device


def impedance_torque(arm: FrankaArm, state: ArmState, target: np.ndarray) -> np.ndarray:
    """RA-L eq. 5 without a null-space task: τ = Jᵀ F + C(q, dq)·dq, F a Cartesian spring-damper
    toward ``target`` (4, 4). Gravity is the robot's own business in torque mode."""
    jac = arm.model.ee_jacobian(state)
    twist = jac @ state.dq
    error = np.concatenate(
        [
            target[:3, 3] - state.ee_pose[:3, 3],
            rotation_error(target[:3, :3], state.ee_pose[:3, :3]),
        ]
    )
    stiffness = np.array([K_POS] * 3 + [K_ROT] * 3)
    force = stiffness * error - 2.0 * np.sqrt(stiffness) * twist
    tau = jac.T @ force + arm.model.coriolis(state)
    limited: np.ndarray = np.clip(tau, -0.9 * arm.limits.tau_max_nm, 0.9 * arm.limits.tau_max_nm)
    return limited


# -- arm ---------------------------------------------------------------------------------------
def test_connects_and_reads_the_state(arm: FrankaArm) -> None:
    state = arm.read_state()
    assert np.allclose(state.q, HOME_Q, atol=0.02)  # franky-sim's wrist stops ~10 mrad short
    assert state.errors == ()
    rot = state.ee_pose[:3, :3]
    assert np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) and state.ee_pose[3, 3] == 1.0
    # The Franka Hand's TCP: 0.1034 m along the flange axis.
    assert arm.flange_to_ee[2, 3] == pytest.approx(0.1034)
    mass = arm.model.mass(state)
    assert np.allclose(mass, mass.T, atol=1e-9) and np.linalg.eigvalsh(mass).min() > 0


def test_the_jacobian_maps_joint_motion_to_end_effector_motion(arm: FrankaArm) -> None:
    arm.start_control(ControlMode.JOINT_VELOCITY)
    dq = np.array([0.2, -0.15, 0.1, 0.2, -0.1, 0.15, 0.2])
    for _ in range(300):
        arm.read_once()
        arm.write_once(JointVelocityCommand(dq))
    before = arm.read_once()
    arm.write_once(JointVelocityCommand(dq))
    for _ in range(20):
        after = arm.read_once()
        arm.write_once(JointVelocityCommand(dq))
    arm.stop_control()
    predicted = arm.model.ee_jacobian(before)[:3] @ (after.q - before.q)
    moved = after.ee_pose[:3, 3] - before.ee_pose[:3, 3]
    assert np.linalg.norm(moved) > 1e-3
    assert np.linalg.norm(predicted - moved) < 0.05 * np.linalg.norm(moved)


def test_holds_a_pose_under_torque_impedance(arm: FrankaArm) -> None:
    target = arm.read_state().ee_pose.copy()
    arm.start_control(ControlMode.TORQUE)
    worst = 0.0
    for _ in range(2000):
        state = arm.read_once()
        worst = max(worst, float(np.linalg.norm(state.ee_pose[:3, 3] - target[:3, 3])))
        arm.write_once(TorqueCommand(impedance_torque(arm, state, target)))
    arm.stop_control()
    assert worst < 0.002
    report = arm.loop_report()
    assert report.ticks == 2000
    assert 0.0 < report.command_success_rate <= 1.0 and report.missed_ticks >= 0


def test_moves_5_cm_with_a_twist_stream(arm: FrankaArm) -> None:
    start = arm.read_state().ee_pose[:3, 3].copy()
    goal = start + np.array([0.0, 0.05, 0.0])
    arm.start_control(ControlMode.CARTESIAN_VELOCITY)
    for _ in range(4000):
        state = arm.read_once()
        error = goal - state.ee_pose[:3, 3]
        if np.linalg.norm(error) < 5e-4:
            break
        speed = np.clip(4.0 * error, -0.1, 0.1)  # a servo loop's twist toward the goal [m/s]
        arm.write_once(CartesianVelocityCommand(np.concatenate([speed, np.zeros(3)])))
    arm.stop_control()
    end = arm.read_state().ee_pose[:3, 3]
    assert np.linalg.norm(end - goal) < 0.002


def test_moves_5_cm_under_torque_impedance_with_a_moving_target(arm: FrankaArm) -> None:
    start = arm.read_state().ee_pose.copy()
    target = start.copy()
    arm.start_control(ControlMode.TORQUE)
    ticks = 2500
    for i in range(ticks + 500):
        s = min(i / ticks, 1.0)
        target[2, 3] = start[2, 3] - 0.05 * (10 * s**3 - 15 * s**4 + 6 * s**5)  # min-jerk down
        state = arm.read_once()
        arm.write_once(TorqueCommand(impedance_torque(arm, state, target)))
    arm.stop_control()
    moved = arm.read_state().ee_pose[:3, 3] - start[:3, 3]
    # A spring of 2500 N/m against the simulated joints' friction (~0.5 Nm) leaves mm.
    assert moved[2] == pytest.approx(-0.05, abs=0.004)
    assert np.linalg.norm(moved[:2]) < 0.004


def test_velocity_commands_are_smoothed_to_the_robots_limits(arm: FrankaArm) -> None:
    arm.start_control(ControlMode.JOINT_VELOCITY)
    arm.read_once()
    applied = arm.write_once(JointVelocityCommand(np.array([0, 0, 0, 0, 0, 0, 1.0])))
    assert isinstance(applied, JointVelocityCommand)
    assert 0.0 < applied.dq_rad_per_s[6] < 0.02  # a step becomes a jerk-limited ramp
    arm.stop_control()


def test_stopping_mid_motion_ramps_down_without_a_reflex(arm: FrankaArm) -> None:
    arm.start_control(ControlMode.CARTESIAN_VELOCITY)
    for _ in range(300):
        arm.read_once()
        arm.write_once(CartesianVelocityCommand(np.array([0.0, 0.0, -0.1, 0, 0, 0])))
    arm.stop_control()  # moving at 10 cm/s
    stopped = arm.read_state()
    time.sleep(0.2)
    later = arm.read_state()
    assert stopped.errors == () and later.errors == ()
    assert np.linalg.norm(later.ee_pose[:3, 3] - stopped.ee_pose[:3, 3]) < 0.002
    arm.start_control(ControlMode.TORQUE)  # a new session starts normally
    arm.read_once()
    arm.stop_control()


def test_bad_commands_are_rejected_before_the_wire(arm: FrankaArm) -> None:
    arm.start_control(ControlMode.TORQUE)
    arm.read_once()
    with pytest.raises(InvalidCommandError) as info:
        arm.write_once(TorqueCommand(np.array([0, 0, np.nan, 0, 0, 0, 0.0])))
    assert info.value.field == "tau_nm[2]"
    with pytest.raises(InvalidCommandError):
        arm.write_once(CartesianVelocityCommand(np.zeros(6)))
    state = arm.read_once()  # the session goes on
    arm.write_once(TorqueCommand(np.zeros(7)))
    arm.stop_control()
    assert state.errors == ()


def test_a_reflex_is_a_control_error_with_libfrankas_name_until_recover(arm: FrankaArm) -> None:
    arm.start_control(ControlMode.TORQUE)
    with pytest.raises(ControlError) as info:
        for _ in range(3000):  # spin the light wrist joint past 2.61 rad/s
            arm.read_once()
            arm.write_once(TorqueCommand(np.array([0, 0, 0, 0, 0, 0, 6.0])))
    assert info.value.reasons == ("joint_velocity_violation",)
    assert "joint_velocity_violation" in str(info.value)
    assert arm.read_state().errors == ("joint_velocity_violation",)
    with pytest.raises(ControlError):
        arm.read_once()
    arm.recover()
    assert arm.read_state().errors == ()
    go_home(arm)  # control works again


def test_the_arm_server_disconnecting_is_a_connection_error(
    disposable_franky_sim: FrankySim,
) -> None:
    arm = FrankaArm(robot_ip=disposable_franky_sim.host, realtime="ignore").connect()
    arm.start_control(ControlMode.TORQUE)
    # libfranka notices the dead server either by the missing state packets or, when the
    # next command is written first, by the closed TCP connection (seen under CI load).
    lost = "UDP receive: Timeout|server closed connection"
    with pytest.raises(DeviceConnectionError, match=lost):
        for i in range(5000):
            if i == 100:
                disposable_franky_sim.kill()
            arm.read_once()
            arm.write_once(TorqueCommand(np.zeros(7)))
    with pytest.raises(DeviceConnectionError, match="was lost"):
        arm.read_state()
    with pytest.raises(DeviceConnectionError):
        arm.recover()
    arm.close()  # never raises
    with pytest.raises(DeviceConnectionError, match="cannot reach the Panda"):
        arm.connect()


def test_connecting_leaves_the_threads_scheduling_alone(franky_sim: FrankySim) -> None:
    # libfranka's Robot() raises its thread to SCHED_FIFO 99 even with kIgnore; left there, an
    # idle process (and everything it starts) would starve the rest of the machine.
    before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    with FrankaArm(robot_ip=franky_sim.host, realtime="ignore") as arm:
        assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before
        arm.start_control(ControlMode.TORQUE)
        arm.read_once()  # under SCHED_FIFO here where the system allows it
        arm.stop_control()
        assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before


def test_no_robot_is_a_clear_connection_error() -> None:
    arm = FrankaArm(robot_ip="127.0.0.13", realtime="ignore")
    with pytest.raises(DeviceConnectionError, match="FCI"):
        arm.connect()
    assert not arm.is_connected


def test_the_registry_builds_the_franka_backends(franky_sim: FrankySim) -> None:
    with create("arm", "franka", robot_ip=franky_sim.host, realtime="ignore") as arm:
        assert arm.backend == "franka" and arm.read_state().q.shape == (7,)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"robot_ip": "robot ip"}, "robot_ip"),
        ({"realtime": "maybe"}, "realtime"),
        ({"velocity_controller": "position"}, "velocity_controller"),
        ({"load_mass_kg": -1.0}, "load_mass_kg"),
        ({"collision_torque_nm": [20.0] * 7}, "collision_force_n"),
        ({"flange_to_ee": np.diag([1.0, 1.0, -1.0, 1.0])}, "flange_to_ee"),
    ],
)
def test_bad_parameters_name_the_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(ConfigError) as info:
        FrankaArm(**kwargs)  # type: ignore[arg-type]
    assert info.value.field == field


# -- hand --------------------------------------------------------------------------------------
def test_the_hand_homes_opens_and_closes(gripper: FrankaGripper) -> None:
    assert gripper.homing()
    state = gripper.read_state()
    assert state.width_m == pytest.approx(state.max_width_m, abs=0.002) and not state.is_moving
    assert gripper.move(0.02, 0.1)  # close
    assert gripper.read_state().width_m == pytest.approx(0.02, abs=0.002)
    assert gripper.move(0.07, 0.1)  # open
    assert gripper.read_state().width_m == pytest.approx(0.07, abs=0.002)


def test_grasping_nothing_fails_and_grasping_within_tolerance_holds(gripper: FrankaGripper) -> None:
    assert gripper.move(0.08, 0.1)
    assert not gripper.grasp(0.03, 0.1, 20.0)
    assert not gripper.read_state().is_grasped
    assert gripper.move(0.08, 0.1)
    # Closing on nothing ends fully closed: a grasp that allows that succeeds.
    assert gripper.grasp(0.0, 0.1, 20.0, epsilon_inner_m=0.005, epsilon_outer_m=0.01)
    assert gripper.read_state().is_grasped
    gripper.stop()
    assert gripper.move(0.05, 0.1)


def test_a_hand_command_past_its_timeout_is_stopped(disposable_franky_sim: FrankySim) -> None:
    server = disposable_franky_sim.process.pid
    with FrankaGripper(robot_ip=disposable_franky_sim.host, stop_grace_s=0.5) as gripper:
        assert gripper.move(0.01, 0.1)
        # A frozen server cannot finish the move, so the timeout always expires first. (A
        # short timeout on a slow move is no such guarantee: franky-sim ends a move by its
        # own settle rule, and under CI load it has ended one before 50 ms.) It thaws while
        # the driver waits for its stop to be answered.
        os.kill(server, signal.SIGSTOP)
        thaw = threading.Timer(0.5, os.kill, (server, signal.SIGCONT))
        thaw.start()
        try:
            with pytest.raises(DeviceTimeoutError, match=r"did not finish within 0\.2 s"):
                gripper.move(0.08, 0.1, timeout_s=0.2)
        finally:
            thaw.join()
            os.kill(server, signal.SIGCONT)
        stopped = gripper.read_state()
        assert not stopped.is_moving
        time.sleep(0.3)
        assert gripper.read_state().width_m == pytest.approx(stopped.width_m, abs=0.001)
        assert stopped.width_m < 0.07  # stopped well short of the commanded 0.08 m
        assert gripper.move(0.04, 0.1)  # usable again
        assert gripper.read_state().width_m == pytest.approx(0.04, abs=0.002)


def test_a_hand_command_leaves_the_other_threads_running(gripper: FrankaGripper) -> None:
    # pylibfranka's Gripper held the GIL through a move: a 1 kHz loop beside it stalled 760 ms.
    assert gripper.move(0.01, 0.1)
    ticks = 0
    done = threading.Event()

    def tick() -> None:
        nonlocal ticks
        while not done.is_set():
            ticks += 1
            time.sleep(0.001)

    ticker = threading.Thread(target=tick)
    ticker.start()
    start = time.monotonic()
    try:
        assert gripper.move(0.08, 0.1)
    finally:
        took = time.monotonic() - start
        done.set()
        ticker.join()
    assert took > 0.3  # 70 mm at 0.1 m/s
    assert ticks > 0.2 * took / 0.001  # a fifth of the ticks the thread had time for


def test_a_stop_from_another_thread_ends_a_running_command(gripper: FrankaGripper) -> None:
    assert gripper.move(0.01, 0.1)
    stopper = threading.Timer(0.2, gripper.stop)
    stopper.start()
    with pytest.raises(ControlError, match="hand_command_aborted"):
        gripper.move(0.08, 0.02)  # 3.5 s at this speed
    stopper.join()
    state = gripper.read_state()
    assert not state.is_moving
    assert state.width_m < 0.05  # stopped where it was, long before the goal
    assert gripper.move(0.04, 0.1)


def test_the_hand_server_disconnecting_is_a_connection_error(
    disposable_franky_sim: FrankySim,
) -> None:
    gripper = FrankaGripper(robot_ip=disposable_franky_sim.host).connect()
    assert gripper.move(0.04, 0.1)
    disposable_franky_sim.kill()
    with pytest.raises(DeviceConnectionError, match="Franka Hand"):
        gripper.move(0.08, 0.1)
    with pytest.raises(DeviceConnectionError, match="was lost"):
        gripper.read_state()
    gripper.close()  # never raises
    with pytest.raises(DeviceConnectionError, match="cannot reach the Franka Hand"):
        gripper.connect()


def test_bad_hand_commands_are_rejected(gripper: FrankaGripper) -> None:
    with pytest.raises(InvalidCommandError) as info:
        gripper.move(0.2, 0.1)
    assert info.value.field == "width_m"
