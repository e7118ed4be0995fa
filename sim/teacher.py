"""A scripted human teacher for kinesthetic demonstrations in sim.

The arm is in teach mode (the caller runs ``controller.laws.TeachMode`` through the
``Arm`` interface). The teacher holds the handle on the wrist, above the F/T sensor, and
pushes it (``xfrc_applied`` on link 7), so the sensor sees only what reaches the mechanism.
Like a person it knows where the mechanism goes (it reads the ground truth) and steers the
grasped knob's pose along the mechanism's opening path with an arm-like spring and damper,
pushing harder while the mechanism lags. A skilled person guides a tool through its tip:
the push, though applied at the handle, has its line of action through the knob; turns are
made with the wrist, as a couple; and the arm's own drag is carried, not left to the
mechanism. Otherwise the mechanism's bearings would have to take the difference, and the
F/T sensor, between the handle and the knob, would read it as force across the motion.
It varies like a person: each stretch at its own pace, with speed changes, hesitations,
pauses between stretches and tremor. Seeded it repeats exactly; unseeded it never does.

Styles:
- ``expert`` follows the constraints: its force is almost all along the motion (the
  augmentation paper's premise that demonstrations lack force information). Its hand is
  steady: what a stretch moved stays where it was put while the next stretch moves on
  (the lifted knob at the slot's height while it is pushed in, the chain's knob at the
  slit's end while it is pulled out), held by the arm's spring, not by pushing on the
  mechanism; each stretch is steered on from where the last one's steering ended; and
  the extra effort of a stretch that is done is let go of once the next heads elsewhere;
- ``forceful`` pushes against the constraint of each stretch on purpose, as in the RA-L
  demonstrations (press down while sliding, push into the stop while lifting, push left
  while lowering), and leans into stops harder.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum

import mujoco
import numpy as np
from numpy.typing import NDArray

from drivers.spatial import rotation_error
from sim.mechanisms import Mechanism, MechanismState, PathSegment
from sim.oracle import arrived, min_jerk, plan_legs
from sim.rig.names import RigNames
from sim.world import SimWorld


class TeacherStyle(StrEnum):
    EXPERT = "expert"
    FORCEFUL = "forceful"


@dataclass(frozen=True)
class StyleParams:
    """How a teacher moves.

    Attributes:
        stiffness_n_per_m, damping_n_s_per_m: The human arm's hold on the knob's path.
        effort_n_per_m_s, effort_max_n: How fast, and how far, the push along the motion
            grows while the mechanism lags behind the hand's intent (a person pushes harder
            on a sticky mechanism until it moves).
        speed_m_per_s: Mean speed of the grasp point along a stretch.
        press_n: Steady push against the constraint of each stretch.
        into_stop_m: How far past a stop the hand aims (the lean into it).
        max_force_n: What the person pushes with at most.
        tremor_n: Standard deviation of the hand's tremor.
        speed_spread: Each stretch's duration varies by up to this fraction.
        pause_s: Range of the pause after each stretch.
        steady: Whether the hand keeps what earlier stretches moved where they left it
            while the next stretch moves on (a careful person keeps the lifted knob at the
            slot's height while pushing it in, the slid knob at the slit's end while pulling
            it out), steers each stretch from where its steering ended, and lets go of the
            extra effort of a stretch that is done. Without it (``forceful``), the joints a
            stretch does not move follow wherever the mechanism has them.
    """

    stiffness_n_per_m: float
    damping_n_s_per_m: float
    effort_n_per_m_s: float
    effort_max_n: float
    speed_m_per_s: float
    press_n: float
    into_stop_m: float
    max_force_n: float
    tremor_n: float
    speed_spread: float
    pause_s: tuple[float, float]
    steady: bool = False


STYLES = {
    TeacherStyle.EXPERT: StyleParams(
        stiffness_n_per_m=500.0,
        damping_n_s_per_m=25.0,
        effort_n_per_m_s=3000.0,
        effort_max_n=20.0,
        speed_m_per_s=0.03,
        press_n=0.0,
        into_stop_m=0.002,
        max_force_n=40.0,
        tremor_n=0.3,
        speed_spread=0.3,
        pause_s=(0.2, 0.7),
        steady=True,
    ),
    TeacherStyle.FORCEFUL: StyleParams(
        stiffness_n_per_m=800.0,
        damping_n_s_per_m=30.0,
        effort_n_per_m_s=5000.0,
        effort_max_n=30.0,
        speed_m_per_s=0.035,
        press_n=8.0,
        into_stop_m=0.006,
        max_force_n=60.0,
        tremor_n=0.6,
        speed_spread=0.3,
        pause_s=(0.15, 0.5),
    ),
}
#: Once a stretch's motion is done, the extra effort relaxes with this time constant [s].
EFFORT_RELAX_S = 0.3
#: Tremor is white noise low-passed with this time constant [s].
TREMOR_TAU_S = 0.08
#: Speed changes within a stretch: its pace wobbles by this fraction.
WOBBLE = 0.3
#: Chance that the teacher hesitates somewhere in a stretch, and for how long [s].
HESITATE_P = 0.35
HESITATE_S = (0.2, 0.45)
#: A stretch that has not arrived after this many times its planned duration (plus 3 s)
#: is given up: the demonstration failed.
PATIENCE = 3.0
#: The hand's hold on the knob's orientation [Nm/rad], [Nm s/rad], and the twisting effort
#: that grows while the turn lags the intent [Nm/(rad s)], up to [Nm]: a person turns a
#: knob (and the arm around it) with the wrist, a couple, rather than by shoving the
#: handle, whose push the mechanism's bearings would have to take.
WRIST_NM_PER_RAD = 30.0
WRIST_NM_S_PER_RAD = 1.5
WRIST_EFFORT_NM_PER_RAD_S = 200.0
WRIST_EFFORT_MAX_NM = 4.0
#: Directions to press along are re-evaluated this often [s] (they need kinematics).
PRESS_UPDATE_S = 0.02


@dataclass(frozen=True)
class TeacherEvent:
    """A change of what the teacher does, at sim time ``time_s``."""

    time_s: float
    phase: str
    message: str


@dataclass
class _Leg:
    """One stretch as the teacher does it."""

    segment: PathSegment
    aim: dict[str, float]  # where the hand steers the stretch's joints (past stops)
    goal: dict[str, float]  # where the mechanism must arrive
    planned_start: dict[str, float]  # where the plan has it begin: its heading
    duration_s: float
    hesitate_at: float | None  # progress at which it pauses mid-stretch, if it does
    hesitate_s: float
    wobble_hz: float
    wobble_phase: float
    start: dict[str, float] | None = None  # the joints' state when the stretch began
    t0: float = 0.0
    progress: float = 0.0
    held_until: float | None = None
    rest: dict[str, float] = field(default_factory=dict)  # what the pause after it holds


class Teacher:
    """Opens the mechanism of ``world``'s scene by pushing the wrist handle.

    ``attach()`` before the teach-mode loop starts; the teacher then acts after every
    physics step (a world step hook). ``done`` turns true when the last stretch arrived or
    one was given up (``succeeded`` says which); ``events`` lists what it did.

    Args:
        world: A sim world whose scene holds a grasped mechanism.
        style: ``expert`` or ``forceful``.
        seed: Seeds every variation; None draws fresh entropy.
        arm_damping_nm_s_per_rad: Joint damping (7,) the arm's teach mode adds. A person
            feels the arm's drag and carries it: the teacher adds the handle wrench that
            cancels the drag (teach mode's and the joints' own) of the motion it intends, so
            turning the whole arm is not left to the mechanism's bearings, through the F/T
            sensor. Feed-forward on the intent, not on the measured velocity: cancelling
            measured damping would be negative damping, and unstable.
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
            raise ValueError(f"scene {world.scene.name!r} has no mechanism to demonstrate")
        self.world = world
        self.style = TeacherStyle(style)
        self.params = STYLES[self.style]
        self.mechanism: Mechanism = mechanism
        self.rng = np.random.default_rng(seed)
        self.events: list[TeacherEvent] = []
        self.done = False
        self._holding: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._start_after_s = 0.0
        self.succeeded = False
        self._state = MechanismState(world.model, mechanism)
        self._drag = ArmDrag(world, arm_damping_nm_s_per_rad)
        self._link7, self._ee = self._drag.link7, self._drag.ee_site
        with world.lock:
            self._prev_pose = self._state.grasp_frame(world.data)
        self._legs = self._plan()
        self._leg = 0
        self._tremor = np.zeros(3)
        self._effort = np.zeros(3)
        self._twist_effort = np.zeros(3)
        self._press = np.zeros(3)
        self._next_press_update = 0.0
        self._pause_until: float | None = None
        self._prev_target: NDArray[np.float64] | None = None  # knob pose (4, 4)
        #: A steady hand's hold on the joints the current stretch does not move.
        self._held: dict[str, float] = {}
        self._attached = False
        self._started = False

    # -- planning -------------------------------------------------------------------------
    def _plan(self) -> list[_Leg]:
        p, rng = self.params, self.rng
        legs = []
        for leg in plan_legs(self._state, self._state.q(self.world.data), p.speed_m_per_s):
            hesitates = rng.random() < HESITATE_P
            goal = {j: leg.goal[j] for j in leg.segment.goal}
            legs.append(
                _Leg(
                    segment=leg.segment,
                    aim=self._lean(leg.segment, leg.start, leg.goal),
                    goal=goal,
                    planned_start=dict(leg.start),
                    duration_s=leg.duration_s * (1.0 + p.speed_spread * rng.uniform(-1.0, 1.0)),
                    hesitate_at=rng.uniform(0.3, 0.7) if hesitates else None,
                    hesitate_s=rng.uniform(*HESITATE_S),
                    wobble_hz=rng.uniform(0.3, 1.2),
                    wobble_phase=rng.uniform(0.0, 2 * np.pi),
                )
            )
        return legs

    def _lean(
        self, segment: PathSegment, start: Mapping[str, float], goal: Mapping[str, float]
    ) -> dict[str, float]:
        """Where the hand aims: past each stop by ``into_stop_m`` at the grasp point, beyond
        the 2 mm lead the path's goals already have."""
        extra_m = self.params.into_stop_m - 0.002
        aim = {j: goal[j] for j in segment.goal}
        if extra_m <= 0 or not segment.stops:
            return aim
        jac = self._state.grasp_jacobian(dict(goal))
        for joint in segment.stops:
            gain = float(np.linalg.norm(jac[joint]))  # grasp-point metres per joint unit
            direction = np.sign(goal[joint] - start[joint]) or 1.0
            aim[joint] = goal[joint] + direction * extra_m / max(gain, 1e-6)
        return aim

    def _start_leg(self, now: float) -> None:
        """Begin the next stretch from wherever the mechanism is now (a person does not
        go back to where the previous stretch was meant to end)."""
        leg = self._legs[self._leg]
        here = self._state.q(self.world.data)
        if self.params.steady:
            self._steady_from(here)
            leg.start = {j: self._held[j] for j in leg.aim}
            self._prev_target = None  # the steering goes on from where it was: no jump
        else:
            leg.start = {j: here[j] for j in leg.aim}
        leg.t0 = now
        if arrived(here, leg.segment, leg.goal, leg.planned_start):
            leg.progress = 1.0  # the last stretch carried it here already
        self._event(now, leg.segment.name, f"teacher ({self.style}): {leg.segment.name}")

    def _steady_from(self, here: Mapping[str, float]) -> None:
        """What a steady hand holds as the next stretch begins: the first from where the
        mechanism is; later ones where the last pause held it, except that a joint the last
        stretch leaned into a stop is held where the stop has it (the lean is over: what
        stays is the stop's business, not the hand's)."""
        if self._leg == 0:
            self._held = dict(here)
            return
        previous = self._legs[self._leg - 1]
        stopped = set(previous.segment.stops)
        self._held.update({j: here[j] if j in stopped else v for j, v in previous.rest.items()})

    def _event(self, now: float, phase: str, message: str) -> None:
        self.events.append(TeacherEvent(now, phase, message))

    # -- acting ---------------------------------------------------------------------------
    def attach(self, delay_s: float = 0.0) -> None:
        """Start acting after every world step, once ``delay_s`` of sim time has passed (a
        person takes hold of the handle a moment after the arm goes into teach mode)."""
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

    def _act(self) -> None:
        """Step hook (under the world lock): the wrench for the next step."""
        d, dt, p = self.world.data, self.world.dt, self.params
        now = float(d.time)
        pose = self._state.grasp_frame(d)
        twist = _twist(self._prev_pose, pose, dt)
        self._prev_pose = pose
        kick = p.tremor_n * np.sqrt(2 * TREMOR_TAU_S / dt) * self.rng.standard_normal(3)
        self._tremor += (dt / TREMOR_TAU_S) * (kick - self._tremor)
        if self.done and self._holding is None:
            d.xfrc_applied[self._link7] = 0.0
            return
        if now < self._start_after_s:
            return
        if not self._started:  # the first stretch starts when the teacher takes hold
            self._started = True
            self._start_leg(now)
        if self._holding is not None:
            target, target_twist = self._holding
        else:
            target, target_twist = self._target(now)
            if self.done:
                if not self.succeeded:
                    return
                # A person who has opened it keeps hold until the recording stops: letting a
                # sprung handle snap back would add a motion nobody demonstrated.
                self._holding = (target, np.zeros(6))
        error = target[:3, 3] - pose[:3, 3]
        self._effort = _grow(
            self._effort,
            error,
            target_twist[:3],
            p.effort_n_per_m_s,
            p.effort_max_n,
            dt,
            p.steady,
        )
        force = p.stiffness_n_per_m * error + p.damping_n_s_per_m * (target_twist[:3] - twist[:3])
        force += self._effort + self._pressing(now) + self._tremor
        norm = float(np.linalg.norm(force))
        if norm > p.max_force_n:
            force *= p.max_force_n / norm
        # The wrist turns the knob as a couple: no net force that the bearings would react.
        turn_error = rotation_error(target[:3, :3], pose[:3, :3])
        self._twist_effort = _grow(
            self._twist_effort,
            turn_error,
            target_twist[3:],
            WRIST_EFFORT_NM_PER_RAD_S,
            WRIST_EFFORT_MAX_NM,
            dt,
            p.steady,
        )
        couple = WRIST_NM_PER_RAD * turn_error + self._twist_effort
        couple += WRIST_NM_S_PER_RAD * (target_twist[3:] - twist[3:])
        # Applied to link 7 (the handle), the force's line of action through the knob:
        # xfrc_applied acts at link 7's centre of mass, so add the torque of the offset.
        wrench = np.concatenate([force, _cross(pose[:3, 3] - d.xipos[self._link7], force)])
        wrench[3:] += couple
        d.xfrc_applied[self._link7] = wrench + self._carry_drag(target_twist)

    def _target(self, now: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The knob pose (4, 4) the teacher steers to, and its twist (6,), at ``now``."""
        if self._pause_until is not None:
            leg = self._legs[self._leg]
            if now < self._pause_until:
                return self._hold(leg.rest)
            self._pause_until = None
            self._leg += 1
            if self._leg == len(self._legs):
                self._finish(now, gave_up=False)
                return self._hold(leg.rest)
            self._start_leg(now)
        leg = self._legs[self._leg]
        self._advance(leg, now)
        target = self._state.site_pose_at(self._intent(leg))
        previous = target if self._prev_target is None else self._prev_target
        self._prev_target = target
        if leg.progress >= 1.0:
            here = self._state.q(self.world.data)
            if arrived(here, leg.segment, leg.goal, leg.planned_start):
                # Pausing, a person stops pushing and holds still: what gave way to the push
                # (a drawer that came out a little as its latch cleared) stays where it is,
                # not sprung back to the aim.
                leg.rest = {**leg.aim, **{j: here[j] for j in leg.segment.press}}
                self._pause_until = now + self.rng.uniform(*self.params.pause_s)
                self._event(now, "pause", f"teacher ({self.style}): {leg.segment.name} done")
            elif now - leg.t0 > PATIENCE * leg.duration_s + 3.0:
                self._finish(now, gave_up=True)
        return target, _twist(previous, target, self.world.dt)

    def _carry_drag(self, intent_twist: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._drag.carry(intent_twist)

    def _advance(self, leg: _Leg, now: float) -> None:
        """Move along the stretch at a wobbling pace, holding still while hesitating."""
        if leg.held_until is not None and now < leg.held_until:
            return
        if (
            leg.hesitate_at is not None
            and leg.held_until is None
            and leg.progress >= leg.hesitate_at
        ):
            leg.held_until = now + leg.hesitate_s
            self._event(now, leg.segment.name, f"teacher ({self.style}): hesitates")
            return
        pace = 1.0 + WOBBLE * np.sin(2 * np.pi * leg.wobble_hz * (now - leg.t0) + leg.wobble_phase)
        leg.progress = min(1.0, leg.progress + pace * self.world.dt / leg.duration_s)

    def _intent(self, leg: _Leg) -> dict[str, float]:
        """The joint state the hand is steering to now: the stretch's joints on their way
        from start to aim; the others held where earlier stretches left them (``steady``),
        or left where the mechanism has them (not held). Never the measured state for a
        steady hand: the intent's twist is fed forward (the drag carried, the damping's
        reference), and one that followed the measured motion would push it on."""
        q = self._state.q(self.world.data)
        if self.params.steady:
            q.update(self._held)
        start = leg.start if leg.start is not None else q
        u = min_jerk(leg.progress)
        q.update({j: start[j] + (leg.aim[j] - start[j]) * u for j in leg.aim})
        return q

    def _hold(self, aim: Mapping[str, float]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        q = self._state.q(self.world.data)
        if self.params.steady:
            q.update(self._held)
        q.update(aim)
        target = self._state.site_pose_at(q)
        self._prev_target = target
        return target, np.zeros(6)

    def _pressing(self, now: float) -> NDArray[np.float64]:
        """The forceful teacher's steady push against the current stretch's constraint."""
        if self.params.press_n <= 0.0 or self._pause_until is not None or self.done:
            return np.zeros(3)
        if now >= self._next_press_update:
            self._next_press_update = now + PRESS_UPDATE_S
            self._press = self._press_direction(self._legs[self._leg].segment)
        return self.params.press_n * self._press

    def _press_direction(self, segment: PathSegment) -> NDArray[np.float64]:
        """Unit base-frame direction (3,) of the stretch's ``press`` at the grasp point."""
        if segment.press_world is not None:
            direction = np.asarray(segment.press_world, dtype=np.float64)
        elif segment.press:
            jac = self._state.grasp_jacobian(self._state.q(self.world.data))
            direction = np.zeros(3)
            for joint, weight in segment.press.items():
                direction += weight * jac[joint] / max(float(np.linalg.norm(jac[joint])), 1e-9)
        else:
            return np.zeros(3)
        norm = float(np.linalg.norm(direction))
        return direction / norm if norm > 1e-9 else np.zeros(3)

    def _finish(self, now: float, gave_up: bool) -> None:
        self.done = True
        self.succeeded = not gave_up and self.mechanism.is_open(self._state.q(self.world.data))
        if not self.succeeded:
            self.world.data.xfrc_applied[self._link7] = 0.0
        verdict = "opened it" if self.succeeded else "gave up"
        self._event(now, "done", f"teacher ({self.style}): {verdict}")


