"""The mechanism library: specs, named instances, and the physics that decides whether a
mechanism opens (its constraints, never a flag)."""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from controller.laws import CartesianImpedance, ImpedanceGains, ModelTerms, TeachMode
from drivers.arm import ControlMode, TorqueCommand
from experiments.oracle_replay import replay_across_instances
from sim.backends.arm import SimArm
from sim.mechanisms import MechanismState, load_spec, named_instances
from sim.oracle import Oracle
from sim.rig.names import RigNames
from sim.scenes import READY_Q, load_scene, scene_names
from sim.world import SimWorld

SCENES = [name for name in scene_names() if name != "empty"]
_worlds = itertools.count()


@pytest.fixture
def arm_in(request: pytest.FixtureRequest) -> Iterator[SimArm]:
    with SimArm(world=f"mech-{next(_worlds)}", scene=request.param, pace="fast", seed=0) as arm:
        yield arm


def test_every_named_instance_is_a_scene() -> None:
    expected = {
        *(f"latch_lock_{i}" for i in range(1, 6)),
        "drawer_handle_1",
        "drawer_handle_2",
        *(f"chain_lock_{i}" for i in range(1, 4)),
        "cabinet_drawer",
        "cabinet_door",
        "cabinet_handle_drawer",
    }
    assert expected <= set(named_instances())
    assert set(SCENES) == set(named_instances())


