"""The daemon's modes and the controllers behind them.

- ``idle``: gravity compensation (the arm carries its own weight) with joint damping, so the
  arm comes to rest and stays there;
- ``teach``: gravity compensation with light damping and zero stiffness, for kinesthetic
  demonstrations;
- ``hold``: Cartesian impedance at a pose (where the robot was when the hold began);
- ``twist``: velocity impedance toward the streamed twist;
- ``skill``: a skill's command, through ``CommandExecutor``;
- ``stopped``: the arm is in a reflex, on its brakes; nothing is commanded until a client asks
  for another mode.

Every controller maps a tick to joint torques (7,) [Nm], gravity excluded; the safety layer
adds its push-back and clips afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from controller.daemon.skills.base import Pose, SkillCommand, Torques, Twist, Wrench
from controller.laws import (
    CartesianImpedance,
    ImpedanceGains,
    ModelTerms,
    VelocityImpedance,
    kernels,
)
from controller.laws.teach import TeachMode
from drivers.arm import ArmState
from drivers.panda.limits import PANDA_LIMITS, PandaLimits


class Mode(StrEnum):
    IDLE = "idle"
    TEACH = "teach"
    HOLD = "hold"
    TWIST = "twist"
    SKILL = "skill"
    STOPPED = "stopped"


#: Modes a client may ask for through ``srv/mode`` (skill and stopped are entered otherwise).
REQUESTABLE_MODES = (Mode.IDLE, Mode.TEACH, Mode.HOLD, Mode.TWIST)
#: Joint damping in idle [Nm s/rad]: more than teach, so an idle arm settles.
IDLE_DAMPING = np.array([6.0, 6.0, 6.0, 6.0, 2.0, 2.0, 1.0])


@dataclass(frozen=True, slots=True)
class Tick:
    """The robot at one loop tick (device clock ``state.time_s``).

    Attributes:
        state: As read from the arm.
        terms: Jacobian (6, 7) and Coriolis (7,) at ``state``.
        ee_twist: (6,) [m/s, rad/s] in the base frame.
        wrench_base: F/T (6,) [N, Nm] in the base frame, bias removed (zeros without a sensor).
        force_n: |F| [N] of the F/T force, low-pass filtered (``SafetyConfig.force_filter_s``),
            NaN without a fresh sample. The limits judge this one.
        dt_s: Tick period [s].
    """

    state: ArmState
    terms: ModelTerms
    ee_twist: NDArray[np.float64]
    wrench_base: NDArray[np.float64]
    force_n: float
    dt_s: float


class Idle:
    def torques(self, tick: Tick) -> NDArray[np.float64]:
        out: NDArray[np.float64] = tick.terms.coriolis - IDLE_DAMPING * tick.state.dq
        return out


class Teach:
    def __init__(self) -> None:
        self._law = TeachMode()

    def torques(self, tick: Tick) -> NDArray[np.float64]:
        return self._law.torques(tick.state, tick.terms)


class Hold:
    """Cartesian impedance at ``target`` (4, 4); ``q_nominal`` is the null-space posture."""

    def __init__(self, target: NDArray[np.float64], q_nominal: NDArray[np.float64]) -> None:
        self.target = target.copy()
        self._law = CartesianImpedance(q_nominal=q_nominal)

    def torques(self, tick: Tick) -> NDArray[np.float64]:
        return self._law.torques(tick.state, tick.terms, self.target)


class TwistFollower:
    """Velocity impedance toward the latest streamed twist (zero until one arrives)."""

    def __init__(self, pose: NDArray[np.float64], q_nominal: NDArray[np.float64]) -> None:
        self._law = VelocityImpedance()
        self._law.impedance.q_nominal = q_nominal.copy()
        self._law.reset(pose)
        self.twist = np.zeros(6)

    @property
    def reference(self) -> NDArray[np.float64]:
        ref = self._law.reference
        assert ref is not None
        return ref

    def torques(self, tick: Tick) -> NDArray[np.float64]:
        return self._law.torques(tick.state, tick.terms, self.twist, tick.dt_s)


#: Inside this of a joint limit [rad], a ``Wrench`` command's null-space torque pushes the
#: joint back (docs/architecture.md, "Control": joint limits under eq. 5).
LIMIT_ZONE_RAD = 0.5
#: Its stiffness [Nm/rad]: 13.5 Nm at the safety stop's 0.05 rad margin.
LIMIT_NM_PER_RAD = 30.0


class CommandExecutor:
    """Turns a skill's command into torques with the daemon's shared laws.

    One velocity impedance (for ``Twist``) and one Cartesian impedance per gain set (for
    ``Pose``) live as long as the skill; ``Wrench`` goes through eq. 5 with the posture spring
    and, in the null space too, a push away from joint limits: an ECE leaves orientation to
    the mechanism, and a lever that turns the hand can lead the arm's redundancy into a limit.
    """

    def __init__(
        self,
        pose: NDArray[np.float64],
        q_nominal: NDArray[np.float64],
        limits: PandaLimits = PANDA_LIMITS,
    ) -> None:
        self._q_nominal = q_nominal.copy()
        self._q_min, self._q_max = limits.q_min_rad, limits.q_max_rad
        self._pose = CartesianImpedance(q_nominal=q_nominal)
        self._by_gains: dict[tuple[float, ...], CartesianImpedance] = {}
        self._twist = TwistFollower(pose, q_nominal)
        g = self._pose.gains
        self._null_k = g.nullspace_nm_per_rad
        self._null_d = g.nullspace_damping_nm_s_per_rad

    def torques(self, command: SkillCommand, tick: Tick) -> NDArray[np.float64]:
        if isinstance(command, Pose):
            law = self._pose if command.gains is None else self._law_for(command.gains)
            return law.torques(
                tick.state, tick.terms, command.target, command.twist, command.wrench
            )
        if isinstance(command, Twist):
            self._twist.twist = command.twist
            return self._twist.torques(tick)
        if isinstance(command, Wrench):
            state = tick.state
            tau_null = self._null_k * (self._q_nominal - state.q) - self._null_d * state.dq
            tau_null += kernels.joint_limit_avoidance(
                state.q, self._q_min, self._q_max, LIMIT_ZONE_RAD, LIMIT_NM_PER_RAD
            )
            return kernels.operational_space_torques(  # type: ignore[no-any-return]
                tick.terms.jacobian, command.wrench, tick.terms.coriolis, tau_null
            )
        if isinstance(command, Torques):
            return command.tau_nm
        raise TypeError(f"unknown skill command {type(command).__name__}")

    def _law_for(self, gains: ImpedanceGains) -> CartesianImpedance:
        key = (
            gains.translational_n_per_m,
            gains.rotational_nm_per_rad,
            gains.damping_ratio,
            gains.effective_mass_kg,
            gains.effective_inertia_kg_m2,
            gains.nullspace_nm_per_rad,
            gains.nullspace_damping_nm_s_per_rad,
        )
        law = self._by_gains.get(key)
        if law is None:
            law = self._by_gains[key] = CartesianImpedance(gains, self._q_nominal)
        return law
