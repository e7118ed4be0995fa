"""The grasp demonstration's sim side: the free start, and the simulated person guiding the
open hand onto the knob so that the gripper's fingers close on it (no weld)."""

from __future__ import annotations

import itertools
import math
import threading

import numpy as np
import pytest

from controller.daemon.safety import SafetyConfig, SafetyMonitor
from controller.laws import ModelTerms, TeachMode
from drivers.arm import ControlMode, TorqueCommand
from sim.backends.arm import DEMONSTRATOR_DELAY_S, SimArm
from sim.backends.gripper import SimGripper
from sim.free_start import BACK_M
from sim.grasp_teacher import GraspTeacher
from sim.mechanisms import MechanismState
from sim.mechanisms.contact import KNOB_CONDIM
from sim.mechanisms.grasp import GRASP_EQUALITY
from sim.rig.hand import PAD_FRICTION
from sim.rig.names import RigNames

_worlds = itertools.count()


def _ee(world: object) -> np.ndarray:
    m, d = world.model, world.data  # type: ignore[attr-defined]
    site = m.site(RigNames.EE_SITE).id
    out = np.eye(4)
    out[:3, :3] = d.site_xmat[site].reshape(3, 3)
    out[:3, 3] = d.site_xpos[site]
    return out


@pytest.mark.parametrize("scene", ["latch_lock_1", "drawer_handle_1"])
def test_a_free_start_is_back_along_the_approach_with_the_hand_open_and_free(scene: str) -> None:
    with SimArm(world=f"free-{next(_worlds)}", scene=scene, pace="fast", seed=3) as arm:
        world = arm.world
        arm.reset_simulation(3)
        grasp = _ee(world)
        arm.reset_simulation(3, start="free")
        start = _ee(world)
        offset = grasp[:3, 3] - start[:3, 3]
        back = float(offset @ grasp[:3, 2])  # along the approach, toward the knob
        assert BACK_M[0] - 1e-3 <= back <= BACK_M[1] + 1e-3
        assert not world.data.eq_active[world.model.equality(GRASP_EQUALITY).id]
        # No weld: the knob's contact with the pads has their friction, so a grasp holds.
        mechanism = world.scene.mechanism
        assert mechanism is not None
        knob = world.model.geom(mechanism.full(mechanism.grasp_geom)).id
        assert world.model.geom_condim[knob] == 4
        assert np.allclose(world.model.geom_friction[knob], PAD_FRICTION)
        widths = [world.data.qpos[world.model.joint(j).qposadr[0]] for j in RigNames.FINGER_JOINTS]
        assert sum(widths) == pytest.approx(0.08)
        # Seeded: the same start again; another seed, another start.
        arm.reset_simulation(3, start="free")
        assert np.allclose(_ee(world), start)
        arm.reset_simulation(4, start="free")
        assert not np.allclose(_ee(world)[:3, 3], start[:3, 3], atol=1e-3)
        assert arm.ground_truth()["fingers_on_knob"] == 0  # the hand open, away from it
        arm.reset_simulation(3)  # welded again: the knob is frictionless beside the weld
        assert world.model.geom_condim[knob] == KNOB_CONDIM
        assert arm.ground_truth()["fingers_on_knob"] == 2  # closed on it


def test_a_bad_start_is_refused_by_name() -> None:
    with SimArm(world=f"free-{next(_worlds)}", scene="latch_lock_1", pace="fast") as arm:
        with pytest.raises(ValueError, match="start"):
            arm.reset_simulation(start="sideways")


@pytest.mark.parametrize(
    "scene", ["latch_lock_1", "latch_lock_3", "drawer_handle_1", "chain_lock_2"]
)
def test_the_person_brings_the_hand_to_the_grasp_and_the_fingers_close_on_the_knob(
    scene: str,
) -> None:
    name = f"grasp-demo-{next(_worlds)}"
    seed = 5
    with (
        SimArm(world=name, scene=scene, pace="fast", seed=seed) as arm,
        SimGripper(world=name) as hand,
    ):
        world = arm.world
        arm.reset_simulation(seed, start="free")
        law = TeachMode()
        safety = SafetyMonitor(SafetyConfig(max_force_n=40.0))
        arm.start_control(ControlMode.TORQUE)
        state = arm.read_once()
        start_time = state.time_s
        teacher = GraspTeacher(world, "expert", seed, law.damping)
        teacher.attach(DEMONSTRATOR_DELAY_S)
        result: list[bool] = []
        closer: threading.Thread | None = None
        stops: list[str] = []
        try:
            while state.time_s - start_time < 25.0:
                if teacher.done and closer is None:
                    if not teacher.succeeded:
                        break
                    closer = threading.Thread(
                        target=lambda: result.append(hand.grasp(0.0, 0.05, 20.0, 0.0, 0.08))
                    )
                    closer.start()
                if closer is not None and not closer.is_alive():
                    break
                terms = ModelTerms.of(arm.model, state)
                violation = safety.assess(state.q, state.dq, state.ee_pose[:3, 3], math.nan)
                if violation is not None:
                    stops.append(violation.message)
                    break
                tau = safety.shape(
                    law.torques(state, terms),
                    state.q,
                    state.dq,
                    terms.jacobian,
                    state.ee_pose[:3, 3],
                )
                arm.write_once(TorqueCommand(tau))
                state = arm.read_once()
        finally:
            arm.stop_control()
            teacher.detach()
        phases = [e.phase for e in teacher.events]
        assert not stops
        assert teacher.succeeded, [e.message for e in teacher.events]
        assert phases[:3] == ["reach", "insert", "at_grasp"]
        # 7-10 s of approach: about 50 frames of a 6 Hz camera.
        approach_s = teacher.events[2].time_s - teacher.events[0].time_s
        assert 5.0 < approach_s < 11.0
        assert result == [True]
        m, d = world.model, world.data
        mechanism = world.scene.mechanism
        assert mechanism is not None
        knob = m.body(mechanism.full(mechanism.grasp_body)).id
        fingers = {m.body(f).id for f in RigNames.FINGERS}
        touching = set()
        for contact in d.contact[: d.ncon]:
            bodies = {int(m.geom_bodyid[contact.geom1]), int(m.geom_bodyid[contact.geom2])}
            if knob in bodies:
                touching |= bodies & fingers
        assert touching == fingers  # both pads on the knob, held by friction
        assert not d.eq_active[m.equality(GRASP_EQUALITY).id]  # and no weld
        site = MechanismState(m, mechanism).grasp_frame(d)
        assert np.linalg.norm(site[:3, 3] - _ee(world)[:3, 3]) < 0.005