class ArmDrag:
    """The arm's drag as a person guiding it feels it: the joints' own damping and teach
    mode's (``arm_damping_nm_s_per_rad``, (7,)), and the handle wrench that carries it."""

    def __init__(
        self, world: SimWorld, arm_damping_nm_s_per_rad: NDArray[np.float64] | None = None
    ) -> None:
        m = world.model
        self.world = world
        self.link7 = m.body(RigNames.LINK7).id
        self.ee_site = m.site(RigNames.EE_SITE).id
        self.arm_dofs = np.array([m.joint(j).dofadr[0] for j in RigNames.ARM_JOINTS])
        drag = m.dof_damping[self.arm_dofs].copy()
        if arm_damping_nm_s_per_rad is not None:
            drag += np.asarray(arm_damping_nm_s_per_rad, dtype=np.float64)
        self.drag_nm_s_per_rad = drag
        self._jac = np.zeros((6, m.nv))

    def carry(self, intent_twist: NDArray[np.float64]) -> NDArray[np.float64]:
        """Wrench (6,) at link 7's centre of mass whose joint torques cancel the drag at the
        joint velocities of the intended end-effector twist (6,)."""
        if not intent_twist.any():
            return np.zeros(6)
        m, d, jac, dofs = self.world.model, self.world.data, self._jac, self.arm_dofs
        mujoco.mj_jacSite(m, d, jac[:3], jac[3:], self.ee_site)
        dq = np.linalg.lstsq(jac[:, dofs], intent_twist, rcond=None)[0]  # (7,)
        mujoco.mj_jacBodyCom(m, d, jac[:3], jac[3:], self.link7)
        wrench = np.linalg.lstsq(jac[:, dofs].T, self.drag_nm_s_per_rad * dq, rcond=None)[0]
        return np.asarray(wrench, dtype=np.float64)


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``np.cross`` of two 3-vectors, to the bit, without its per-call cost (~0.1 ms: it
    ran every step)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _twist(
    before: NDArray[np.float64], after: NDArray[np.float64], dt_s: float
) -> NDArray[np.float64]:
    """Twist (6,) [m/s, rad/s] from pose ``before`` to ``after`` (4, 4) over ``dt_s``."""
    out = np.empty(6)
    out[:3] = (after[:3, 3] - before[:3, 3]) / dt_s
    out[3:] = rotation_error(after[:3, :3], before[:3, :3]) / dt_s
    return out


def _grow(
    effort: NDArray[np.float64],
    error: NDArray[np.float64],
    intent_velocity: NDArray[np.float64],
    rate: float,
    most: float,
    dt_s: float,
    relax_across: bool = False,
) -> NDArray[np.float64]:
    """A person's extra effort (3,): it grows along the intended motion while the motion
    lags (``error`` projected on it, times ``rate``), up to ``most``, and relaxes once the
    intent stands still (so a stop is not pressed by a wound-up effort). With
    ``relax_across``, what of it lies across the intended motion relaxes too (the effort
    of the last stretch, once the next one heads elsewhere)."""
    speed = float(np.linalg.norm(intent_velocity))
    relax = 1.0 - dt_s / EFFORT_RELAX_S
    if speed < 1e-4:
        out: NDArray[np.float64] = effort * relax
        return out
    along = intent_velocity / speed
    if relax_across:
        kept = float(effort @ along) * along
        effort = kept + (effort - kept) * relax
    effort = effort + rate * float(error @ along) * along * dt_s
    norm = float(np.linalg.norm(effort))
    return effort * (most / norm) if norm > most else effort
