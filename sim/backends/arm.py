"""The Panda in MuJoCo behind the ``Arm`` interface.

Like the real robot it compensates its own weight (MuJoCo gravcomp), clips torques to the
Panda's limits and their rate to 1000 Nm/s, tracks joint and Cartesian velocity commands
with an internal joint impedance, and trips a reflex (brakes on, ``ControlError``) when a
joint passes its position or velocity limit.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from drivers.arm import (
    Arm,
    ArmCommand,
    ArmModel,
    ArmState,
    CartesianVelocityCommand,
    ControlMode,
    JointVelocityCommand,
    TorqueCommand,
)
from drivers.errors import ControlError
from drivers.panda.reflex import rate_limit_torque, reflex_errors
from sim.appearance.draw import look_for
from sim.appearance.dress import dress
from sim.appearance.look import AppearanceOptions, Look
from sim.backends._world_device import WorldAttachment
from sim.control import START_POSES, SimulationControl
from sim.free_start import free_start_q
from sim.grasp_teacher import GraspTeacher
from sim.mechanisms.placement import move_mechanism
from sim.rig.hand import flange_to_ee
from sim.rig.names import RigNames
from sim.snapshot import SceneSnapshots
from sim.teacher import Teacher
from sim.world import Pace, SimWorld

#: Internal joint impedance used for velocity commands (the gains of libfranka's
#: joint-impedance example) [Nm/rad], [Nm s/rad].
JOINT_STIFFNESS = np.array([600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0])
JOINT_DAMPING = np.array([50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0])
#: Cartesian acceleration limits of the Panda's motion generator [m/s²], [rad/s²].
EE_ACCEL_MAX = np.array([13.0] * 3 + [25.0] * 3)
_IDENTITY4 = np.eye(4)
#: The simulated person takes the handle this long after being asked [s of sim time].
DEMONSTRATOR_DELAY_S = 0.2
#: Damping of the pseudo-inverse that maps twists to joint velocities.
DLS_DAMPING = 1e-3


class SimArmModel(ArmModel):
    """Model terms from MuJoCo at the world's current state (recomputed for an older one)."""

    def __init__(self, world: SimWorld) -> None:
        self._world = world
        m = world.model
        self._ee = m.site(RigNames.EE_SITE).id
        self._jac = np.zeros((6, m.nv))
        self._jac_linear, self._jac_angular = self._jac[:3], self._jac[3:]  # views, made once
        self._scratch = mujoco.MjData(m)
        self._mass = np.zeros((m.nv, m.nv))
        self._dofs = world.arm_dofs
        # Views into the live data, made once: attribute access on MjData costs per call.
        self._bias_now = world.data.qfrc_bias[self._dofs]
        self._gravcomp_now = world.data.qfrc_gravcomp[self._dofs]

    def _data_for(self, state: ArmState) -> mujoco.MjData:
        data = self._world.data
        if state.time_s == data.time:
            return data
        scratch = self._scratch
        scratch.qpos[:] = data.qpos
        scratch.qvel[:] = 0.0
        scratch.qpos[self._world.arm_qpos] = state.q
        scratch.qvel[self._dofs] = state.dq
        mujoco.mj_fwdPosition(self._world.model, scratch)
        mujoco.mj_fwdVelocity(self._world.model, scratch)
        return scratch

    def ee_jacobian(self, state: ArmState) -> NDArray[np.float64]:
        return self.jacobian_at(self._data_for(state))

    def jacobian_at(self, data: mujoco.MjData) -> NDArray[np.float64]:
        """End-effector Jacobian (6, 7) for ``data``'s current kinematics."""
        mujoco.mj_jacSite(self._world.model, data, self._jac_linear, self._jac_angular, self._ee)
        return self._jac[:, self._dofs].copy()

    def coriolis(self, state: ArmState) -> NDArray[np.float64]:
        if state.time_s == self._world.data.time:
            bias, gravcomp = self._bias_now, self._gravcomp_now
        else:
            data = self._data_for(state)
            bias, gravcomp = data.qfrc_bias[self._dofs], data.qfrc_gravcomp[self._dofs]
        out: NDArray[np.float64] = bias - gravcomp
        return out

    def gravity(self, state: ArmState) -> NDArray[np.float64]:
        out: NDArray[np.float64] = self._data_for(state).qfrc_gravcomp[self._dofs].copy()
        return out

    def mass(self, state: ArmState) -> NDArray[np.float64]:
        data = self._data_for(state)
        mujoco.mj_fullM(self._world.model, data, self._mass)
        return self._mass[self._dofs, self._dofs].copy()


