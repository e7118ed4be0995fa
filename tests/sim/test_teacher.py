"""The scripted teacher: it opens mechanisms through the wrist handle in teach mode, the
expert with little force across the motion and the forceful one with a lot, and it varies
like a person unless seeded."""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass
from functools import cache

import numpy as np
import pytest

from controller.laws import ModelTerms, TeachMode
from drivers.arm import ControlMode, TorqueCommand
from sim.backends.arm import SimArm
from sim.backends.force_torque import SimForceTorque
from sim.rig.names import RigNames
from sim.teacher import Teacher
from tests.sim import teacher_trials

_worlds = itertools.count()


@dataclass(frozen=True)
class Demo:
    opened: bool
    succeeded: bool
    times_s: np.ndarray  # (N,) at 100 Hz
    positions: np.ndarray  # (N, 3) end effector
    forces: np.ndarray  # (N, 3) F/T reading rotated into the base frame, noise-free
    phases: tuple[str, ...]
    pushed_bodies: frozenset[str]
    joints: tuple[dict[str, float], ...]  # the mechanism's joints (ground truth) at 100 Hz


@cache
def demonstrate(scene: str, style: str, seed: int | None) -> Demo:
    """One demonstration in teach mode (cached: several tests look at the same one)."""
    name = f"teacher-{next(_worlds)}"
    with (
        SimArm(world=name, scene=scene, pace="fast", seed=seed or 0) as arm,
        SimForceTorque(world=name) as sensor,
    ):
        world = arm.world
        model, data = world.model, world.data
        law = TeachMode()
        teacher = Teacher(world, style, seed, law.damping)
        site = model.site(RigNames.FT_SITE).id
        times, positions, forces, joints, pushed = [], [], [], [], set()
        arm.start_control(ControlMode.TORQUE)
        state = arm.read_once()
        teacher.attach()
        tick = 0
        while not teacher.done and state.time_s < 40.0:
            arm.write_once(TorqueCommand(law.torques(state, ModelTerms.of(arm.model, state))))
            state = arm.read_once()
            tick += 1
            if tick % 10 == 0:
                rot = data.site_xmat[site].reshape(3, 3)
                times.append(state.time_s)
                positions.append(state.ee_pose[:3, 3].copy())
                forces.append(rot @ sensor.true_wrench()[:3])
                joints.append(dict(arm.ground_truth()["joints"]))  # type: ignore[call-overload]
                pushed |= {
                    model.body(b).name for b in np.flatnonzero(np.abs(data.xfrc_applied).sum(1))
                }
        arm.stop_control()
        teacher.detach()
        return Demo(
            bool(arm.ground_truth()["is_open"]),
            teacher.succeeded,
            np.array(times),
            np.array(positions),
            np.array(forces),
            tuple(e.phase for e in teacher.events),
            frozenset(pushed),
            tuple(joints),
        )


def across_motion_n(demo: Demo) -> float:
    """RMS [N] of the sensed force's component across the direction of motion, while moving."""
    velocity = np.gradient(demo.positions, demo.times_s, axis=0)
    speed = np.linalg.norm(velocity, axis=1)
    moving = speed > 0.005
    direction = velocity[moving] / speed[moving, None]
    force = demo.forces[moving]
    across = force - np.sum(force * direction, axis=1)[:, None] * direction
    return float(np.sqrt(np.mean(np.sum(across**2, axis=1))))


@pytest.mark.parametrize(
    ("scene", "style"),
    [
        ("latch_lock_1", "expert"),
        ("latch_lock_1", "forceful"),
        ("drawer_handle_1", "expert"),
        ("chain_lock_1", "forceful"),
        ("cabinet_door", "expert"),
    ],
)
def test_the_teacher_opens_the_mechanism_in_teach_mode(scene: str, style: str) -> None:
    demo = demonstrate(scene, style, 1)
    assert demo.opened and demo.succeeded
    assert demo.phases[-1] == "done"


def test_the_teacher_pushes_only_the_handle_above_the_sensor() -> None:
    assert demonstrate("latch_lock_1", "expert", 1).pushed_bodies == {RigNames.LINK7}


def test_the_lock_demonstration_has_the_lock_s_four_stretches() -> None:
    phases = demonstrate("latch_lock_1", "expert", 1).phases
    stretches = [p for p in phases if p not in ("pause", "done")]
    assert list(dict.fromkeys(stretches)) == ["slide", "lift", "slot", "lower"]


@pytest.mark.parametrize("scene", ["latch_lock_1", "drawer_handle_1"])
def test_the_expert_pushes_across_the_motion_far_less_than_the_forceful_teacher(
    scene: str,
) -> None:
    expert = across_motion_n(demonstrate(scene, "expert", 1))
    forceful = across_motion_n(demonstrate(scene, "forceful", 1))
    assert expert < 0.5 * forceful, f"expert {expert:.1f} N, forceful {forceful:.1f} N"
    assert expert < 4.0


