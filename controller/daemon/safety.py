"""Safety inside the daemon: soft limits that push back, and stops that report.

Two layers, as in Polymetis' safety controller:

- **Push-back** (every tick, every mode). Inside a margin before a joint position limit, a
  spring (and a damper toward the limit) pushes the joint back; past a velocity margin, a
  damper slows the joint; inside a margin before a face of the Cartesian workspace box, a
  spring-damper wrench pushes the end effector back in, through Jᵀ. Then every torque is
  clipped to a fraction of the Panda's limit.
- **Stops** (edge-triggered). A joint within ``joint_stop_margin_rad`` of its limit, a joint
  faster than ``velocity_stop_fraction`` of its limit, the end effector outside the box by
  more than ``workspace_stop_m``, or a contact force (low-pass filtered) above
  ``max_force_n`` for ``force_debounce_samples`` samples trips a stop: the daemon aborts
  the active motion, holds where the robot is, and publishes a SAFETY_STOP event. A tripped
  condition trips again only if it gets worse by ``retrip_step``, or after it clears (with
  hysteresis), so backing out of a limit is never blocked and a persisting condition does
  not flood events.

The Panda's own reflexes stay the last line: the daemon's limits sit inside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from numpy.typing import NDArray

from drivers.panda.limits import PANDA_LIMITS, PandaLimits

#: Condition names, in the order of the severity vector.
JOINT_POSITION, JOINT_VELOCITY, WORKSPACE, CONTACT_FORCE = (
    "joint_position_limit",
    "joint_velocity_limit",
    "workspace",
    "contact_force",
)
CONDITIONS = (JOINT_POSITION, JOINT_VELOCITY, WORKSPACE, CONTACT_FORCE)


@dataclass(frozen=True)
class WorkspaceBox:
    """Axis-aligned box [m] in the base frame that the end effector (TCP) must stay in.

    The default suits the rig: in front of the robot, above the table top (the TCP touches the
    table at about z = 0.01 m, so pressing on the table is the force limit's business)."""

    lower_m: tuple[float, float, float] = (0.05, -0.60, -0.01)
    upper_m: tuple[float, float, float] = (0.90, 0.60, 0.95)

    def __post_init__(self) -> None:
        for name in ("lower_m", "upper_m"):
            value = getattr(self, name)
            if len(value) != 3 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"workspace.{name}: expected 3 finite numbers, got {value}")
        if not all(lo < hi for lo, hi in zip(self.lower_m, self.upper_m, strict=True)):
            raise ValueError(f"workspace: lower {self.lower_m} must be below upper {self.upper_m}")

    @classmethod
    def parse(cls, text: str) -> WorkspaceBox:
        """From ``"xmin,xmax,ymin,ymax,zmin,zmax"`` [m]."""
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            raise ValueError(f"workspace: {text!r} is not six comma-separated numbers") from None
        if len(values) != 6:
            raise ValueError(f"workspace: expected xmin,xmax,ymin,ymax,zmin,zmax; got {text!r}")
        return cls(
            (values[0], values[2], values[4]),
            (values[1], values[3], values[5]),
        )

    def outside_by(self, position_m: NDArray[np.float64]) -> float:
        """How far [m] ``position_m`` (3,) lies outside the box (0 inside)."""
        lo, hi = np.asarray(self.lower_m), np.asarray(self.upper_m)
        gap = np.maximum(lo - position_m, 0.0) + np.maximum(position_m - hi, 0.0)
        return float(np.linalg.norm(gap))

    def as_dict(self) -> dict[str, list[float]]:
        return {"lower_m": list(self.lower_m), "upper_m": list(self.upper_m)}


