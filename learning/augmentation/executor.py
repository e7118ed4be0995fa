"""Testing hypotheses on the robot, and bringing the mechanism back between tests.

A test runs the ECE (m̂ₖ, f̂ₕ) as the daemon's ``ece`` skill from the segment's start, with
the policy's own gains, and is judged by ``criteria``. A watcher aborts it as soon as the
end effector is more than δ + ``ABORT_MARGIN_M`` from the sub-trajectory: it has failed by
then, and going on only drags the mechanism further off. The margin lets a breaking event,
whose own motion takes the hand up to 10 mm off the path, fire before the abort, so the
outcome says which criterion failed.

Between tests nothing is reset and nothing is read from the simulator: the hand keeps the
knob and retraces the path it just took backward, under a compliant impedance, and the
mechanism follows it back (a valid or nearly valid test ran within δ of the
demonstration, so this is the demonstrated path backward; a test that strayed came by a
way the mechanism took, and that way leads back). Where the hand does not get back within
``return_tolerance_m`` of the start, the mechanism did not follow (a safety stop, a way
that does not reverse), so the executor asks for a reset (``reset_world``: on a real robot
the operator restores the mechanism, in sim the scene is reset) and replays the way from
the demonstration's start to the segment's start: the chosen tests of the earlier segments.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from controller.ece.execution import EceGains
from controller.ece.pfo import PfoConfig
from controller.streams import RobotState
from learning.augmentation.criteria import (
    DEVIATION_LIMIT_M,
    EVENT_TOLERANCE_M,
    Judgement,
    Reference,
    judge,
)
from learning.augmentation.hypotheses import Hypothesis
from learning.augmentation.robot import DaemonClient, SkillRun, follow_path, new_id, run_watched

#: Asked for when the mechanism cannot be brought back by the hand; given the reason.
ResetWorld = Callable[[str], None]

#: How far past δ a test may stray before it is aborted [m] (the module docstring says why).
ABORT_MARGIN_M = 0.005


class AugmentationError(RuntimeError):
    """The world could not be brought to where augmentation needs it."""


@dataclass(frozen=True)
class AugmentationConfig:
    """Attributes:
    deviation_limit_m: δ, the paper's 10 mm.
    event_tolerance_m: ε (``criteria`` says why 5 mm).
    test_timeout_s: An ECE under test that has not ended by a contact event after this much
        robot time [s] ends without one (a making event takes 3 s of standing still; a
        segment of the latch lock takes the ECE about a second to cover).
    return_tolerance_m: A return within this of the segment's start [m] counts as there (the
        reference joins the start to Dₖ, so a few mm do not bias the next test).
    start_tolerance_m: The hand must be this close to the demonstration's start [m].
    gains, pfo: The ECE's parameters, the same as the policy's.
    seed: PFO seeds of the tests derive from it.
    """

    deviation_limit_m: float = DEVIATION_LIMIT_M
    event_tolerance_m: float = EVENT_TOLERANCE_M
    test_timeout_s: float = 15.0
    return_tolerance_m: float = 0.005
    start_tolerance_m: float = 0.005
    gains: EceGains = field(default_factory=EceGains)
    pfo: PfoConfig = field(default_factory=PfoConfig)
    seed: int = 0


def ece_test_skill(
    skill_id: str,
    motion: NDArray[np.float64],
    force: NDArray[np.float64],
    config: AugmentationConfig,
    seed: int,
) -> dict[str, object]:
    """The ``ece`` skill that tests ``force`` (3,) on a segment of motion (3,). A zero force
    can only end by making contact; any other may end by either event."""
    zero = not bool(np.any(force))
    gains = {**config.gains.to_json(), "ece_timeout_s": config.test_timeout_s}
    return {
        "type": "ece",
        "id": skill_id,
        "timeout_s": config.test_timeout_s + 5.0,
        "params": {
            "motion": [float(v) for v in motion],
            "force": [float(v) for v in force],
            "end": "making" if zero else "breaking",
            "gains": gains,
            "pfo": config.pfo.to_json(),
            "seed": int(seed),
        },
    }


@dataclass
class Return:
    """How the mechanism was brought back: robot time [s] and whether it took a reset."""

    robot_s: float = 0.0
    reset: bool = False


class Executor:
    """Runs tests through ``client`` and keeps the way from the demonstration's start to the
    current segment's start, to replay it after a reset.

    Args:
        client: The daemon's client (only its generic surface, ``robot.DaemonClient``).
        reset_world: Asked, with the reason, when the hand cannot bring the mechanism back.
        config: Parameters.
    """

    def __init__(
        self, client: DaemonClient, reset_world: ResetWorld, config: AugmentationConfig
    ) -> None:
        self.client = client
        self.reset_world = reset_world
        self.config = config
        #: Poses (n, 4, 4) from the demonstration's start to the current segment's start.
        self.way: list[NDArray[np.float64]] = []
        self.resets: list[str] = []
        self.robot_time_s = 0.0

    def pose(self) -> NDArray[np.float64]:
        return self.client.state(timeout_s=5.0).ee_pose

    def _distance_to(self, target: NDArray[np.float64]) -> float:
        return float(np.linalg.norm(self.pose()[:3, 3] - target))

    def _count(self, run: SkillRun | None) -> float:
        took = 0.0 if run is None else run.robot_time_s
        self.robot_time_s += took
        return took

    # -- the start --------------------------------------------------------------------------
    def ensure_at_start(self, start: NDArray[np.float64]) -> None:
        """Make sure the hand is where the demonstration started (3,) [m], asking once for a
        reset if it is not. Raises AugmentationError if it still is not."""
        tolerance = self.config.start_tolerance_m
        distance = self._distance_to(start)
        if distance <= tolerance:
            return
        self._reset(f"the hand is {distance * 1e3:.0f} mm from where the demonstration started")
        distance = self._distance_to(start)
        if distance > tolerance:
            raise AugmentationError(
                f"the hand is {distance * 1e3:.0f} mm from where the demonstration started "
                f"(at most {tolerance * 1e3:.0f} mm): put it on the knob there, or record the "
                "demonstration on this rig"
            )

    def _reset(self, reason: str) -> None:
        self.resets.append(reason)
        self.reset_world(reason)

    # -- tests ------------------------------------------------------------------------------
    def test(
        self,
        segment: int,
        motion: NDArray[np.float64],
        hypothesis: Hypothesis,
        reference: Reference,
        seed: int,
    ) -> tuple[Judgement, SkillRun]:
        """Run the ECE (``motion``, the hypothesis's force) from here and judge it against
        ``reference``. ``segment`` (1-based) names the skill."""
        config = self.config
        limit = config.deviation_limit_m + ABORT_MARGIN_M

        def watch(state: RobotState) -> str:
            deviation = reference.deviation(state.position_m)
            return f"{deviation * 1e3:.0f} mm off the sub-trajectory" if deviation > limit else ""

        skill_id = new_id(f"aug-s{segment}-{hypothesis.key}")
        spec = ece_test_skill(skill_id, motion, hypothesis.force, config, seed)
        run = run_watched(self.client, spec, watch, timeout_s=4.0 * config.test_timeout_s + 30.0)
        self._count(run)
        judgement = judge(
            reference,
            run.positions,
            run.contact_event,
            run.safety_stop,
            config.deviation_limit_m,
            config.event_tolerance_m,
        )
        return judgement, run

    # -- getting back -----------------------------------------------------------------------
    def bring_back(self, run: SkillRun, start_pose: NDArray[np.float64], segment: int) -> Return:
        """Bring the mechanism back to a test's start pose (4, 4): retrace the test's path
        backward; failing that, a reset and the way replayed."""
        out = Return()
        target = start_pose[:3, 3]
        back = np.concatenate([run.poses[::-1], start_pose[None]])
        retrace = follow_path(self.client, back[:, :3, 3], back[:, :3, :3], f"aug-s{segment}-back")
        out.robot_s += self._count(retrace)
        distance = self._distance_to(target)
        if distance <= self.config.return_tolerance_m:
            return out
        how = "" if retrace is None else f" ({retrace.result.status}: {retrace.result.message})"
        self._reset(
            f"segment {segment}: retracing left the hand {distance * 1e3:.0f} mm from the "
            f"segment's start{how}"
        )
        out.reset = True
        out.robot_s += self.replay_way(segment)
        distance = self._distance_to(target)
        if distance > self.config.return_tolerance_m:
            raise AugmentationError(
                f"segment {segment}: after a reset and replaying the way there, the hand is "
                f"{distance * 1e3:.0f} mm from the segment's start"
            )
        return out

    def replay_way(self, segment: int) -> float:
        """Follow the way from the demonstration's start to the current segment's start
        (after a reset); its robot time [s]."""
        if not self.way:
            return 0.0
        poses = np.concatenate(self.way)
        run = follow_path(self.client, poses[:, :3, 3], poses[:, :3, :3], f"aug-s{segment}-replay")
        return self._count(run)

    def advance(self, poses: NDArray[np.float64], segment: int) -> float:
        """Follow poses (n, 4, 4) forward (the demonstrated sub-trajectory after a fallback)
        and add them to the way; the robot time [s]."""
        run = follow_path(self.client, poses[:, :3, 3], poses[:, :3, :3], f"aug-s{segment}-ahead")
        self.way.append(poses)
        return self._count(run)
