"""The MuJoCo world the sim backends share: one model, one clock.

Time advances only in ``step()``. While an arm control session runs, the arm's
``read_once`` steps the world, once per 1 kHz tick. Otherwise, in real-time pace, a
background thread steps it with the arm on its brakes, so the gripper and sensors live
on, as on a Panda standing in its brakes. In fast pace nothing moves between ticks.

Stepping uses MuJoCo's split step: ``mj_step2`` integrates the controls written in the last
tick, then ``mj_step1`` computes kinematics, Jacobians and bias forces at the new state, so
what a controller reads is exact for the state it acts on.
"""

from __future__ import annotations

import os
import secrets
import threading
import time
import zlib
from collections.abc import Callable
from enum import StrEnum
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from sim.rig.names import RigNames
from sim.scenes import Scene, load_scene
from sim.state_copy import carry_state

StepHook = Callable[[], None]
#: A real-time step's wait for the wall clock [s]: the last ``SPIN_S`` of it spun, the rest
#: slept. A normal thread spins it whole (1 ms ticks: sleep wakes late on a shared VM), and
#: yields the core to any thread that can run meanwhile. A SCHED_FIFO thread sleeps all but
#: its last 0.3 ms: spinning, it starves the normal tasks on its core (at SCHED_FIFO a yield
#: gives way to none of them), and the kernel then takes the core from it for them at once
#: (Linux's deadline server for normal tasks, 50 ms a second since 6.12). With the camera
#: rendering on the CPU, a spinning SCHED_FIFO loop was late 0.015-0.020 of its ticks with
#: stalls of 4-6 ms, and with two busy processes beside it stalls of 53 ms; sleeping, 0 in
#: every run (docs/architecture.md, "What the split measures").
SPIN_S, FIFO_SPIN_S = 0.0015, 0.0003
#: The shortest sleep worth taking before the spin [s].
MIN_SLEEP_S = 0.00005
REAL_TIME_POLICIES = (os.SCHED_FIFO, os.SCHED_RR)
#: Called under the world lock after a reset; ``True`` when the model itself was rebuilt.
ResetListener = Callable[[bool], None]


class Pace(StrEnum):
    REALTIME = "realtime"  # wall-clock 1 kHz
    FAST = "fast"  # as fast as the CPU allows