def _pair_penetration_m(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Deepest penetration [m] among the mechanism's explicit contact pairs."""
    paired = {(int(a), int(b)) for a, b in zip(model.pair_geom1, model.pair_geom2, strict=True)}
    worst = 0.0
    for contact in data.contact[: data.ncon]:
        if (contact.geom1, contact.geom2) in paired or (contact.geom2, contact.geom1) in paired:
            worst = min(worst, float(contact.dist))
    return -worst


def _teach(
    arm: SimArm, seconds: float, wrench_at_grasp: np.ndarray | None = None, until_open: bool = False
) -> float:
    """Run teach mode for ``seconds`` with an optional base-frame force (3,) on the grasped
    part at its grasp point (the arm holding it, passive); return the deepest pair
    penetration [m] seen."""
    world = arm.world
    model, data = world.model, world.data
    state = MechanismState(model, world.scene.mechanism)  # type: ignore[arg-type]
    body = state.grasp_body
    law = TeachMode()
    worst = 0.0
    arm.start_control(ControlMode.TORQUE)
    try:
        s = arm.read_once()
        for _ in range(round(seconds / world.dt)):
            if wrench_at_grasp is not None:
                point = data.site_xpos[state.grasp_site]
                data.xfrc_applied[body, :3] = wrench_at_grasp
                data.xfrc_applied[body, 3:] = np.cross(point - data.xipos[body], wrench_at_grasp)
            arm.write_once(TorqueCommand(law.torques(s, ModelTerms.of(arm.model, s))))
            s = arm.read_once()
            worst = max(worst, _pair_penetration_m(model, data))
            if until_open and world.scene.mechanism.is_open(state.q(data)):  # type: ignore[union-attr]
                break
    finally:
        data.xfrc_applied[body] = 0.0
        arm.stop_control()
    return worst


@pytest.mark.parametrize("arm_in", SCENES, indirect=True)
def test_every_named_mechanism_compiles_closed_and_grasped(arm_in: SimArm) -> None:
    world = arm_in.world
    truth = arm_in.ground_truth()
    assert truth["is_open"] is False
    assert truth["grasped"] is True
    # The end effector sits on the grasp frame, and the hand touches only what it holds.
    ee = arm_in.read_state().ee_pose
    assert np.allclose(np.array(truth["grasp_frame"]), ee, atol=1e-4)
    model, data = world.model, world.data
    hand = {model.body(b).id for b in (RigNames.HAND, *RigNames.FINGERS)}
    held = model.body(world.scene.mechanism.full(world.scene.mechanism.grasp_body)).id  # type: ignore[union-attr]
    for contact in data.contact[: data.ncon]:
        bodies = {int(model.geom_bodyid[contact.geom1]), int(model.geom_bodyid[contact.geom2])}
        if bodies & hand:
            assert held in bodies, f"the hand touches {bodies - hand} at reset"
    # Left alone in teach mode it stays closed.
    _teach(arm_in, 0.5)
    assert arm_in.ground_truth()["is_open"] is False


@pytest.mark.parametrize(
    "instance", ["latch_lock_1", "chain_lock_1", "drawer_handle_1", "cabinet_door"]
)
def test_a_spec_s_grasp_moves_the_hand_along_the_knob_and_turns_it_about(
    instance: str, tmp_path: Path
) -> None:
    """``[grasp]`` puts the hand 3 mm along the held part and 5° about it: physically, the
    fingers closed on it there and welded, and touching nothing else."""
    spec = load_spec(instance)
    table = spec.source.read_text() + "\n[grasp]\nalong_m = 0.003\nabout_deg = 5.0\n"
    if instance == "cabinet_door":
        table = table.replace('target = "handle_drawer"', 'target = "door"')
    path = tmp_path / f"{instance}_moved.toml"
    path.write_text(table)
    poses = []
    for scene in (instance, str(path)):
        with SimArm(world=f"grasp-{next(_worlds)}", scene=scene, pace="fast", seed=0) as arm:
            truth = arm.ground_truth()
            assert truth["grasped"] is True and truth["is_open"] is False
            poses.append(arm.read_state().ee_pose)
            model, data = arm.world.model, arm.world.data
            mechanism = arm.world.scene.mechanism
            assert mechanism is not None
            hand = {model.body(b).id for b in (RigNames.HAND, *RigNames.FINGERS)}
            held = model.body(mechanism.full(mechanism.grasp_body)).id
            for contact in data.contact[: data.ncon]:
                bodies = {int(model.geom_bodyid[g]) for g in (contact.geom1, contact.geom2)}
                assert not bodies & hand or held in bodies
            geom = model.geom(mechanism.full(mechanism.grasp_geom)).id
            axis = data.geom_xmat[geom].reshape(3, 3)[:, 2]
    nominal, moved = poses
    step = moved[:3, 3] - nominal[:3, 3]
    assert np.linalg.norm(step) == pytest.approx(0.003, abs=2e-4)
    assert abs(float(step @ axis)) == pytest.approx(0.003, abs=2e-4)  # along the knob
    turn = Rotation.from_matrix(moved[:3, :3] @ nominal[:3, :3].T).as_rotvec()
    assert np.rad2deg(np.linalg.norm(turn)) == pytest.approx(5.0, abs=0.1)
    assert abs(float(turn @ axis)) / np.linalg.norm(turn) > 0.999  # about the knob


@pytest.mark.parametrize("about_deg", [-5.0, 5.0])
@pytest.mark.parametrize(
    "instance", ["drawer_handle_1", "drawer_handle_2", "cabinet_handle_drawer"]
)
def test_the_palm_stays_in_front_of_a_lever_s_panel_however_the_grasp_turns(
    instance: str, about_deg: float, tmp_path: Path
) -> None:
    """A lever turns in its panel's plane and the welded hand with it, so a palm corner
    behind the panel's face plane would be swept onto the panel before the latch clears.
    Over the trial conditions' ±5° about the lever every corner stays 5 mm in front."""
    spec = load_spec(instance)
    path = tmp_path / f"{instance}_turned.toml"
    path.write_text(spec.source.read_text() + f"\n[grasp]\nabout_deg = {about_deg}\n")
    with SimArm(world=f"palm-{next(_worlds)}", scene=str(path), pace="fast", seed=0) as arm:
        model, data = arm.world.model, arm.world.data
        mechanism = arm.world.scene.mechanism
        assert mechanism is not None
        lever = model.body(mechanism.full(mechanism.grasp_body)).id
        drawer = int(model.body_parentid[lever])
        panel = int(model.body_geomadr[drawer])  # add_drawer's first geom: the panel
        to_drawer = data.xmat[drawer].reshape(3, 3).T
        face_x = float((to_drawer @ (data.geom_xpos[panel] - data.xpos[drawer]))[0])
        face_x += float(model.geom_size[panel][0])
        hand = model.body(RigNames.HAND).id
        palm = next(
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] == hand and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        )
        rot, half = data.geom_xmat[palm].reshape(3, 3), model.geom_size[palm]
        corners = [
            to_drawer @ (data.geom_xpos[palm] + rot @ (half * np.array(s)) - data.xpos[drawer])
            for s in itertools.product((-1.0, 1.0), repeat=3)
        ]
    assert min(c[0] for c in corners) - face_x > 0.005


