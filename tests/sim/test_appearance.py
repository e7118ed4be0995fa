"""Scene looks (sim.appearance): drawn from a seed, undone, physics-free, and the latch locks'
backbones that differ while their knobs look alike."""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest

from controller.daemon.requests import RequestError
from controller.laws import CartesianImpedance, ImpedanceGains, ModelTerms
from drivers.schema import validate
from drivers.spec_error import SpecError
from sim.appearance.distractors import CLEARANCE_M
from sim.appearance.draw import look_for
from sim.appearance.dress import DISTRACTOR_PREFIX, dress
from sim.appearance.look import AppearanceOptions, Look, Part
from sim.backends.arm import SimArm
from sim.backends.camera import SimCamera
from sim.oracle import Oracle
from sim.plugin import sim_pb2 as spb
from sim.plugin.sim_services import _appearance_options
from sim.rig.names import RigNames
from sim.scenes import Scene, load_scene
from sim.world import SimWorld

_worlds = itertools.count()


def _look(scene: Scene, seed: int, distractors: int = 0) -> Look:
    look = look_for(scene, AppearanceOptions(seed=seed, distractors=distractors))
    assert look is not None
    return look


def _look_of(scene: Scene, seed: int, parts: tuple[Part, ...]) -> Look:
    look = look_for(scene, AppearanceOptions(seed=seed, parts=parts))
    assert look is not None
    return look


def _compiled(scene: Scene) -> mujoco.MjModel:
    return scene.spec.compile()


@pytest.fixture(scope="module")
def lock() -> Scene:
    return load_scene("latch_lock_1")


@pytest.fixture
def arm() -> Iterator[SimArm]:
    with SimArm(world=f"look-{next(_worlds)}", scene="latch_lock_1", pace="fast", seed=0) as a:
        yield a


def test_a_seed_gives_the_same_look_and_another_seed_another(lock: Scene) -> None:
    a, b, c = _look(lock, 7, 4), _look(lock, 7, 4), _look(lock, 8, 4)
    assert a == b
    assert a.table_rgb != c.table_rgb and a.lighting != c.lighting
    ma, mb, mc = (_compiled(dress(lock, x)) for x in (a, b, c))
    for field in ("mat_rgba", "tex_data", "light_diffuse", "light_dir", "geom_rgba", "geom_size"):
        assert np.array_equal(getattr(ma, field), getattr(mb, field)), field
    assert not np.array_equal(ma.mat_rgba, mc.mat_rgba) or not np.array_equal(
        ma.tex_data, mc.tex_data
    )
    assert not np.array_equal(ma.light_diffuse, mc.light_diffuse) or ma.nlight != mc.nlight


def test_a_part_s_draw_does_not_depend_on_the_other_parts(lock: Scene) -> None:
    full = _look(lock, 3, 2)
    table_only = look_for(lock, AppearanceOptions(seed=3, parts=("table",)))
    assert table_only is not None
    assert table_only.table == full.table and table_only.parts == ("table",)
    assert table_only.lighting is None and table_only.distractors == ()


def test_no_randomize_brings_the_scene_s_own_look_back(lock: Scene) -> None:
    own = _compiled(lock)
    dressed = dress(lock, _look(lock, 11, 5))
    assert dressed.own is lock
    back = dress(dressed, None)
    assert back is lock and back.look is None and back.own is None
    restored = _compiled(back)
    for field in ("geom_rgba", "geom_matid", "light_diffuse", "light_dir", "body_mass"):
        assert np.array_equal(getattr(own, field), getattr(restored, field)), field
    assert (restored.ngeom, restored.nbody, restored.nq, restored.ntex) == (
        own.ngeom,
        own.nbody,
        own.nq,
        own.ntex,
    )