def test_the_forceful_teacher_presses_down_while_sliding_the_lock() -> None:
    demo = demonstrate("latch_lock_1", "forceful", 1)
    sliding = (demo.times_s < demo.times_s[0] + 1.5) & (
        np.linalg.norm(np.gradient(demo.positions, demo.times_s, axis=0), axis=1) > 0.005
    )
    # The sensor reads the mechanism pushing back up on the tool.
    assert np.median(demo.forces[sliding, 2]) > 4.0


def test_the_teacher_never_pushes_back_what_gave_way_to_its_push() -> None:
    """The forceful teacher pulls while turning the lever; the drawer comes out a little as
    the latch clears. Pausing after the turn, it must not push the drawer back in: that
    would demonstrate a motion that opening the drawer does not need."""
    demo = demonstrate("cabinet_handle_drawer", "forceful", 1)
    assert demo.opened and demo.succeeded
    slide = np.array([q["handle_drawer/slide"] for q in demo.joints])
    assert slide.max() > 0.1
    pushed_back = np.maximum.accumulate(slide) - slide
    assert pushed_back.max() < 1e-3, f"pushed the drawer back {1e3 * pushed_back.max():.1f} mm"


def test_a_seeded_teacher_repeats_exactly_and_seeds_vary_it() -> None:
    a = demonstrate("chain_lock_3", "expert", 7)
    b = demonstrate.__wrapped__("chain_lock_3", "expert", 7)  # a fresh run, not the cache
    c = demonstrate("chain_lock_3", "expert", 8)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.forces, b.forces)
    assert len(a.times_s) != len(c.times_s) or not np.allclose(a.positions, c.positions)


def test_an_unseeded_teacher_varies() -> None:
    a = demonstrate.__wrapped__("chain_lock_3", "expert", None)
    b = demonstrate.__wrapped__("chain_lock_3", "expert", None)
    assert a.opened and b.opened
    assert len(a.times_s) != len(b.times_s) or not np.allclose(a.positions, b.positions)


# -- the expert opens every named mechanism (issue 10) ------------------------------------
# ``teacher_trials`` runs a demonstration as ``tether demo record`` does on the daemon's loop
# (seeded reset, teach mode, the daemon's safety layer, the person's 0.2 s delay), in process.

#: Where the expert used to give up (issue 10, ``tether demo record --seed N``): it let the
#: lifted knob fall back down the riser while pushing it into the slot, and let the chain's
#: knob slide back off the slit's end while pulling it out.
GAVE_UP_BEFORE = (
    ("latch_lock_1", 2),
    ("latch_lock_1", 3),
    ("latch_lock_2", 2),
    ("chain_lock_1", 1),
    ("chain_lock_1", 2),
    ("chain_lock_1", 3),
)
#: The full check: every named mechanism, 20 seeds each, at least 19 opened. About 260
#: demonstrations of 5-17 s of sim time each; see ``teacher_trials`` for the command.
SWEEP_SEEDS = range(20)
SWEEP_MIN_OPENED = 19
SWEEP = os.environ.get("TETHER_TEACHER_SWEEP", "") not in ("", "0")
JOBS = int(os.environ.get("TETHER_TEACHER_JOBS", "2"))


def _failures(trials: list[teacher_trials.Trial]) -> list[str]:
    return [
        f"{t.scene} seed {t.seed}: gave up in {t.gave_up_in()} {t.safety_stops or ''}".strip()
        for t in trials
        if not t.ok
    ]


def test_the_expert_opens_every_type_and_where_it_used_to_give_up() -> None:
    """One seed of every named mechanism, and the seeds of the issue (in two processes)."""
    work = [(scene, "expert", 0) for scene in teacher_trials.SCENES]
    work += [(scene, "expert", seed) for scene, seed in GAVE_UP_BEFORE]
    trials = teacher_trials.run_work(work, jobs=JOBS)
    assert not _failures(trials)


@pytest.mark.slow
@pytest.mark.skipif(not SWEEP, reason="the 20-seed sweep runs with TETHER_TEACHER_SWEEP=1")
@pytest.mark.parametrize("scene", teacher_trials.SCENES)
def test_the_expert_opens_each_named_mechanism_in_19_of_20_seeds(scene: str) -> None:
    trials = teacher_trials.run_trials([scene], "expert", SWEEP_SEEDS, jobs=JOBS)
    failed = _failures(trials)
    assert len(trials) - len(failed) >= SWEEP_MIN_OPENED, failed