def _oracle_law(arm: SimArm):  # type: ignore[no-untyped-def]
    law = CartesianImpedance(ImpedanceGains(translational_n_per_m=2000, rotational_nm_per_rad=60))
    return lambda s, target, twist: law.torques(s, ModelTerms.of(arm.model, s), target, twist)


@pytest.mark.parametrize("arm_in", SCENES, indirect=True)
def test_the_oracle_opens_every_named_instance(arm_in: SimArm) -> None:
    run = Oracle(arm_in.world).run(arm_in, _oracle_law(arm_in))
    assert run.opened, f"reached {run.reached}"
    assert arm_in.ground_truth()["is_open"] is True
    assert [s.name for s in arm_in.world.scene.mechanism.opening_path()] == run.reached  # type: ignore[union-attr]


AXES = [np.array(v, dtype=float) for v in np.vstack([np.eye(3), -np.eye(3)])]


@pytest.mark.parametrize("arm_in", SCENES, indirect=True)
def test_a_30_n_push_or_pull_in_a_wrong_direction_does_not_open_it(arm_in: SimArm) -> None:
    mechanism = arm_in.world.scene.mechanism
    assert mechanism is not None
    opening = mechanism.opening_pushes()
    # Along the axes of the mechanism's own mount (a diagonal push may hold the right
    # components of two motions at once: it is not a wrong direction).
    yaw = np.deg2rad(mechanism.params.pose.yaw_deg)  # type: ignore[attr-defined]
    mount = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0, 0, 1]])
    for axis in (mount @ a for a in AXES):
        if any(axis @ d > np.cos(np.deg2rad(30.0)) for d in opening):
            continue  # that push is how a one-DoF mechanism opens
        arm_in.reset_simulation()
        peak = _teach(arm_in, 1.0, 30.0 * axis)
        assert arm_in.ground_truth()["is_open"] is False, f"30 N along {axis} opened it"
        # Held: no tunnelling (hitting a stop at speed sinks it briefly, < 1.5 mm), and
        # pressed statically the pin sits within 0.2 mm of the wall's face.
        resting = _pair_penetration_m(arm_in.world.model, arm_in.world.data)
        assert peak < 1.5e-3, f"30 N along {axis}: {1e3 * peak:.2f} mm deep at impact"
        assert resting < 0.2e-3, f"30 N along {axis}: {1e3 * resting:.2f} mm deep at rest"


@pytest.mark.parametrize("arm_in", ["cabinet_drawer", "cabinet_door"], indirect=True)
def test_one_dof_compartments_open_with_a_push_the_right_way(arm_in: SimArm) -> None:
    (direction,) = arm_in.world.scene.mechanism.opening_pushes()  # type: ignore[union-attr]
    _teach(arm_in, 2.5, 30.0 * direction, until_open=True)
    assert arm_in.ground_truth()["is_open"] is True


def _lock_world(**joints: float) -> tuple[SimWorld, MechanismState]:
    """latch_lock_1 alone (the arm let go and moved away), the bolt put at ``joints``."""
    world = SimWorld("latch_lock_1", pace="fast", seed=0)
    state = MechanismState(world.model, world.scene.mechanism)  # type: ignore[arg-type]
    world.data.eq_active[state.grasp_equality] = False
    world.data.qpos[world.arm_qpos] = READY_Q
    for joint, value in joints.items():
        world.data.qpos[state.qpos_adr[joint]] = value
    world.set_brakes(True)
    mujoco.mj_forward(world.model, world.data)
    return world, state


def _push_knob(world: SimWorld, state: MechanismState, force: np.ndarray, seconds: float) -> None:
    d, body = world.data, state.grasp_body
    for _ in range(round(seconds / world.dt)):
        point = d.site_xpos[state.grasp_site]
        d.xfrc_applied[body, :3] = force
        d.xfrc_applied[body, 3:] = np.cross(point - d.xipos[body], force)
        world.step()


