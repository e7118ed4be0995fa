"""The augmentation report: for each segment, each hypothesis with its outcome and the robot
time it took, the force chosen, and how often the world had to be reset.

Outcomes are ``valid``, ``deviated`` (by X mm), ``early_event`` (at Y of L mm along the
segment), ``no_event``, ``safety_stop``, and for hypotheses that were not run ``duplicate``
(of an earlier, discarded one) and ``not_tested`` (a valid one came first). Robot time is
the daemon's device clock [s]: the test itself, and the return to the segment's start that
followed a discarded one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray


def _vector(values: NDArray[np.float64]) -> list[float]:
    return [round(float(v), 4) for v in values]


def _number(value: float, digits: int = 4) -> float | None:
    return None if value is None or not math.isfinite(value) else round(float(value), digits)


@dataclass
class HypothesisOutcome:
    """One hypothesis of one segment.

    Attributes:
        key, label: Which hypothesis (``next_motion``, "m̂ₖ₊₁", ...).
        force: Its force direction (3,), unit or zero.
        outcome: See the module docstring.
        detail: One line for people.
        deviation_m: The largest deviation from the sub-trajectory up to the event [m].
        event: The contact event that ended the test ("" if none).
        event_at_m: Where along the segment the event began [m].
        test_robot_s: Robot time of the test [s].
        return_robot_s: Robot time of bringing the mechanism back afterwards [s].
        reset: Whether that needed a reset of the world.
        reached_end: Whether the test got to pₑ (``criteria.Judgement.reached_end``).
    """

    key: str
    label: str
    force: NDArray[np.float64]
    outcome: str = "not_tested"
    detail: str = ""
    deviation_m: float = math.nan
    event: str = ""
    event_at_m: float = math.nan
    test_robot_s: float = 0.0
    return_robot_s: float = 0.0
    reset: bool = False
    reached_end: bool = False

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "label": self.label,
            "force": _vector(self.force),
            "outcome": self.outcome,
            "detail": self.detail,
            "deviation_mm": _number(self.deviation_m * 1e3, 2),
            "event": self.event,
            "event_at_mm": _number(self.event_at_m * 1e3, 1),
            "robot_time_s": {
                "test": round(self.test_robot_s, 3),
                "return": round(self.return_robot_s, 3),
            },
            "reset": self.reset,
        }


@dataclass
class SegmentOutcome:
    """One segment: its demonstrated span and directions, its hypotheses, the choice.

    Attributes:
        index: 1-based.
        start_s, end_s: Its span in the demonstration [s from the first sample].
        length_m: Path length of the demonstrated sub-trajectory [m].
        motion: m̂ (3,) (v₁ of its SVD); lowest: v₃ (3,); singular_values_m: (3,) [m].
        hypotheses: In the order tested.
        chosen: The key of the chosen hypothesis; force: its f̂ (3,); end: the contact
            event that ends the ECE (what ended the chosen test), or ``travel`` (a fallback
            of a segment that no test found a contact change in, ``search``).
        travel_m: How far along m̂ a ``travel`` ECE goes [m] (0 otherwise).
        fallback: True when no hypothesis was valid and f̂ = 0 was taken as the default.
        advance_robot_s: Robot time of replaying the demonstration to the segment's end
            after a fallback [s].
    """

    index: int
    start_s: float
    end_s: float
    length_m: float
    motion: NDArray[np.float64]
    lowest: NDArray[np.float64]
    singular_values_m: NDArray[np.float64]
    hypotheses: list[HypothesisOutcome] = field(default_factory=list)
    chosen: str = "zero"
    force: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    end: str = "making"
    travel_m: float = 0.0
    fallback: bool = False
    advance_robot_s: float = 0.0

    @property
    def chosen_label(self) -> str:
        return next((h.label for h in self.hypotheses if h.key == self.chosen), self.chosen)

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "start_s": round(self.start_s, 3),
            "end_s": round(self.end_s, 3),
            "length_mm": round(self.length_m * 1e3, 1),
            "motion": _vector(self.motion),
            "lowest": _vector(self.lowest),
            "singular_values_mm": [round(float(v) * 1e3, 2) for v in self.singular_values_m],
            "hypotheses": [h.to_json() for h in self.hypotheses],
            "chosen": self.chosen,
            "chosen_label": self.chosen_label,
            "force": _vector(self.force),
            "end": self.end,
            **({"travel_mm": round(self.travel_m * 1e3, 1)} if self.end == "travel" else {}),
            "fallback": self.fallback,
            "advance_robot_s": round(self.advance_robot_s, 3),
        }


@dataclass
class AugmentationReport:
    """The whole augmentation.

    Attributes:
        demo: The demonstration's path; source: what it says of itself (scene, teacher, seed).
        segments: In order.
        resets: Why each reset of the world was asked for.
        robot_time_s: Device time from the first command to the last [s].
        wall_time_s: Wall clock of the augmentation itself [s] (without starting a daemon).
    """

    demo: str
    source: dict[str, str]
    segments: list[SegmentOutcome]
    resets: list[str] = field(default_factory=list)
    robot_time_s: float = 0.0
    wall_time_s: float = 0.0

    @property
    def tests(self) -> int:
        """Hypotheses run on the robot."""
        return sum(
            h.outcome not in ("not_tested", "duplicate")
            for s in self.segments
            for h in s.hypotheses
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "demo": self.demo,
            "source": dict(self.source),
            "segments": [s.to_json() for s in self.segments],
            "chosen": [s.chosen_label for s in self.segments],
            "tests": self.tests,
            "resets": len(self.resets),
            "reset_reasons": list(self.resets),
            "robot_time_s": round(self.robot_time_s, 3),
            "wall_time_s": round(self.wall_time_s, 2),
        }

    def summary(self) -> dict[str, Any]:
        """What the policy file keeps of it."""
        return {
            "chosen": [s.chosen for s in self.segments],
            "tests": self.tests,
            "resets": len(self.resets),
            "robot_time_s": round(self.robot_time_s, 3),
        }

    def lines(self) -> list[str]:
        """A table for people."""
        out = []
        for seg in self.segments:
            m = ", ".join(f"{v:+.2f}" for v in seg.motion)
            span = f"{seg.start_s:.2f}-{seg.end_s:.2f} s, {seg.length_m * 1e3:.0f} mm"
            out.append(f"segment {seg.index}: m̂ = [{m}]  {span}")
            for h in seg.hypotheses:
                f = ", ".join(f"{v:+.2f}" for v in h.force)
                took = h.test_robot_s + h.return_robot_s
                time_text = f"{took:5.1f} s" if h.outcome not in ("not_tested", "duplicate") else ""
                reset = "  (reset)" if h.reset else ""
                mark = "*" if h.key == seg.chosen else " "
                head = f"  {mark} {h.label:<6} [{f}]  {h.outcome:<12} {time_text:>7}"
                out.append(f"{head}  {h.detail}{reset}")
            fallback = " (fallback: none valid)" if seg.fallback else ""
            ends = (
                f"ends after {seg.travel_m * 1e3:.0f} mm"
                if seg.end == "travel"
                else f"ends by {seg.end} contact"
            )
            out.append(f"    chosen f̂ = {seg.chosen_label}, {ends}{fallback}")
        out.append(
            f"{self.tests} tests, {len(self.resets)} resets, robot time {self.robot_time_s:.1f} s, "
            f"wall time {self.wall_time_s:.1f} s"
        )
        return out