def _grasp_and_knob(scene: Scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grasp site's pose (position, rotation) and the knob's size, the lock closed."""
    model = _compiled(scene)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    assert scene.mechanism is not None
    site = model.site(scene.mechanism.full(scene.mechanism.grasp_site)).id
    knob = model.geom(scene.mechanism.full("knob")).id
    return data.site_xpos[site].copy(), data.site_xmat[site].copy(), model.geom_size[knob].copy()


def test_a_drawn_knob_reshapes_the_lock_around_the_grasp_it_had(lock: Scene) -> None:
    """The images stay labelled by the demonstrated grasp: it is where it was, to the
    micrometre, while the lever, the knob's thickness and the lock's place change."""
    position, rotation, size = _grasp_and_knob(lock)
    assert _look(lock, 4).knob is None  # only asked for by name
    for seed in range(3):
        options = AppearanceOptions(seed=seed, parts=("knob", "mechanism"), distractors=2)
        look = look_for(lock, options)
        assert look is not None and look.knob is not None and "knob" in look.summary()
        shaped = dress(lock, look)
        moved_position, moved_rotation, moved_size = _grasp_and_knob(shaped)
        assert np.abs(moved_position - position).max() < 1e-6, seed
        assert np.abs(moved_rotation - rotation).max() < 1e-9, seed
        assert np.abs(moved_size[:2] - size[:2]).max() > 1e-3, seed  # another knob
        assert shaped.mechanism_spec is not None and lock.mechanism_spec is not None
        assert shaped.mechanism_spec.params.pose != lock.mechanism_spec.params.pose
        assert shaped.name == lock.name and shaped.own is lock
        assert dress(shaped, None) is lock


def test_a_knob_is_refused_naming_it_on_a_scene_without_one() -> None:
    drawer = load_scene("drawer_handle_1")
    with pytest.raises(ValueError, match="knob: scene 'drawer_handle_1'"):
        look_for(drawer, AppearanceOptions(seed=1, parts=("knob",)))


def _mechanism_physics(model: mujoco.MjModel, prefix: str) -> dict[str, np.ndarray]:
    """Everything that decides how the mechanism moves, by element name."""
    out: dict[str, np.ndarray] = {}
    for j in range(model.njnt):
        name = model.joint(j).name
        if name.startswith(prefix):
            dof = model.jnt_dofadr[j]
            out[f"joint {name}"] = np.concatenate(
                [
                    model.jnt_range[j],
                    model.jnt_solref[j],
                    model.jnt_solimp[j],
                    [model.dof_damping[dof], model.dof_frictionloss[dof], model.dof_armature[dof]],
                ]
            )
    for b in range(model.nbody):
        name = model.body(b).name
        if name.startswith(prefix):
            out[f"body {name}"] = np.concatenate(
                [[model.body_mass[b]], model.body_inertia[b], model.body_pos[b], model.body_ipos[b]]
            )
    for g in range(model.ngeom):
        body = model.body(model.geom_bodyid[g]).name
        if body.startswith(prefix):
            k = g - model.body_geomadr[model.geom_bodyid[g]]
            out[f"geom {k} of {body}"] = np.concatenate(
                [
                    model.geom_size[g],
                    model.geom_pos[g],
                    model.geom_quat[g],
                    model.geom_friction[g],
                    model.geom_solref[g],
                    model.geom_solimp[g],
                    [model.geom_contype[g], model.geom_conaffinity[g], model.geom_condim[g]],
                ]
            )
    for p in range(model.npair):
        out[f"pair {model.pair(p).name}"] = np.concatenate(
            [model.pair_friction[p], model.pair_solref[p], model.pair_solimp[p]]
        )
    out["equalities"] = model.eq_data.copy()
    return out


def test_a_look_leaves_the_mechanism_s_physics_as_it_was(lock: Scene) -> None:
    assert lock.mechanism is not None
    prefix = lock.mechanism.prefix
    own = _mechanism_physics(_compiled(lock), prefix)
    dressed = _mechanism_physics(_compiled(dress(lock, _look(lock, 5, 6))), prefix)
    assert own.keys() == dressed.keys()
    for key, value in own.items():
        assert np.array_equal(value, dressed[key]), key


def test_distractors_rest_on_the_table_away_from_the_mechanism(lock: Scene) -> None:
    assert lock.mechanism is not None
    look = _look(lock, 21, 6)
    assert len(look.distractors) == 6
    world = SimWorld(dress(lock, look), pace="fast", seed=0)
    m, d = world.model, world.data
    bodies = [b for b in range(m.nbody) if m.body(b).name.startswith(DISTRACTOR_PREFIX)]
    assert len(bodies) == 6 and all(m.body_jntnum[b] == 1 for b in bodies)  # free, not welded
    start = d.xpos[bodies].copy()
    for _ in range(500):  # 0.5 s, the arm on its brakes
        world.step()
    moved = np.linalg.norm(d.xpos[bodies] - start, axis=1)
    assert moved.max() < 0.003, moved
    mech_geoms = {
        g for g in range(m.ngeom) if m.body(m.geom_bodyid[g]).name.startswith("latch_lock/")
    }
    table = m.geom(RigNames.TABLE).id
    on_table = set()
    for c in d.contact[: d.ncon]:
        pair = {int(c.geom1), int(c.geom2)}
        owners = {int(m.geom_bodyid[g]) for g in pair}
        if owners & set(bodies):
            assert not pair & mech_geoms, "a distractor touches the mechanism"
            if table in pair:
                on_table |= owners & set(bodies)
    assert on_table == set(bodies), "each distractor rests on the table"
    for b in bodies:
        for g in mech_geoms:
            gap = np.linalg.norm(d.xpos[b, :2] - d.geom_xpos[g, :2]) - m.geom_rbound[g]
            assert gap >= CLEARANCE_M, (m.body(b).name, gap)


def test_a_new_look_keeps_the_arm_the_mechanism_and_the_grasp(arm: SimArm) -> None:
    world = arm.world
    world.data.qpos[world.arm_qpos] += 0.05  # anywhere but the start
    for name, value in (("latch_lock/slide", 0.01), ("latch_lock/turn", 0.02)):
        world.data.qpos[world.model.joint(name).qposadr[0]] = value
    mujoco.mj_forward(world.model, world.data)
    before = world.data.qpos[world.arm_qpos].copy()
    look = arm.apply_appearance(AppearanceOptions(seed=4, distractors=3))
    assert look is not None and world.scene.look == look
    m, d = world.model, world.data
    assert np.array_equal(d.qpos[world.arm_qpos], before)
    assert d.qpos[m.joint("latch_lock/slide").qposadr[0]] == 0.01
    assert arm.ground_truth()["grasped"] is True
    assert arm.apply_appearance(AppearanceOptions(randomize=False)) is None
    assert world.scene.look is None and np.array_equal(world.data.qpos[world.arm_qpos], before)


@pytest.mark.parametrize("start", ["free", "grasp"])
def test_a_new_look_keeps_the_knobs_friction_with_the_pads(arm: SimArm, start: str) -> None:
    # A free start grips the knob by the pads' friction, the weld's start frictionless: a
    # look drawn after the reset must not hand a servo's grasp a frictionless knob.
    arm.reset_simulation(seed=0, start=start)
    knob = arm.world.model.geom("latch_lock/knob").id
    before = (int(arm.world.model.geom_condim[knob]), arm.world.model.geom_friction[knob].copy())
    assert before[0] == (4 if start == "free" else 1)
    arm.apply_appearance(AppearanceOptions(seed=3, distractors=2))
    m = arm.world.model
    assert int(m.geom_condim[m.geom("latch_lock/knob").id]) == before[0]
    assert np.array_equal(m.geom_friction[m.geom("latch_lock/knob").id], before[1])


def test_the_oracle_still_opens_the_lock_among_distractors(arm: SimArm) -> None:
    arm.apply_appearance(AppearanceOptions(seed=2, distractors=6))
    law = CartesianImpedance(ImpedanceGains(translational_n_per_m=2000, rotational_nm_per_rad=60))
    run = Oracle(arm.world).run(
        arm, lambda s, t, w: law.torques(s, ModelTerms.of(arm.model, s), t, w)
    )
    assert run.opened, f"reached {run.reached}"


def test_the_camera_renders_with_the_look_s_noise() -> None:
    name = f"look-{next(_worlds)}"
    with (
        SimArm(world=name, scene="latch_lock_1", pace="fast", seed=0) as arm,
        SimCamera(world=name, width=64, height=48) as camera,
    ):
        look = arm.apply_appearance(AppearanceOptions(seed=9, parts=("camera",)))
        assert look is not None and look.camera is not None
        config = camera._worker.config
        assert config.color_noise_std == look.camera.color_std
        assert config.depth_noise_scale == look.camera.depth_scale


def _backbone_and_knob(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rgba, size) of the lock's base plate (the mount's geom), and the knob's rgba."""
    model = load_scene(name).spec.compile()
    plate = model.body("latch_lock/mount").geomadr[0]
    knob = model.geom("latch_lock/knob").id
    return model.geom_rgba[plate], model.geom_size[plate], model.geom_rgba[knob]


def test_latch_locks_2_and_3_differ_from_1_in_backbone_but_share_its_knob() -> None:
    rgba1, size1, knob1 = _backbone_and_knob("latch_lock_1")
    for other in ("latch_lock_2", "latch_lock_3"):
        rgba, size, knob = _backbone_and_knob(other)
        assert np.abs(rgba[:3] - rgba1[:3]).max() > 0.2, other
        assert np.abs(size - size1).max() > 0.01, other  # a wider or narrower plate
        assert np.array_equal(knob, knob1), other
    textured = load_scene("latch_lock_2").spec.compile()
    assert textured.geom_matid[textured.body("latch_lock/mount").geomadr[0]] >= 0


def test_a_bad_request_is_refused_naming_the_field() -> None:
    with pytest.raises(SpecError) as too_many:
        validate(AppearanceOptions, {"seed": 1, "distractors": 9})
    assert too_many.value.field == "distractors"
    with pytest.raises(RequestError) as over:
        _appearance_options(spb.AppearanceRequest(randomize=True, distractors=40), 1)
    assert over.value.field == "distractors"
    with pytest.raises(RequestError) as part:
        _appearance_options(spb.AppearanceRequest(randomize=True, parts=["sky"]), 1)
    assert part.value.field.startswith("parts")
    with pytest.raises(RequestError) as own:
        _appearance_options(spb.AppearanceRequest(randomize=False, distractors=2), 1)
    assert own.value.field == "distractors"


def test_the_handle_part_draws_the_grasped_part_s_colour_and_nothing_else() -> None:
    scene = load_scene("drawer_handle_1")
    assert scene.mechanism_spec is not None
    own = np.array(scene.mechanism_spec.params.appearance.knob_rgba)
    model = scene.spec.compile()
    handle = [g for g in range(model.ngeom) if np.allclose(model.geom_rgba[g], own)]
    assert handle  # the handle's geoms, in the drawer's own handle colour
    look = look_for(scene, AppearanceOptions(seed=5, parts=("handle",)))
    assert look is not None and look.parts == ("handle",) and look.handle_rgb is not None
    dressed = dress(scene, look).spec.compile()
    for g in handle:
        assert np.allclose(dressed.geom_rgba[g][:3], look.handle_rgb)
    others = [g for g in range(model.ngeom) if g not in handle]
    assert np.array_equal(dressed.geom_rgba[others], model.geom_rgba[others])
    drawn = [_look_of(scene, s, ("handle",)).handle_rgb for s in range(20)]
    greys = [float(np.mean(rgb)) for rgb in drawn if rgb is not None]
    assert min(greys) < 0.3 and max(greys) > 0.6  # dark handles and light ones