def test_the_lock_lifts_only_at_its_end_stop() -> None:
    spec = load_spec("latch_lock_1").params
    lift = np.array([0.0, 0.0, 10.0])
    world, state = _lock_world(slide=0.01)  # short of the stop: the ceiling lip holds it down
    _push_knob(world, state, lift, 0.5)
    assert state.q(world.data)["turn"] < spec.corridor_play_rad + 0.01
    world, state = _lock_world(slide=spec.travel_to_stop_m)  # at the stop: free to lift
    _push_knob(world, state, lift, 0.5)
    assert state.q(world.data)["turn"] > spec.slot_angle_rad


def test_the_slot_takes_the_pin_only_when_pushed_sideways() -> None:
    spec = load_spec("latch_lock_1").params
    stop = spec.travel_to_stop_m
    world, state = _lock_world(slide=stop)
    _push_knob(world, state, np.array([0.0, 0.0, 10.0]), 0.8)  # straight up: past the slot
    q = state.q(world.data)
    assert q["turn"] > spec.slot_angle_rad + spec.slot_play_rad
    assert q["slide"] < stop + 0.001
    _push_knob(world, state, np.array([0.0, 5.0, 0.0]), 0.5)  # now sideways: the slot's roof
    assert state.q(world.data)["slide"] < stop + 0.001
    world, state = _lock_world(slide=stop)
    _push_knob(world, state, np.array([0.0, 5.0, 10.0]), 0.8)  # up while pushing left: in
    assert state.q(world.data)["slide"] > stop + spec.pin_diameter_m


def test_position_replay_of_the_oracle_fails_on_the_tight_slot_locks() -> None:
    outcomes = replay_across_instances("latch_lock_1", ["latch_lock_3", "latch_lock_4"])
    assert outcomes[0].target == "latch_lock_1" and outcomes[0].opened  # the control
    assert [o.opened for o in outcomes[1:]] == [False, False]


# -- specs ----------------------------------------------------------------------------------
def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "my_lock.toml"
    path.write_text(text)
    return path


def test_a_users_spec_file_is_a_scene(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        'type = "latch_lock"\nslot_angle_deg = 45.0\nslot_width_m = 0.0095\n[pose]\nx_m = 0.6\n',
    )
    scene = load_scene(path)
    assert scene.mechanism is not None and scene.mechanism.name == "my_lock"
    with SimArm(world="user-spec", scene=str(path), pace="fast", seed=0) as arm:
        assert arm.ground_truth()["is_open"] is False
        assert Oracle(arm.world).run(arm, _oracle_law(arm)).opened


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            'type = "latch_lock"\nslot_width_m = 0.005\n',
            "slot_width_m: 0.005 is narrower than the pin",
        ),
        ('type = "latch_lock"\nknob_radius = 0.05\n', "knob_radius: unknown parameter"),
        ('type = "latch_lock"\nfriction = "high"\n', "friction: 'high' is not a number"),
        ('type = "latch_lock"\n[pose]\nx_m = 2.0\n', "pose.x_m: 2 is above the maximum 0.85 m"),
        ('type = "chain_lock"\n[grasp]\nabout_deg = 30\n', "grasp.about_deg: 30 is above"),
        ('type = "latch_lock"\ntravel_to_stop_m = 0.01\n', "travel_to_stop_m"),
        ('type = "drawer_handle"\n[lever]\ntongue_length_m = 0.02\n', "tongue_length_m: 0.02"),
        ('type = "chain_lock"\nhead_span_m = 0.009\n', "head_span_m"),
        ('type = "cabinet"\ntarget = "sofa"\n', "target: 'sofa'"),
        ('type = "time_machine"\n', "type: 'time_machine' is unknown"),
        ("slot_width_m = 0.01\n", "type: missing"),
        ("type = \n", "not valid TOML"),
    ],
)
def test_a_bad_spec_is_rejected_naming_the_parameter(
    tmp_path: Path, text: str, message: str
) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(".", r"\.")):
        load_scene(_write(tmp_path, text))


def test_an_unknown_scene_name_lists_the_valid_ones() -> None:
    with pytest.raises(ValueError, match="latch_lock_1"):
        load_scene("latch_lock_9")


def test_a_mechanism_out_of_reach_is_rejected(tmp_path: Path) -> None:
    path = _write(tmp_path, 'type = "latch_lock"\n[pose]\nx_m = 0.85\ny_m = 0.45\n')
    with pytest.raises(ValueError, match="out of the arm's reach"):
        load_scene(path)