class SimWorld:
    """A compiled scene with its data, clock, brakes and step hooks.

    Args:
        scene: Scene name or mechanism spec path (see ``sim.scenes.load_scene``).
        pace: ``realtime`` or ``fast``.
        seed: Seeds every noise source; None draws fresh entropy.
    """

    def __init__(
        self,
        scene: str | Path | Scene = "empty",
        pace: Pace | str = Pace.REALTIME,
        seed: int | None = None,
    ) -> None:
        self.pace = Pace(pace)
        self.lock = threading.RLock()
        self._hooks: list[StepHook] = []
        self._dynamics_hooks: list[StepHook] = []
        self._reset_listeners: list[ResetListener] = []
        self._clock_owner: object | None = None
        self._wall_origin = 0.0
        self._sim_origin = 0.0
        self._idle_stop = threading.Event()
        self._idle_thread: threading.Thread | None = None
        self._compile(scene, seed)

    def _compile(self, scene: str | Path | Scene, seed: int | None) -> None:
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self.seed = secrets.randbits(63) if seed is None else int(seed)
        self.model = self.scene.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.dt = float(self.model.opt.timestep)
        m = self.model
        self.arm_qpos = np.array([m.joint(j).qposadr[0] for j in RigNames.ARM_JOINTS])
        self.arm_dof = np.array([m.joint(j).dofadr[0] for j in RigNames.ARM_JOINTS])
        self.arm_ctrl = np.array([m.actuator(a).id for a in RigNames.ARM_ACTUATORS])
        if not (np.diff(self.arm_dof) == 1).all() or not (np.diff(self.arm_ctrl) == 1).all():
            raise RuntimeError("arm joints and motors must be contiguous in the model")
        self.arm_dofs = slice(int(self.arm_dof[0]), int(self.arm_dof[0]) + 7)
        self.arm_ctrls = slice(int(self.arm_ctrl[0]), int(self.arm_ctrl[0]) + 7)
        self._brakes = self._add_brakes_index()
        self._reset_physics()

    # -- set-up ---------------------------------------------------------------------------
    def _add_brakes_index(self) -> NDArray[np.int64]:
        """Equality ids of the per-joint brakes, if the scene has them (sim.world adds them)."""
        ids = []
        for joint in RigNames.ARM_JOINTS:
            eq = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_EQUALITY, f"brake_{joint}")
            if eq < 0:
                raise RuntimeError(f"scene lacks brake_{joint}; build it with sim.rig")
            ids.append(eq)
        return np.array(ids)

    def reset(self, q: NDArray[np.float64] | None = None, seed: int | None = None) -> None:
        """Reset physics to the scene's initial state (arm at ``q`` or the scene's start).
        With ``seed``, every noise source is reseeded too."""
        with self.lock:
            if seed is not None:
                self.seed = int(seed)
            self._reset_physics(q)
            self._notify(reloaded=False)

    def _reset_physics(self, q: NDArray[np.float64] | None = None) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.arm_qpos] = self.scene.initial_q if q is None else q
        self.data.ctrl[:] = 0.0  # before prepare, which may set the gripper's servo
        if self.scene.prepare is not None:
            self.scene.prepare(self.model, self.data)
        self.set_brakes(True)
        mujoco.mj_forward(self.model, self.data)
        self._sync_wall_clock()

    def load_scene(
        self, scene: str | Path | Scene, seed: int | None = None, keep_state: bool = False
    ) -> None:
        """Replace the scene. Attached devices rebind in their reset listeners. Nobody may
        hold the clock meanwhile. A bad scene raises ValueError and leaves the old one.

        With ``keep_state`` (another build of the same scene: a new look, sim.appearance) the
        state carries over by element name (``sim.state_copy``) instead of starting afresh:
        the arm, the fingers, the mechanism and the grasp weld stay as they were."""
        if self._clock_owner is not None:
            raise RuntimeError("stop control before loading another scene")
        loaded = scene if isinstance(scene, Scene) else load_scene(scene)
        self._stop_idle_clock()
        try:
            with self.lock:
                old = (self.model, self.data)
                self._compile(loaded, seed)
                if keep_state:
                    carry_state(*old, self.model, self.data)
                    mujoco.mj_forward(self.model, self.data)
                    self._sync_wall_clock()
                self._notify(reloaded=True)
        finally:
            self.start()

    def _notify(self, reloaded: bool) -> None:
        for listener in list(self._reset_listeners):
            listener(reloaded)

    def add_reset_listener(self, listener: ResetListener) -> None:
        """Call ``listener(reloaded)`` after every ``reset`` and ``load_scene``."""
        self._reset_listeners.append(listener)

    def remove_reset_listener(self, listener: ResetListener) -> None:
        if listener in self._reset_listeners:
            self._reset_listeners.remove(listener)

    def rng(self, stream: str) -> np.random.Generator:
        """A generator for one noise source, reproducible from the world's seed."""
        return np.random.default_rng([self.seed, zlib.crc32(stream.encode())])

    # -- brakes ---------------------------------------------------------------------------
    def set_brakes(self, engaged: bool) -> None:
        """Lock every arm joint where it is (engaged) or free them for torque control."""
        with self.lock:
            if engaged:
                for eq, adr in zip(self._brakes, self.arm_qpos, strict=True):
                    self.model.eq_data[eq, 0] = self.data.qpos[adr]
                # Brakes grip within a few ms; model them as stopping the joints at once.
                self.data.qvel[self.arm_dofs] = 0.0
            self.data.eq_active[self._brakes] = engaged

    @property
    def brakes_engaged(self) -> bool:
        return bool(self.data.eq_active[self._brakes].all())

    # -- hooks and clock ------------------------------------------------------------------
    def add_step_hook(self, hook: StepHook) -> None:
        """Call ``hook()`` after every step, under the world lock."""
        with self.lock:
            self._hooks.append(hook)

    def remove_step_hook(self, hook: StepHook) -> None:
        with self.lock:
            if hook in self._hooks:
                self._hooks.remove(hook)

    def add_dynamics_hook(self, hook: StepHook) -> None:
        """Call ``hook()`` in every step right after the dynamics (``mj_step2``), before the
        next kinematics: the only moment the constraint forces (``efc_force``) match the
        contacts in ``data``. ``mj_step1`` rebuilds the constraints in a recycled arena, so
        reading forces from a step hook reads stale or garbage memory."""
        with self.lock:
            self._dynamics_hooks.append(hook)

    def remove_dynamics_hook(self, hook: StepHook) -> None:
        with self.lock:
            if hook in self._dynamics_hooks:
                self._dynamics_hooks.remove(hook)

    def take_clock(self, owner: object) -> None:
        """Make ``owner`` the only caller of ``step()`` (an arm control session)."""
        if self._clock_owner is not None and self._clock_owner is not owner:
            raise RuntimeError("another controller already drives this world")
        self._stop_idle_clock()
        self._clock_owner = owner
        self._sync_wall_clock()

    def release_clock(self, owner: object) -> None:
        if self._clock_owner is owner:
            self._clock_owner = None
            self._start_idle_clock()

    def step(self) -> None:
        """Advance one timestep, run hooks, and (in real-time pace) wait for the wall clock."""
        self._advance()
        if self.pace is Pace.REALTIME:
            self._wait_for_wall_clock(self.data.time)

    def _advance(self) -> None:
        with self.lock:
            mujoco.mj_step2(self.model, self.data)
            for hook in self._dynamics_hooks:
                hook()
            mujoco.mj_step1(self.model, self.data)
            for hook in self._hooks:
                hook()

    def _sync_wall_clock(self) -> None:
        self._wall_origin = time.perf_counter()
        self._sim_origin = float(self.data.time)

    def _wait_for_wall_clock(self, sim_time: float) -> None:
        target = self._wall_origin + (sim_time - self._sim_origin)
        now = time.perf_counter()
        if now - target > 0.05:  # fell far behind (a debugger, a stall): resynchronise
            self._sync_wall_clock()
            return
        policy = os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK
        spin_s = FIFO_SPIN_S if policy in REAL_TIME_POLICIES else SPIN_S
        if target - now > spin_s + MIN_SLEEP_S:
            time.sleep(target - now - spin_s)
        while time.perf_counter() < target:
            # Spin, but give the core (and the interpreter lock) to any thread that can run:
            # a normal thread's spin otherwise takes it from the daemon's own publishers.
            # At SCHED_FIFO this yields only to threads of the same priority.
            os.sched_yield()

    def start(self) -> None:
        """In real-time pace, let time run (arm on its brakes) until a controller takes the
        clock. In fast pace time stands still between controller ticks: runs stay exactly
        reproducible from the seed."""
        self._start_idle_clock()

    def _start_idle_clock(self) -> None:
        if self.pace is Pace.REALTIME and self._idle_thread is None and self._clock_owner is None:
            self._idle_stop.clear()
            self._idle_thread = threading.Thread(
                target=self._idle_loop, name="sim-idle-clock", daemon=True
            )
            self._idle_thread.start()

    def _stop_idle_clock(self) -> None:
        thread = self._idle_thread
        if thread is not None:
            self._idle_stop.set()
            thread.join()
            self._idle_thread = None

    def _idle_loop(self) -> None:
        self._sync_wall_clock()
        while not self._idle_stop.is_set():
            self._advance()
            target = self._wall_origin + (self.data.time - self._sim_origin)
            delay = target - time.perf_counter()
            if delay > 0:
                time.sleep(delay)  # idle: wake-up jitter does not matter here
            elif delay < -0.05:
                self._sync_wall_clock()

    def close(self) -> None:
        self._stop_idle_clock()
        self._clock_owner = None


