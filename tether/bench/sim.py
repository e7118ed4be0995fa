"""``tether bench sim``: how fast the rig steps at 1 kHz under the Cartesian impedance law.

Each tick is the full driver path a controller uses: ``read_once`` (physics step, state,
reflex checks), the model terms, the control law, and a validated ``write_once``. The
target pose sweeps a 5 cm circle so the law works for its torques; in a mechanism scene it
follows the mechanism's opening path and back instead (the hand holds the knob, so the pin
slides along the housing's walls: the contact load of a trial).

The reference, ``physics_only_steps_per_s``, is ``mj_step`` alone on a copy of the rig's
MjData, its torques held. The two alternate in blocks of ``BLOCK_TICKS``, so that a slow
moment of the host falls on both alike: timed one after the other, seconds apart, their
ratio moved by a third between runs of the same build on these shared hosts. ``ratio`` is
the rig's steps per second over the reference's.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from controller.laws import CartesianImpedance, ModelTerms
from drivers.arm import ControlMode, TorqueCommand
from sim.backends.arm import SimArm
from sim.oracle import Oracle

#: Ticks per block; the rig's blocks and the physics-only ones alternate.
BLOCK_TICKS = 500


def run_sim_bench(seconds: float = 10.0, scene: str = "empty") -> dict[str, object]:
    """Step ``seconds`` of sim time; return the numbers."""
    ticks = round(seconds * 1000)
    with SimArm(world="bench-sim", scene=scene, pace="fast", seed=0) as arm:
        start = arm.read_state().ee_pose
        law = CartesianImpedance()
        target = start.copy()
        arm.start_control(ControlMode.TORQUE)
        for _ in range(200):  # warm up: compiled kernels load on their first call
            state = arm.read_once()
            arm.write_once(
                TorqueCommand(law.torques(state, ModelTerms.of(arm.model, state), target))
            )
        durations = np.empty(ticks)
        path = _target_path(arm, start, ticks)
        errors = []
        model, physics_data = arm.world.model, mujoco.MjData(arm.world.model)
        wall = physics_wall = 0.0
        for first in range(0, ticks, BLOCK_TICKS):
            block = range(first, min(first + BLOCK_TICKS, ticks))
            began = time.perf_counter()
            for i in block:
                t0 = time.perf_counter()
                state = arm.read_once()
                target = path[i]
                tau = law.torques(state, ModelTerms.of(arm.model, state), target)
                arm.write_once(TorqueCommand(tau))
                durations[i] = time.perf_counter() - t0
                if i % 10 == 0:  # sampled, to keep the bookkeeping out of the measurement
                    errors.append(state.ee_pose[:3, 3] - target[:3, 3])
            wall += time.perf_counter() - began
            with arm.world.lock:  # the reference steps the rig's own state and torques
                mujoco.mj_copyData(physics_data, model, arm.world.data)
            physics_wall += _physics_only_wall(model, physics_data, len(block))
        error = np.linalg.norm(np.array(errors[100:]), axis=1)  # after the first second
        arm.stop_control()
    return {
        "benchmark": "sim",
        "scene": scene,
        "ticks": ticks,
        "steps_per_s": round(ticks / wall, 1),
        "realtime_factor": round(ticks * 0.001 / wall, 2),
        "tick_us": {
            "p50": round(float(np.percentile(durations, 50) * 1e6), 2),
            "p99": round(float(np.percentile(durations, 99) * 1e6), 2),
        },
        "physics_only_steps_per_s": round(ticks / physics_wall, 1),
        "ratio": round(physics_wall / wall, 3),
        "tracking_error_mm": {
            "rms": round(float(np.sqrt(np.mean(error**2)) * 1e3), 3),
            "max": round(float(error.max() * 1e3), 3),
        },
    }


def _target_path(arm: SimArm, start: np.ndarray, ticks: int) -> np.ndarray:
    """Target poses (ticks, 4, 4): a 5 cm circle at 0.5 Hz, or in a mechanism scene its
    opening path, then back, over and over."""
    if arm.world.scene.mechanism is not None:
        opening = Oracle(arm.world).planned_path(arm.world.dt)
        lap = np.concatenate([opening, opening[::-1]])
        return lap[np.arange(ticks) % len(lap)]
    phase = 2 * np.pi * 0.5 * np.arange(ticks) / 1000.0
    circle = np.stack([np.cos(phase) - 1, np.sin(phase), np.zeros(ticks)], axis=1)
    path = np.repeat(start[None], ticks, axis=0)
    path[:, :3, 3] = start[:3, 3] + 0.05 * circle
    return path


def _physics_only_wall(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    """Wall time [s] of ``steps`` bare ``mj_step`` calls on ``data``."""
    began = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return time.perf_counter() - began