class SimArm(Arm, SimulationControl):
    """Args:
    world: Name of the shared sim world.
    scene, pace, seed: World options, used if this backend creates the world.
    """

    def __init__(
        self,
        world: str = "default",
        scene: str | Path | None = None,
        pace: Pace | str | None = None,
        seed: int | None = None,
    ) -> None:
        super().__init__()
        self._attachment = WorldAttachment(world, scene, pace, seed)
        self._teacher: Teacher | GraspTeacher | None = None
        self._snapshots: SceneSnapshots | None = None
        self._errors: tuple[str, ...] = ()
        self._tau_d = np.zeros(7)
        self._q_d = np.zeros(7)
        self._dq_d = np.zeros(7)
        self._twist_d = np.zeros(6)
        self._flange_to_ee = flange_to_ee()

    @property
    def world(self) -> SimWorld:
        self._require_connected()
        return self._world

    @property
    def real_time(self) -> bool:
        return self.world.pace is Pace.REALTIME

    @property
    def model(self) -> ArmModel:
        self._require_connected()
        return self._model

    @property
    def flange_to_ee(self) -> NDArray[np.float64]:
        return self._flange_to_ee.copy()

    # -- lifecycle --------------------------------------------------------------------------
    def _connect(self) -> None:
        self._world = self._attachment.open()
        self._bind()
        self._world.add_reset_listener(self._on_reset)

    def _bind(self) -> None:
        """Look up ids and views in the world's current model."""
        world = self._world
        self._model = SimArmModel(world)
        self._qpos = world.arm_qpos
        self._dofs = world.arm_dofs
        self._ctrls = world.arm_ctrls
        self._ee = world.model.site(RigNames.EE_SITE).id
        self._tau_max = self.limits.tau_max_nm
        adr = world.arm_qpos
        self._qpos_slice = slice(int(adr[0]), int(adr[0]) + 7)
        if not (np.diff(adr) == 1).all():
            raise RuntimeError("arm joints must be contiguous in qpos")
        self._bind_views()

    def _close(self) -> None:
        self._stop_demonstrator()
        if self._snapshots is not None:
            self._snapshots.close()
            self._snapshots = None
        self._world.remove_reset_listener(self._on_reset)
        self._attachment.release()

    def _on_reset(self, reloaded: bool) -> None:
        self._stop_demonstrator()  # a reset ends any demonstration
        if reloaded:
            self._bind()
        self._errors = ()
        self._tau_d[:] = 0.0
        self._dq_d[:] = 0.0
        self._twist_d[:] = 0.0
        self._q_d = self._v_q.copy()
        if self._session is not None:  # reset mid-control: keep controlling from the new state
            self._world.set_brakes(False)

    # -- SimulationControl ----------------------------------------------------------------
    @property
    def scene_name(self) -> str:
        return self.world.scene.name

    @property
    def has_mechanism(self) -> bool:
        return self.world.scene.mechanism is not None

    def reset_simulation(self, seed: int | None = None, start: str = "grasp") -> None:
        if start not in START_POSES:
            raise ValueError(f"start: {start!r} is not {' or '.join(START_POSES)}")
        world = self.world
        if start == "free" and world.scene.mechanism is None:
            raise ValueError(f"start: scene {world.scene.name!r} has no mechanism to start from")
        world.reset(seed=seed)
        if start == "free":
            with world.lock:
                grasp = np.eye(4)
                site = world.model.site(RigNames.EE_SITE).id  # on the grasp after the reset
                grasp[:3, :3] = world.data.site_xmat[site].reshape(3, 3)
                grasp[:3, 3] = world.data.site_xpos[site]
            q = free_start_q(world.model, grasp, world.rng("free_start"))
            world.reset(q=q)

    def load_scene(self, scene: str, seed: int | None = None) -> None:
        self.world.load_scene(scene, seed)

    def apply_appearance(self, options: AppearanceOptions) -> Look | None:
        world = self.world
        look = look_for(world.scene, options)
        world.load_scene(dress(world.scene, look), world.seed, keep_state=True)
        return look

    def start_demonstrator(
        self,
        style: str,
        seed: int | None,
        arm_damping_nm_s_per_rad: Sequence[float],
        task: str = "open",
    ) -> None:
        self._stop_demonstrator()
        damping = np.asarray(arm_damping_nm_s_per_rad, dtype=np.float64)
        teacher: Teacher | GraspTeacher
        if task == "open":
            teacher = Teacher(self.world, style, seed, damping)
        elif task == "grasp":
            teacher = GraspTeacher(self.world, style, seed, damping)
        else:
            raise ValueError(f"task: {task!r} is not open or grasp")
        teacher.attach(DEMONSTRATOR_DELAY_S)
        self._teacher = teacher

    def demonstrator_status(self) -> dict[str, object]:
        teacher = self._teacher
        if teacher is None:
            return {"active": False, "done": False, "opened": False, "events": []}
        with self.world.lock:
            events = [
                {"time_s": round(e.time_s, 4), "phase": e.phase, "message": e.message}
                for e in teacher.events
            ]
            return {
                "active": True,
                "done": teacher.done,
                "opened": teacher.succeeded,
                "events": events,
            }

    def _stop_demonstrator(self) -> None:
        if self._teacher is not None:
            self._teacher.detach()
            self._teacher = None

    def move_mechanism(self, dx_m: float, dy_m: float, dyaw_rad: float) -> list[float]:
        world = self.world
        mechanism = world.scene.mechanism
        if mechanism is None:
            raise ValueError(f"scene {world.scene.name!r} has no mechanism to move")
        with world.lock:
            grasp = move_mechanism(world.model, world.data, mechanism, dx_m, dy_m, dyaw_rad)
        return [float(v) for v in grasp]

    def scene_snapshot(self, width: int, height: int) -> tuple[float, NDArray[np.uint8]]:
        if self._snapshots is None:
            self._snapshots = SceneSnapshots(self.world)
        return self._snapshots.take(width, height)

    def ground_truth(self) -> dict[str, object]:
        world = self.world
        with world.lock:
            truth: dict[str, object] = {"scene": world.scene.name, "time_s": float(world.data.time)}
            if world.scene.ground_truth is not None:
                truth.update(world.scene.ground_truth(world.model, world.data))
        return truth

    # -- state --------------------------------------------------------------------------------
    def _read_state(self) -> ArmState:
        with self._world.lock:
            return self._state()

    def _bind_views(self) -> None:
        """Views into the live MjData, made once: each MjData attribute access allocates."""
        data, dofs = self._world.data, self._dofs
        self._v_q = data.qpos[self._qpos_slice]
        self._v_dq = data.qvel[dofs]
        self._v_actuator = data.qfrc_actuator[dofs]
        self._v_gravcomp = data.qfrc_gravcomp[dofs]
        self._v_constraint = data.qfrc_constraint[dofs]
        self._v_applied = data.qfrc_applied[dofs]
        self._v_ee_rot = data.site_xmat[self._ee].reshape(3, 3)
        self._v_ee_pos = data.site_xpos[self._ee]
        self._v_ctrl = data.ctrl[self._ctrls]

    def _state(self) -> ArmState:
        pose = _IDENTITY4.copy()
        pose[:3, :3] = self._v_ee_rot
        pose[:3, 3] = self._v_ee_pos
        return ArmState(
            time_s=float(self._world.data.time),
            q=self._v_q.copy(),
            dq=self._v_dq.copy(),
            tau_j=self._v_actuator + self._v_gravcomp,
            tau_j_d=self._tau_d.copy(),
            tau_ext=self._v_constraint + self._v_applied,
            ee_pose=pose,
            errors=self._errors,
        )

    # -- control cycle ------------------------------------------------------------------------
    def _start_control(self, mode: ControlMode) -> None:
        if self._errors:
            raise ControlError(self._errors, "call recover() first")
        world = self._world
        world.take_clock(self)
        with world.lock:
            self._q_d = world.data.qpos[self._qpos].copy()
            self._dq_d[:] = 0.0
            self._twist_d[:] = 0.0
            self._tau_d[:] = 0.0
            world.data.ctrl[self._ctrls] = 0.0
            world.set_brakes(False)

    def _read_once(self) -> ArmState:
        if self._errors:
            raise ControlError(self._errors, "the arm is in a reflex; call recover()")
        self._world.step()
        errors = reflex_errors(self._v_q, self._v_dq, self.limits)
        if errors:
            self._trip(errors)
            raise ControlError(errors, "reflex: the arm stopped on its brakes")
        return self._state()

    def _trip(self, errors: tuple[str, ...]) -> None:
        self._errors = errors
        with self._world.lock:
            self._world.data.ctrl[self._ctrls] = 0.0
            self._world.set_brakes(True)

    def _write_once(self, command: ArmCommand) -> ArmCommand:
        data = self._world.data
        if isinstance(command, TorqueCommand):
            tau = rate_limit_torque(command.tau_nm, self._tau_d, self._world.dt, self.limits)
            applied: ArmCommand = TorqueCommand(tau)
        else:
            if isinstance(command, CartesianVelocityCommand):
                step = EE_ACCEL_MAX * self._world.dt
                self._twist_d = np.clip(command.twist, self._twist_d - step, self._twist_d + step)
                applied = CartesianVelocityCommand(self._twist_d.copy())
                dq_target = self._twist_to_joint_velocity(self._twist_d)
            else:
                assert isinstance(command, JointVelocityCommand)
                dq_target = command.dq_rad_per_s
            step = self.limits.ddq_max_rad_per_s2 * self._world.dt
            self._dq_d = np.clip(dq_target, self._dq_d - step, self._dq_d + step)
            if isinstance(command, JointVelocityCommand):
                applied = JointVelocityCommand(self._dq_d.copy())
            self._q_d += self._dq_d * self._world.dt
            q = data.qpos[self._qpos]
            dq = data.qvel[self._dofs]
            coriolis = data.qfrc_bias[self._dofs] - data.qfrc_gravcomp[self._dofs]
            tau = JOINT_STIFFNESS * (self._q_d - q) + JOINT_DAMPING * (self._dq_d - dq) + coriolis
            tau = rate_limit_torque(
                np.clip(tau, -self._tau_max, self._tau_max),
                self._tau_d,
                self._world.dt,
                self.limits,
            )
        self._tau_d = tau
        self._v_ctrl[:] = tau
        return applied

    def _twist_to_joint_velocity(self, twist: NDArray[np.float64]) -> NDArray[np.float64]:
        jac = self._model.jacobian_at(self._world.data)
        jjt = jac @ jac.T + DLS_DAMPING * np.eye(6)
        return jac.T @ np.linalg.solve(jjt, twist)

    def _stop_control(self) -> None:
        world = self._world
        with world.lock:
            world.data.ctrl[self._ctrls] = 0.0
            world.set_brakes(True)
        self._tau_d[:] = 0.0
        world.release_clock(self)

    def _recover(self) -> None:
        self._errors = ()