_WORLDS: dict[str, tuple[SimWorld, int]] = {}
_WORLDS_LOCK = threading.Lock()


def open_world(
    name: str = "default",
    scene: str | Path | None = None,
    pace: Pace | str | None = None,
    seed: int | None = None,
) -> SimWorld:
    """The process-wide world ``name``, created on first use and reference-counted.

    Options given for an existing world must match it; None accepts whatever it has.
    """
    with _WORLDS_LOCK:
        if name in _WORLDS:
            world, users = _WORLDS[name]
            mismatch = [
                key
                for key, want, have in (
                    ("scene", scene, world.scene.name),
                    ("pace", pace, world.pace),
                    ("seed", seed, world.seed),
                )
                if want is not None and str(want) != str(have)
            ]
            if mismatch:
                raise ValueError(f"sim world {name!r} is already open with other {mismatch}")
            _WORLDS[name] = (world, users + 1)
            return world
        world = SimWorld(scene or "empty", pace or Pace.REALTIME, seed)
        world.start()
        _WORLDS[name] = (world, 1)
        return world


def release_world(name: str = "default") -> None:
    """Drop one reference to world ``name``; the last one closes it."""
    with _WORLDS_LOCK:
        if name not in _WORLDS:
            return
        world, users = _WORLDS[name]
        if users > 1:
            _WORLDS[name] = (world, users - 1)
        else:
            del _WORLDS[name]
            world.close()
