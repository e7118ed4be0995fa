"""A scripted person demonstrating a grasp: from a free start (``sim.free_start``) they guide
the open hand to the mechanism's knob or handle and hold it there while the gripper closes.

As in ``sim.teacher`` the arm is in teach mode and the person pushes the wrist handle
(``xfrc_applied`` on link 7), steering the end effector with an arm-like spring and damper,
turning it with the wrist as a couple, and carrying the arm's drag. They know where the knob
is (they see it: the grasp site's ground truth). The path is the one a person takes to put
fingers around a knob: a minimum-jerk reach to a point 6 cm back along the
grasp's approach, lined up with it, then slowly in. Both stretches are planned in joint
space, each posture reached from the last in small IK steps (``sim.reach.solve_ik_along``),
and steered in task space: the hand's target is where the arm's kinematics put it along the
stretch, a path the arm can follow without a flip of its wrist. Arrived and still, they say
so (phase ``at_grasp``) and hold on; the recording's client closes the gripper then, as the
person would press its button (``tether demo record --grasp``). The approach takes 5-8 s, so
an 8 Hz wrist camera takes about 50 images of it (the augmentation paper's "around 50").
Seeded it repeats exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from drivers.spatial import rotation_error
from sim.free_start import way_in
from sim.mechanisms import MechanismState
from sim.oracle import min_jerk
from sim.teacher import (
    TREMOR_TAU_S,
    WRIST_NM_PER_RAD,
    WRIST_NM_S_PER_RAD,
    ArmDrag,
    TeacherEvent,
    TeacherStyle,
    _cross,
    _twist,
)
from sim.world import SimWorld

#: Mean speed of the reach, and of the last straight stretch in [m/s].
REACH_SPEED_M_PER_S = 0.12
INSERT_SPEED_M_PER_S = 0.08
#: The fastest a joint turns at the peak of a stretch [rad/s]: a reach that swings the
#: arm's base round takes its time.
JOINT_SPEED_RAD_PER_S = 1.0
#: The shortest reach and insertion [s]: a person does not dart.
MIN_REACH_S, MIN_INSERT_S = 2.0, 1.0
#: A stretch's duration varies by up to this fraction between demonstrations.
SPEED_SPREAD = 0.25
#: The hold on the hand [N/m], [N s/m]; the slow push that takes up what the spring leaves
#: [N/(m s)] up to [N]; tremor [N]; the most a person pushes with [N].
STIFFNESS_N_PER_M = 600.0
DAMPING_N_S_PER_M = 40.0
INTEGRAL_N_PER_M_S = 1500.0
INTEGRAL_MAX_N = 15.0
#: The same slow push for the wrist's turn [Nm/(rad s)], up to [Nm].
TURN_INTEGRAL_NM_PER_RAD_S = 60.0
TURN_INTEGRAL_MAX_NM = 6.0
TREMOR_N = 0.2
MAX_FORCE_N = 40.0
#: At the grasp: within these, and slower than this, for ``SETTLE_S`` [m, rad, m/s, s].
AT_GRASP_M = 0.0015
AT_GRASP_RAD = np.deg2rad(3.0)
STILL_M_PER_S = 0.005
SETTLE_S = 0.3
#: Not at the grasp this long after the insertion's planned end: the person gives up [s].
PATIENCE_S = 8.0


@dataclass
class _Stretch:
    """A stretch of the approach, planned in joint space so that it is one the arm can make
    without a flip of the wrist: the person's target for the hand is where the arm's
    kinematics put it along the stretch."""

    start_q: NDArray[np.float64]  # (7,) [rad]
    goal_q: NDArray[np.float64]
    duration_s: float

    def q_at(self, u: float) -> NDArray[np.float64]:
        out: NDArray[np.float64] = self.start_q + min_jerk(u) * (self.goal_q - self.start_q)
        return out


class GraspTeacher:
    """Guides the open hand of ``world``'s arm onto the mechanism's grasp.

    The interface of ``sim.teacher.Teacher``: ``attach()``, ``detach()``, and ``done``,
    ``succeeded`` (at the grasp) and ``events``. ``style`` is accepted for that interface;
    both styles reach the same way (a grasp has no constraint to push against).
    """

    def __init__(
        self,
        world: SimWorld,
        style: TeacherStyle | str,
        seed: int | None,
        arm_damping_nm_s_per_rad: NDArray[np.float64] | None = None,
    ) -> None:
        mechanism = world.scene.mechanism
        if mechanism is None:
            raise ValueError(f"scene {world.scene.name!r} has no mechanism to grasp")
        self.world = world
        self.style = TeacherStyle(style)
        self.rng = np.random.default_rng(seed)
        self.events: list[TeacherEvent] = []
        self.done = False
        self.succeeded = False
        m = world.model
        self._state = MechanismState(m, mechanism)
        self._drag = ArmDrag(world, arm_damping_nm_s_per_rad)
        self._link7, self._ee = self._drag.link7, self._drag.ee_site
        self._scratch = mujoco.MjData(m)
        self._prev_target: NDArray[np.float64] | None = None
        with world.lock:
            self._grasp = self._state.grasp_frame(world.data)
            self._prev_pose = self._ee_pose()
        self._stretches: list[_Stretch] = []
        self._stretch = 0
        self._t0 = 0.0
        self._integral = np.zeros(3)
        self._turn_integral = np.zeros(3)
        self._tremor = np.zeros(3)
        self._still_since: float | None = None
        self._start_after_s = 0.0
        self._attached = False
        self._started = False

    def _ee_pose(self) -> NDArray[np.float64]:
        d = self.world.data
        out = np.eye(4)
        out[:3, :3] = d.site_xmat[self._ee].reshape(3, 3)
        out[:3, 3] = d.site_xpos[self._ee]
        return out

    def _plan(self, start_q: NDArray[np.float64]) -> list[_Stretch]:
        # The postures on the way, each reached from the last, on the branch the arm is on:
        # the grasp posture the opening trials start from may be another.
        postures = way_in(self.world.model, start_q, self._fk(start_q), self._grasp)
        if postures is None:
            return []  # no way in: the person gives up (``_act``)
        pre_q, grasp_q = postures
        stretches = []
        for a, b, speed, shortest in (
            (start_q, pre_q, REACH_SPEED_M_PER_S, MIN_REACH_S),
            (pre_q, grasp_q, INSERT_SPEED_M_PER_S, MIN_INSERT_S),
        ):
            length = float(np.linalg.norm(self._fk(b)[:3, 3] - self._fk(a)[:3, 3]))
            turn = float(np.abs(b - a).max())
            # Min-jerk's peak is 1.875 times its mean: neither the hand nor any joint faster.
            duration = max(shortest, 1.875 * length / speed, 1.875 * turn / JOINT_SPEED_RAD_PER_S)
            duration *= 1.0 + SPEED_SPREAD * self.rng.uniform(-1.0, 1.0)
            stretches.append(_Stretch(np.array(a), np.array(b), duration))
        return stretches

    def _fk(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """The TCP pose (4, 4) with the arm at ``q`` (7,)."""
        d = self._scratch
        d.qpos[self.world.arm_qpos] = q
        mujoco.mj_kinematics(self.world.model, d)
        pose = np.eye(4)
        pose[:3, :3] = d.site_xmat[self._ee].reshape(3, 3)
        pose[:3, 3] = d.site_xpos[self._ee]
        return pose

    # -- acting ---------------------------------------------------------------------------
    def attach(self, delay_s: float = 0.0) -> None:
        """Start acting after every world step, once ``delay_s`` of sim time has passed."""
        self._start_after_s = float(self.world.data.time) + delay_s
        if not self._attached:
            self.world.add_step_hook(self._act)
            self._attached = True

    def detach(self) -> None:
        """Let go of the handle and stop acting."""
        if self._attached:
            self.world.remove_step_hook(self._act)
            self._attached = False
        with self.world.lock:
            self.world.data.xfrc_applied[self._link7] = 0.0

    def _event(self, now: float, phase: str, message: str) -> None:
        self.events.append(TeacherEvent(now, phase, message))

    def _act(self) -> None:
        """Step hook (under the world lock): the wrench for the next step."""
        d, dt = self.world.data, self.world.dt
        now = float(d.time)
        pose = self._ee_pose()
        twist = _twist(self._prev_pose, pose, dt)
        self._prev_pose = pose
        kick = TREMOR_N * np.sqrt(2 * TREMOR_TAU_S / dt) * self.rng.standard_normal(3)
        self._tremor += (dt / TREMOR_TAU_S) * (kick - self._tremor)
        if now < self._start_after_s or (self.done and not self.succeeded):
            return
        if not self._started:
            self._started = True
            self._stretches = self._plan(d.qpos[self.world.arm_qpos].copy())
            self._t0 = now
            if not self._stretches:
                self.done = True
                self._event(now, "done", f"teacher ({self.style}): sees no way to the grasp")
                return
            self._event(now, "reach", f"teacher ({self.style}): reaches for the grasp")
        target = self._fk(self._target_q(now))
        previous = self._prev_target if self._prev_target is not None else target
        self._prev_target = target
        target_twist = _twist(previous, target, dt)
        error = target[:3, 3] - pose[:3, 3]
        self._integral = _clipped(self._integral + INTEGRAL_N_PER_M_S * error * dt, INTEGRAL_MAX_N)
        force = STIFFNESS_N_PER_M * error + DAMPING_N_S_PER_M * (target_twist[:3] - twist[:3])
        force += self._integral + self._tremor
        norm = float(np.linalg.norm(force))
        if norm > MAX_FORCE_N:
            force *= MAX_FORCE_N / norm
        turn_error = rotation_error(target[:3, :3], pose[:3, :3])
        self._turn_integral = _clipped(
            self._turn_integral + TURN_INTEGRAL_NM_PER_RAD_S * turn_error * dt,
            TURN_INTEGRAL_MAX_NM,
        )
        couple = WRIST_NM_PER_RAD * turn_error + WRIST_NM_S_PER_RAD * (target_twist[3:] - twist[3:])
        # Pushed at the handle with its line of action through the end effector.
        wrench = np.concatenate([force, _cross(pose[:3, 3] - d.xipos[self._link7], force)])
        wrench[3:] += couple + self._turn_integral
        drag = self._drag.carry(target_twist)
        d.xfrc_applied[self._link7] = wrench + drag
        if self._stretch == len(self._stretches) and not self.done:
            self._check_arrival(now, pose, twist)

    def _target_q(self, now: float) -> NDArray[np.float64]:
        """The arm posture (7,) the person steers toward now."""
        while self._stretch < len(self._stretches):
            stretch = self._stretches[self._stretch]
            u = (now - self._t0) / stretch.duration_s
            if u < 1.0:
                return stretch.q_at(u)
            self._stretch += 1
            self._t0 += stretch.duration_s
            if self._stretch < len(self._stretches):
                self._event(now, "insert", f"teacher ({self.style}): lined up, goes in")
        return self._stretches[-1].goal_q

    def _check_arrival(
        self, now: float, pose: NDArray[np.float64], twist: NDArray[np.float64]
    ) -> None:
        off_m = float(np.linalg.norm(self._grasp[:3, 3] - pose[:3, 3]))
        off_rad = float(np.linalg.norm(rotation_error(self._grasp[:3, :3], pose[:3, :3])))
        still = float(np.linalg.norm(twist[:3])) < STILL_M_PER_S
        if off_m < AT_GRASP_M and off_rad < AT_GRASP_RAD and still:
            self._still_since = now if self._still_since is None else self._still_since
            if now - self._still_since >= SETTLE_S:
                self.done = self.succeeded = True
                self._event(
                    now,
                    "at_grasp",
                    f"teacher ({self.style}): at the grasp ({off_m * 1000:.1f} mm, "
                    f"{np.rad2deg(off_rad):.1f}°); close the gripper",
                )
            return
        self._still_since = None
        if now - self._t0 > PATIENCE_S:
            self.done = True
            self.world.data.xfrc_applied[self._link7] = 0.0
            self._event(
                now, "done", f"teacher ({self.style}): gave up {off_m * 1000:.1f} mm off the grasp"
            )


def _clipped(v: NDArray[np.float64], most: float) -> NDArray[np.float64]:
    """``v`` (3,) scaled down to norm ``most`` if longer."""
    norm = float(np.linalg.norm(v))
    return v * (most / norm) if norm > most else v
