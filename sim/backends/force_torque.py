"""The wrist ATI Mini40 in MuJoCo behind the ``ForceTorqueSensor`` interface.

Each sample is the wrench that contacts, grasps and applied forces exert on the hand and
fingers (MuJoCo's ``cfrc_ext`` over the hand subtree), moved to the sensor frame. That is
what a real sensor reads once the hand's own weight and inertia are compensated with its
identified load, so here they never appear. On top come a slowly drifting bias (cleared by
``bias()``) and white noise of the Mini40's order.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from pathlib import Path

import mujoco
import numpy as np
from numba import njit
from numpy.typing import NDArray

from drivers.errors import DeviceTimeoutError
from drivers.force_torque import ForceTorqueSensor, WrenchSample
from sim.backends._world_device import WorldAttachment
from sim.rig.hand import flange_to_sensor
from sim.rig.names import RigNames
from sim.world import Pace, SimWorld

#: Samples whose noise is drawn at once (12 standard normals each: 6 white, 6 for the walk).
NOISE_BLOCK_SAMPLES = 1000


class SimForceTorque(ForceTorqueSensor):
    """Args:
    world, scene, pace, seed: The shared sim world (see ``sim.backends``).
    rate_hz: Sample rate [Hz] (at most the physics rate).
    latency_s: Delay from sampling to availability [s].
    noise_force_n, noise_torque_nm: White-noise standard deviation per axis.
    bias_force_n, bias_torque_nm: Standard deviation of the power-on offset.
    drift_force_n_per_sqrt_s, drift_torque_nm_per_sqrt_s: Random-walk rate of the offset.
    """

    def __init__(
        self,
        world: str = "default",
        scene: str | Path | None = None,
        pace: Pace | str | None = None,
        seed: int | None = None,
        rate_hz: float = 1000.0,
        latency_s: float = 0.001,
        noise_force_n: float = 0.03,
        noise_torque_nm: float = 0.0008,
        bias_force_n: float = 0.8,
        bias_torque_nm: float = 0.02,
        drift_force_n_per_sqrt_s: float = 0.01,
        drift_torque_nm_per_sqrt_s: float = 0.0003,
    ) -> None:
        super().__init__()
        self._attachment = WorldAttachment(world, scene, pace, seed)
        self._rate_hz = float(rate_hz)
        self._latency_s = float(latency_s)
        self._noise = np.array([noise_force_n] * 3 + [noise_torque_nm] * 3)
        self._bias_std = np.array([bias_force_n] * 3 + [bias_torque_nm] * 3)
        self._drift = np.array([drift_force_n_per_sqrt_s] * 3 + [drift_torque_nm_per_sqrt_s] * 3)
        self._samples: deque[tuple[float, int, NDArray[np.float64]]] = deque(maxlen=2000)
        self._tare = np.zeros(6)
        self._fresh = threading.Condition()

    @property
    def rate_hz(self) -> float:
        return self._rate_hz

    @property
    def flange_to_sensor(self) -> NDArray[np.float64]:
        return flange_to_sensor()

    def _connect(self) -> None:
        self._world = self._attachment.open()
        with self._world.lock:
            self._bind()
        self._world.add_dynamics_hook(self._sample_after_dynamics)
        self._world.add_reset_listener(self._on_reset)

    def _on_reset(self, reloaded: bool) -> None:
        self._bind()

    def _bind(self) -> None:
        """Look up the hand in the current model and restart the sample stream."""
        world = self._world
        m = world.model
        hand = m.body(RigNames.HAND).id
        self._bodies = np.array([b for b in range(m.nbody) if self._in_subtree(world, b, hand)])
        self._root = int(m.body_rootid[hand])
        self._site = m.site(RigNames.FT_SITE).id
        self._rng = world.rng("force_torque")
        self._offset = self._rng.normal(0.0, self._bias_std)
        self._noise_block = np.empty((0, 12))
        self._noise_next = 0
        self._period = max(1.0 / self._rate_hz, world.dt)
        self._next_sample = float(world.data.time)
        self._sequence = 0
        self._samples.clear()
        self._tare = np.zeros(6)
        self._true = np.zeros(6)
        self._drift_step = self._drift * np.sqrt(self._period)
        self._bind_views()
        # The power-on sample: bind follows a reset's mj_forward, so the forces are current.
        self._sample(float(world.data.time))

    @staticmethod
    def _in_subtree(world: SimWorld, body: int, root: int) -> bool:
        parent = world.model.body_parentid
        while body > 0:
            if body == root:
                return True
            body = int(parent[body])
        return False

    def _close(self) -> None:
        self._world.remove_reset_listener(self._on_reset)
        self._world.remove_dynamics_hook(self._sample_after_dynamics)
        self._attachment.release()

    def true_wrench(self) -> NDArray[np.float64]:
        """Noise- and bias-free interaction wrench [force; torque] (6,) in the sensor frame,
        at the latest sample. For tests and experiments only; clients see ``read()``."""
        with self._world.lock:
            return self._true.copy()

    def _bind_views(self) -> None:
        """Views into the live MjData, made once: each MjData attribute access allocates."""
        d = self._world.data
        self._v_cfrc_ext = d.cfrc_ext
        self._v_com = d.subtree_com[self._root]
        self._v_site_pos = d.site_xpos[self._site]
        self._v_site_rot = d.site_xmat[self._site]

    def _sample_after_dynamics(self) -> None:
        """Dynamics hook: the step just solved the constraint forces of the state it started
        from (``data.time`` has already moved on by one step), and only now do they match the
        contact list; after the next kinematics they are stale."""
        self._sample(float(self._world.data.time) - self._world.dt)

    def _sample(self, now: float) -> None:
        if now + 1e-9 < self._next_sample:
            return
        self._next_sample += self._period
        if self._noise_next == len(self._noise_block):
            # Drawn a block at a time: the same numbers as 12 a sample, at a tenth the cost.
            self._noise_block = self._rng.standard_normal((NOISE_BLOCK_SAMPLES, 12))
            self._noise_next = 0
        noise = self._noise_block[self._noise_next]
        self._noise_next += 1
        mujoco.mj_rnePostConstraint(self._world.model, self._world.data)
        raw = np.empty(6)
        _sample_wrench(
            self._v_cfrc_ext,
            self._bodies,
            self._v_com,
            self._v_site_pos,
            self._v_site_rot,
            self._offset,
            self._drift_step,
            self._noise,
            noise,
            self._true,
            raw,
        )
        self._sequence += 1
        self._samples.append((now, self._sequence, raw))

    def _delivered(self) -> tuple[float, int, NDArray[np.float64]] | None:
        """The newest sample whose latency has passed, under the world lock."""
        now = float(self._world.data.time)
        for sample in reversed(self._samples):
            if sample[0] + self._latency_s <= now + 1e-9:
                return sample
        return None

    def _read(self, timeout_s: float) -> WrenchSample:
        deadline = None
        while True:
            with self._world.lock:
                sample = self._delivered()
                now = float(self._world.data.time)
            if sample is not None and now - sample[0] <= max(timeout_s, 2 * self._period):
                t, seq, raw = sample
                wrench = raw - self._tare  # a new array: the sample may hold views of it
                return WrenchSample(t, seq, wrench[:3], wrench[3:])
            if deadline is None:
                deadline = time.perf_counter() + timeout_s
            if time.perf_counter() >= deadline:
                raise DeviceTimeoutError(f"no F/T sample within {timeout_s:.3f} s")
            time.sleep(0.0002)

    def _bias(self, samples: int) -> None:
        """Average the latest ``samples`` readings. If the world is not advancing (the caller
        itself drives the clock), settle for those already taken, as long as there is one."""
        stalled_since = time.perf_counter()
        have = -1
        while True:
            with self._world.lock:
                recent = [s[2] for s in list(self._samples)[-samples:]]
            if len(recent) >= samples:
                break
            if len(recent) != have:
                have, stalled_since = len(recent), time.perf_counter()
            elif time.perf_counter() - stalled_since > 0.05:
                if recent:
                    break
                raise DeviceTimeoutError("no F/T samples to bias on: is the world running?")
            time.sleep(0.001)
        self._tare = np.mean(recent, axis=0)


@njit(cache=True)
def _sample_wrench(
    cfrc_ext, bodies, com, site_pos, site_rot, offset, drift_step, noise_std, noise, true, raw
):
    """One sample: the hand's interaction wrench in the sensor frame into ``true`` (6,), the
    offset's random-walk step, and ``raw`` (6,) = true + offset + white noise.

    ``cfrc_ext`` (nbody, 6) is [torque about the subtree's centre of mass; force] in the
    world frame, summed over ``bodies``; the torque moves from ``com`` to the sensor's origin
    ``site_pos``, and both turn into the sensor frame (``site_rot``, 9, row-major).
    ``noise`` (12,) is standard normal: 6 for the sample, 6 for the walk. Compiled: it runs
    every physics step, and in numpy it was some twenty small array calls (26 µs)."""
    ext = np.zeros(6)
    for b in bodies:
        for k in range(6):
            ext[k] += cfrc_ext[b, k]
    arm = com - site_pos
    torque = np.empty(3)
    torque[0] = ext[0] + arm[1] * ext[5] - arm[2] * ext[4]
    torque[1] = ext[1] + arm[2] * ext[3] - arm[0] * ext[5]
    torque[2] = ext[2] + arm[0] * ext[4] - arm[1] * ext[3]
    for i in range(3):  # rotᵀ @ v: column i of the row-major rotation
        true[i] = site_rot[i] * ext[3] + site_rot[3 + i] * ext[4] + site_rot[6 + i] * ext[5]
        true[3 + i] = (
            site_rot[i] * torque[0] + site_rot[3 + i] * torque[1] + site_rot[6 + i] * torque[2]
        )
    for k in range(6):
        offset[k] += drift_step[k] * noise[6 + k]
        raw[k] = true[k] + offset[k] + noise_std[k] * noise[k]