@dataclass(frozen=True)
class SafetyConfig:
    """Limits and gains of the daemon's safety layer. Units in the names."""

    limits: PandaLimits = PANDA_LIMITS
    #: Width of the zone before each joint limit where the push-back spring acts.
    joint_margin_rad: float = 0.15
    joint_stiffness_nm_per_rad: float = 40.0
    joint_damping_nm_s_per_rad: float = 4.0
    #: A joint this close to its limit stops the robot.
    joint_stop_margin_rad: float = 0.05
    #: Speeds above (limit − margin) are damped; above stop_fraction·limit the robot stops.
    velocity_margin_rad_per_s: float = 0.5
    velocity_damping_nm_s_per_rad: float = 10.0
    velocity_stop_fraction: float = 0.95
    #: Commanded torques are clipped to this fraction of the Panda's limits.
    torque_fraction: float = 0.95
    workspace: WorkspaceBox = field(default_factory=WorkspaceBox)
    workspace_margin_m: float = 0.02
    workspace_stiffness_n_per_m: float = 1000.0
    workspace_damping_n_s_per_m: float = 60.0
    workspace_stop_m: float = 0.02
    #: Contact force [N] (F/T, bias removed) above which the robot stops. The force is first
    #: low-pass filtered with ``force_filter_s``: what the limit guards against is a sustained
    #: push; an impact on a metal stop peaks far higher for a few milliseconds.
    max_force_n: float = 40.0
    force_filter_s: float = 0.03
    force_debounce_samples: int = 3
    #: Largest twist a client may command [m/s], [rad/s]; faster ones are rejected.
    max_linear_speed_m_per_s: float = 0.5
    max_angular_speed_rad_per_s: float = 1.5

    def __post_init__(self) -> None:
        for name in (
            "joint_margin_rad",
            "joint_stiffness_nm_per_rad",
            "joint_damping_nm_s_per_rad",
            "joint_stop_margin_rad",
            "velocity_margin_rad_per_s",
            "velocity_damping_nm_s_per_rad",
            "workspace_margin_m",
            "workspace_stiffness_n_per_m",
            "workspace_damping_n_s_per_m",
            "workspace_stop_m",
            "max_force_n",
            "force_filter_s",
            "max_linear_speed_m_per_s",
            "max_angular_speed_rad_per_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"safety.{name}: {value} is not a finite, non-negative number")
        if self.joint_stop_margin_rad >= self.joint_margin_rad:
            raise ValueError("safety: joint_stop_margin_rad must be inside joint_margin_rad")
        if not 0.0 < self.velocity_stop_fraction <= 1.0:
            raise ValueError("safety.velocity_stop_fraction: must be in (0, 1]")
        if not 0.0 < self.torque_fraction <= 1.0:
            raise ValueError("safety.torque_fraction: must be in (0, 1]")
        if self.force_filter_s <= 0.0:
            raise ValueError("safety.force_filter_s: must be positive")
        if self.force_debounce_samples < 1:
            raise ValueError("safety.force_debounce_samples: must be at least 1")

    def as_dict(self) -> dict[str, object]:
        return {
            "joint_margin_rad": self.joint_margin_rad,
            "joint_stop_margin_rad": self.joint_stop_margin_rad,
            "velocity_stop_fraction": self.velocity_stop_fraction,
            "torque_fraction": self.torque_fraction,
            "workspace": self.workspace.as_dict(),
            "workspace_margin_m": self.workspace_margin_m,
            "workspace_stop_m": self.workspace_stop_m,
            "max_force_n": self.max_force_n,
            "max_linear_speed_m_per_s": self.max_linear_speed_m_per_s,
            "max_angular_speed_rad_per_s": self.max_angular_speed_rad_per_s,
        }


@dataclass(frozen=True)
class Violation:
    """A stop: which condition, how bad (in its unit), and details for the event."""

    condition: str
    severity: float
    message: str
    details: dict[str, object]


#: How much worse [condition unit] a tripped condition must get to trip again, and how far
#: below zero its severity must fall to clear.
RETRIP_STEP = {JOINT_POSITION: 0.01, JOINT_VELOCITY: 0.05, WORKSPACE: 0.005, CONTACT_FORCE: 5.0}
CLEAR_HYSTERESIS = {JOINT_POSITION: 0.01, JOINT_VELOCITY: 0.1, WORKSPACE: 0.005, CONTACT_FORCE: 8.0}


class SafetyMonitor:
    """The per-tick safety layer. ``shape`` and ``assess`` allocate a few small arrays only."""

    def __init__(self, config: SafetyConfig | None = None) -> None:
        self.config = c = config or SafetyConfig()
        lim = c.limits
        self._q_lo_soft = lim.q_min_rad + c.joint_margin_rad
        self._q_hi_soft = lim.q_max_rad - c.joint_margin_rad
        self._q_lo_stop = lim.q_min_rad + c.joint_stop_margin_rad
        self._q_hi_stop = lim.q_max_rad - c.joint_stop_margin_rad
        self._dq_soft = np.maximum(lim.dq_max_rad_per_s - c.velocity_margin_rad_per_s, 0.0)
        self._dq_stop = lim.dq_max_rad_per_s * c.velocity_stop_fraction
        box = c.workspace
        self._box_lo = np.asarray(box.lower_m, dtype=np.float64)
        self._box_hi = np.asarray(box.upper_m, dtype=np.float64)
        self._box_lo_soft = self._box_lo + c.workspace_margin_m
        self._box_hi_soft = self._box_hi - c.workspace_margin_m
        self._tau_max = lim.tau_max_nm * c.torque_fraction
        self._severity = np.zeros(4)
        self._worst = np.zeros(3, dtype=np.int64)
        self._tripped: dict[str, float] = {}
        self._force_over = 0

    @property
    def tripped(self) -> tuple[str, ...]:
        """Conditions that tripped and have not cleared (published in the state's errors)."""
        return tuple(self._tripped)

    def reset(self) -> None:
        """Forget tripped conditions (after the world changed under the loop)."""
        self._tripped.clear()
        self._force_over = 0

    def shape(
        self,
        tau_nm: NDArray[np.float64],
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        jacobian: NDArray[np.float64],
        position_m: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``tau_nm`` (7,) plus the push-back torques, clipped to the torque limits. A
        non-finite input torque is replaced by the push-back alone (the caller reports it)."""
        c = self.config
        return _shape(  # type: ignore[no-any-return]
            tau_nm,
            q,
            dq,
            jacobian,
            position_m,
            self._q_lo_soft,
            self._q_hi_soft,
            c.joint_stiffness_nm_per_rad,
            c.joint_damping_nm_s_per_rad,
            self._dq_soft,
            c.velocity_damping_nm_s_per_rad,
            self._box_lo_soft,
            self._box_hi_soft,
            c.workspace_stiffness_n_per_m,
            c.workspace_damping_n_s_per_m,
            self._tau_max,
        )

    def assess(
        self,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        position_m: NDArray[np.float64],
        force_n: float,
    ) -> Violation | None:
        """Check the stop conditions at one tick; return a newly tripped one, or None.
        ``force_n`` is the contact force magnitude (NaN when no F/T sample is available)."""
        sev, worst = self._severity, self._worst
        past = _severities(
            q,
            dq,
            position_m,
            self._q_lo_stop,
            self._q_hi_stop,
            self._dq_stop,
            self._box_lo,
            self._box_hi,
            self.config.workspace_stop_m,
            sev,
            worst,
        )
        if math.isfinite(force_n):
            over = force_n - self.config.max_force_n
            self._force_over = self._force_over + 1 if over > 0.0 else 0
            debounced = self._force_over >= self.config.force_debounce_samples
            force = over if debounced else min(over, 0.0)
        else:
            self._force_over = 0
            force = -math.inf
        sev[3] = force
        if past <= 0.0 and force <= 0.0 and not self._tripped:
            return None  # the common case, without the loop below (1 µs of each tick)
        found: Violation | None = None
        for i, name in enumerate(CONDITIONS):
            s = float(sev[i])
            latched = self._tripped.get(name)
            if latched is not None:
                if s < -CLEAR_HYSTERESIS[name]:
                    del self._tripped[name]
                elif s > latched + RETRIP_STEP[name]:
                    self._tripped[name] = s
                    found = found or self._violation(name, s, q, dq, position_m, force_n)
                continue
            if s > 0.0:
                self._tripped[name] = s
                found = found or self._violation(name, s, q, dq, position_m, force_n)
        return found

    def _violation(
        self,
        name: str,
        severity: float,
        q: NDArray[np.float64],
        dq: NDArray[np.float64],
        position_m: NDArray[np.float64],
        force_n: float,
    ) -> Violation:
        lim = self.config.limits
        if name == JOINT_POSITION:
            j = int(self._worst[0])
            return Violation(
                name,
                severity,
                f"joint {j + 1} at {q[j]:.3f} rad is within "
                f"{self.config.joint_stop_margin_rad} rad of its limit",
                {
                    "joint": j + 1,
                    "q_rad": float(q[j]),
                    "limits_rad": [float(lim.q_min_rad[j]), float(lim.q_max_rad[j])],
                },
            )
        if name == JOINT_VELOCITY:
            j = int(self._worst[1])
            return Violation(
                name,
                severity,
                f"joint {j + 1} at {dq[j]:.3f} rad/s exceeds "
                f"{self.config.velocity_stop_fraction:.0%} of its limit",
                {
                    "joint": j + 1,
                    "dq_rad_per_s": float(dq[j]),
                    "limit": float(lim.dq_max_rad_per_s[j]),
                },
            )
        if name == WORKSPACE:
            return Violation(
                name,
                severity,
                f"end effector {severity + self.config.workspace_stop_m:.3f} m outside the "
                "workspace box",
                {"position_m": position_m.tolist(), **self.config.workspace.as_dict()},
            )
        return Violation(
            name,
            severity,
            f"contact force {force_n:.1f} N exceeds {self.config.max_force_n:g} N",
            {"force_n": force_n, "max_force_n": self.config.max_force_n},
        )


@njit(cache=True)
def _shape(
    tau,
    q,
    dq,
    jacobian,
    position,
    q_lo_soft,
    q_hi_soft,
    k_q,
    d_q,
    dq_soft,
    d_dq,
    box_lo_soft,
    box_hi_soft,
    k_x,
    d_x,
    tau_max,
):
    out = np.empty(7)
    for i in range(7):
        out[i] = tau[i] if np.isfinite(tau[i]) else 0.0
        if q[i] > q_hi_soft[i]:
            out[i] -= k_q * (q[i] - q_hi_soft[i]) + (d_q * dq[i] if dq[i] > 0.0 else 0.0)
        elif q[i] < q_lo_soft[i]:
            out[i] += k_q * (q_lo_soft[i] - q[i]) - (d_q * dq[i] if dq[i] < 0.0 else 0.0)
        excess = abs(dq[i]) - dq_soft[i]
        if excess > 0.0:
            out[i] -= d_dq * excess * (1.0 if dq[i] > 0.0 else -1.0)
    force = np.zeros(3)
    pushing = False
    for a in range(3):
        v = 0.0
        for i in range(7):
            v += jacobian[a, i] * dq[i]
        if position[a] > box_hi_soft[a]:
            force[a] = -k_x * (position[a] - box_hi_soft[a]) - (d_x * v if v > 0.0 else 0.0)
            pushing = True
        elif position[a] < box_lo_soft[a]:
            force[a] = k_x * (box_lo_soft[a] - position[a]) - (d_x * v if v < 0.0 else 0.0)
            pushing = True
    if pushing:
        for i in range(7):
            out[i] += (
                jacobian[0, i] * force[0] + jacobian[1, i] * force[1] + jacobian[2, i] * force[2]
            )
    for i in range(7):
        out[i] = min(max(out[i], -tau_max[i]), tau_max[i])
    return out


@njit(cache=True)
def _severities(
    q, dq, position, q_lo_stop, q_hi_stop, dq_stop, box_lo, box_hi, box_stop, sev, worst
):
    """Fill ``sev`` (4,) with how far past each stop line the state is (> 0 means past it; the
    force entry is left to the caller) and ``worst`` with the worst joint indices; return
    the largest of the three."""
    sev[0] = -np.inf
    sev[1] = -np.inf
    for i in range(7):
        p = max(q[i] - q_hi_stop[i], q_lo_stop[i] - q[i])
        if p > sev[0]:
            sev[0] = p
            worst[0] = i
        v = abs(dq[i]) - dq_stop[i]
        if v > sev[1]:
            sev[1] = v
            worst[1] = i
    outside = 0.0
    for a in range(3):
        gap = max(box_lo[a] - position[a], position[a] - box_hi[a], 0.0)
        outside += gap * gap
    sev[2] = np.sqrt(outside) - box_stop
    return max(sev[0], sev[1], sev[2])
