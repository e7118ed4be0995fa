"""Judging one hypothesis test (augmentation paper Sec. III-C): pure geometry, no robot.

A test runs the ECE (m̂ₖ, f̂ₕ) from the segment's start. It is discarded if the end effector
deviates more than δ = 10 mm from the demonstrated sub-trajectory Dₖ (f̂ₕ conflicts with the
motion), or if a contact event fires before Dₖ's end pₑ is reached; otherwise it is valid.

**Reference.** Dₖ as a polyline of the demonstration's resampled points, from where the
test actually starts: segment k+1 starts where segment k's chosen run left the mechanism,
which may be some millimetres off the demonstration, and that offset is not the
hypothesis's doing. Two tracks, the nearer of which counts: Dₖ *joined* to the start (the
start, then Dₖ from its point nearest the start on), for a constraint that brings the hand
back onto the demonstrated path (a breaking event moved it 10 mm along f̂ past pₑ, and the
slot it slides in next is where it was); and, where the start lies more than ε to the side
of Dₖ, Dₖ *carried* across to the start (translated by the offset across Dₖ's chord), for a
constraint that moves the hand parallel to it (a drawer's lever let go at
30° where the demonstrator pushed it to 42°: the drawer is pulled along the same line,
15 mm from the demonstrated one).

**Deviation** of a position x: its distance from the reference, except near pₑ, where the
event happens: a breaking event needs ``breaking_distance_m`` (10 mm) of motion along f̂
past pₑ to fire, in a direction the demonstration did not take in this segment. So the
deviation is min(dist(x, Dₖ), max(0, |x − pₑ| − breaking distance)).

**Onset of the event.** A breaking event fires after the 10 mm of motion that revealed it;
it happened where that motion began: the last position at least the breaking distance from
where the event fired. A making event (no motion for 30 trials) happened where it fired.
The deviation counts up to the onset; what follows is the event's own motion.

**Early event tolerance ε = 5 mm.** An event is early if its onset lies more than ε short
of pₑ, measured along the reference. ε covers what moves the place of the same contact
change between the demonstration and the test, all of a few millimetres: the segmentation
places pₑ to within its 1 mm resampling and the 6 mm tangent chord; a slot a few mm wider
than the pin (3 mm on latch lock 1) opens a passage up to that much before the demonstrator
passed it; and a making event stops where the ECE's 20 N press leaves the compliant grasp
and contacts, not where the demonstrator's press did. ε stays half of δ and well short of
the shortest segment (10 mm).

**Taking up the next motion.** A demonstrator may pass the place where the next motion
becomes possible and come back to it (the sim's expert lifts the pin past the slot, then
lowers it back and slides in), so Dₖ can end some mm beyond the contact change, and a slot
wider than the pin lets the ECE enter it at the other face than the demonstrator did. So a
breaking event is not early if it began within δ of pₑ (no farther than such a correction
reaches: a longer one would be a segment of its own) and its motion brought the hand onto
the next sub-trajectory Dₖ₊₁ (where it fired is within ε of Dₖ₊₁'s first 2δ: the
correction and the breaking distance): the mechanism gave way where, and in the direction
that, the demonstration went next.

**Giving way before the demonstrator took it.** A demonstration shows where the demonstrator
took up the next motion, not where it first became possible: a lever pushed on past the
angle at which its latch clears (the expert turns a drawer's handle 12° past it) shows
nothing of that angle. So a breaking event whose own motion runs along the next segment's
direction (within ``NEXT_ANGLE_DEG`` of Dₖ₊₁'s first 2δ) is not early either: the ECE found
the contact change the demonstration exploited next, where the mechanism first allowed it.
The ECE keeps moving along its m̂ while the mechanism gives way, so the event's motion mixes
the two; where Dₖ₊₁ turns away from the test's own motion before the onset, only what the
event added across that motion is compared with Dₖ₊₁'s direction.
Its deviation up to the onset is still held to δ (docs/augmentation.md, "Early events").

**Reaching pₑ.** Whether a test got to pₑ (the nearest point of some position lies within ε
of Dₖ's end, along it) is reported with the verdict; ``search`` uses it for a segment that
no test found a contact change in.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

from controller.ece.execution import EceGains

#: δ: the largest deviation from the demonstrated sub-trajectory a valid test may show [m].
DEVIATION_LIMIT_M = 0.010
#: ε: an event whose onset is within this of pₑ (along Dₖ) is not early [m].
EVENT_TOLERANCE_M = 0.005
#: A breaking event whose motion lies within this of the next segment's direction [deg]
#: took up the next demonstrated motion (the module docstring, "Giving way ...").
NEXT_ANGLE_DEG = 25.0
#: A breaking event's own motion along f̂ [m] (the ECE's breaking distance).
BREAKING_DISTANCE_M = EceGains().breaking_distance_m


class Verdict(StrEnum):
    VALID = "valid"
    DEVIATED = "deviated"
    EARLY_EVENT = "early_event"
    NO_EVENT = "no_event"  # the ECE ended without a contact event (its timeout, an abort)
    SAFETY_STOP = "safety_stop"


@dataclass(frozen=True)
class Judgement:
    """How a test went.

    Attributes:
        verdict: The outcome.
        deviation_m: The largest deviation up to the event's onset [m].
        event: ``breaking``, ``making`` or "" (none).
        event_at_m: How far along the reference the event's onset lies [m] (NaN: no event).
        length_m: The reference's length, start to pₑ [m].
        detail: One line for people ("deviated by 12.3 mm").
        reached_end: Whether some position got to within ε of pₑ along the reference.
    """

    verdict: Verdict
    deviation_m: float
    event: str
    event_at_m: float
    length_m: float
    detail: str
    reached_end: bool = False

    @property
    def valid(self) -> bool:
        return self.verdict is Verdict.VALID


class Polyline:
    """Points (n, 3) [m], n ≥ 2, joined by straight pieces."""

    def __init__(self, points: NDArray[np.float64]) -> None:
        self.points = points
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        self._starts = points[:-1]
        self._deltas = np.diff(points, axis=0)
        self._lengths_sq = np.maximum(steps**2, 1e-18)
        self._cumulative = np.concatenate([[0.0], np.cumsum(steps)])

    @property
    def length_m(self) -> float:
        return float(self._cumulative[-1])

    def closest(self, x: NDArray[np.float64]) -> tuple[float, float]:
        """(distance [m] of ``x`` (3,) from the polyline, arc length [m] of its nearest point)."""
        t = np.clip(np.einsum("ij,ij->i", x - self._starts, self._deltas) / self._lengths_sq, 0, 1)
        nearest = self._starts + t[:, None] * self._deltas
        distances = np.linalg.norm(nearest - x, axis=1)
        i = int(np.argmin(distances))
        return float(distances[i]), float(self._cumulative[i] + t[i] * np.sqrt(self._lengths_sq[i]))

    def head(self, length_m: float) -> Polyline:
        """Its first ``length_m`` (at least its first piece)."""
        last = int(np.searchsorted(self._cumulative, length_m)) + 1
        return Polyline(self.points[: max(2, min(last, len(self.points)))])


class _Track:
    """Dₖ (and the head of Dₖ₊₁) as one polyline a test may follow."""

    def __init__(self, path: Polyline, next_head: Polyline | None) -> None:
        self.path = path
        self.end = path.points[-1]
        self.next_head = next_head

    def nearest(self, x: NDArray[np.float64]) -> tuple[float, float]:
        distance, arc = self.path.closest(x)
        return distance, self.path.length_m - arc


class Reference:
    """The demonstrated sub-trajectory Dₖ from where a test starts.

    A test that starts off Dₖ is held to the nearer of two tracks (the module docstring,
    "Reference"): Dₖ joined to the start, for a mechanism whose constraint brings the hand
    back onto the demonstrated path, and Dₖ carried to the start, for one that moves the
    hand parallel to it (a drawer pulled from a lever turned less far than the
    demonstrator's).

    Args:
        demonstrated: Dₖ's points (m, 3) [m], from pₛ to pₑ.
        start: Where the test starts (3,) [m].
        following: Dₖ₊₁'s points (l, 3) [m], if there is a next segment.
    """

    def __init__(
        self,
        demonstrated: NDArray[np.float64],
        start: NDArray[np.float64],
        following: NDArray[np.float64] | None = None,
    ) -> None:
        demonstrated = np.asarray(demonstrated, dtype=np.float64)
        start = np.asarray(start, dtype=np.float64)
        nearest = int(np.argmin(np.linalg.norm(demonstrated - start, axis=1)))
        nearest = min(nearest, len(demonstrated) - 2)  # keep at least Dₖ's last stretch
        head = None
        if following is not None and len(following) >= 2:
            head = Polyline(np.asarray(following, dtype=np.float64)).head(2 * DEVIATION_LIMIT_M)
        joined = _Track(Polyline(np.vstack([start, demonstrated[nearest:]])), head)
        self._tracks = [joined]
        # Carried across Dₖ only: an offset along it is where along Dₖ the test starts.
        chord = demonstrated[-1] - demonstrated[0]
        chord /= max(float(np.linalg.norm(chord)), 1e-12)
        offset = start - demonstrated[0]
        offset -= (offset @ chord) * chord
        if float(np.linalg.norm(offset)) > EVENT_TOLERANCE_M:
            carried_head = None if head is None else Polyline(head.points + offset)
            self._tracks.append(_Track(Polyline(demonstrated + offset), carried_head))
        self.path = joined.path
        self.next_head = head

    @property
    def length_m(self) -> float:
        return self.path.length_m

    def nearest(self, x: NDArray[np.float64]) -> tuple[float, float]:
        """(distance [m] of ``x`` (3,) from the nearer track, how far [m] its nearest point
        lies short of that track's pₑ)."""
        return min(track.nearest(x) for track in self._tracks)

    def takes_up_next(
        self, onset: NDArray[np.float64], fired: NDArray[np.float64], tolerance_m: float
    ) -> bool:
        """Whether a breaking event that began at ``onset`` (3,) and fired at ``fired`` (3,)
        [m] took up the next demonstrated motion (see the module docstring)."""
        return any(
            track.next_head is not None
            and float(np.linalg.norm(onset - track.end)) <= DEVIATION_LIMIT_M
            and track.next_head.closest(fired)[0] <= tolerance_m
            for track in self._tracks
        )

    def breaks_along_next(self, positions: NDArray[np.float64], onset: int) -> bool:
        """Whether a breaking event's motion, from ``positions[onset]`` to the last of the
        positions (n, 3) [m], runs along the next segment's direction (the module
        docstring, "Giving way ..."). The test's own motion just before the onset goes on
        while the mechanism gives way, so where the next direction differs from it, only
        what the event added across it is compared."""
        if self.next_head is None:
            return False
        head = self.next_head.points
        ahead = head[-1] - head[0]
        moved = positions[-1] - positions[onset]
        before = np.flatnonzero(
            np.linalg.norm(positions[: onset + 1] - positions[onset], axis=1)
            >= BREAKING_DISTANCE_M / 2
        )
        if before.size:
            own = positions[onset] - positions[before[-1]]
            own /= np.linalg.norm(own)
            across = ahead - (ahead @ own) * own
            if float(np.linalg.norm(across)) >= np.sin(np.deg2rad(NEXT_ANGLE_DEG)) * float(
                np.linalg.norm(ahead)
            ):
                ahead, moved = across, moved - (moved @ own) * own
        norms = float(np.linalg.norm(ahead)) * float(np.linalg.norm(moved))
        if norms < 1e-12:
            return False
        return bool(float(ahead @ moved) / norms >= np.cos(np.deg2rad(NEXT_ANGLE_DEG)))

    def deviation(self, x: NDArray[np.float64]) -> float:
        """Distance [m] of ``x`` from the reference, with the event's room around pₑ."""
        return min(
            min(
                track.nearest(x)[0],
                max(0.0, float(np.linalg.norm(x - track.end)) - BREAKING_DISTANCE_M),
            )
            for track in self._tracks
        )


def event_onset(positions: NDArray[np.float64], event: str) -> int:
    """Index of the position where the run's ``event`` happened (positions (n, 3), the last
    one where it fired): for ``breaking``, the last position at least the breaking distance
    from the end; otherwise the end."""
    last = len(positions) - 1
    if event != "breaking" or last < 0:
        return last
    far = np.flatnonzero(np.linalg.norm(positions - positions[-1], axis=1) >= BREAKING_DISTANCE_M)
    return int(far[-1]) if far.size else 0


def judge(
    reference: Reference,
    positions: NDArray[np.float64],
    event: str,
    safety_stop: str = "",
    deviation_limit_m: float = DEVIATION_LIMIT_M,
    event_tolerance_m: float = EVENT_TOLERANCE_M,
) -> Judgement:
    """Judge a test from the end-effector positions (n, 3) [m] it went through and the
    contact event that ended it (``breaking``, ``making``, or "" if none did);
    ``safety_stop`` is the daemon's reason if a safety stop ended it."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    length = reference.length_m
    reached = any(reference.nearest(x)[1] <= event_tolerance_m for x in positions)
    if safety_stop:
        return Judgement(Verdict.SAFETY_STOP, np.nan, event, np.nan, length, safety_stop, reached)
    if len(positions) == 0:
        return Judgement(Verdict.NO_EVENT, np.nan, event, np.nan, length, "no states recorded")
    onset = event_onset(positions, event) if event else len(positions) - 1
    deviation = max(reference.deviation(x) for x in positions[: onset + 1])
    if deviation > deviation_limit_m:
        detail = f"deviated by {deviation * 1e3:.1f} mm"
        return Judgement(Verdict.DEVIATED, deviation, event, np.nan, length, detail, reached)
    if not event:
        detail = "no contact event"
        return Judgement(Verdict.NO_EVENT, deviation, "", np.nan, length, detail, reached)
    short_of_end = reference.nearest(positions[onset])[1]
    at = max(0.0, length - short_of_end)
    next_motion = event == "breaking" and (
        reference.takes_up_next(positions[onset], positions[-1], event_tolerance_m)
        or reference.breaks_along_next(positions, onset)
    )
    if short_of_end > event_tolerance_m and not next_motion:
        detail = f"early {event} event at {at * 1e3:.0f} of {length * 1e3:.0f} mm"
        return Judgement(Verdict.EARLY_EVENT, deviation, event, at, length, detail, reached)
    detail = (
        f"{event} at {at * 1e3:.0f} of {length * 1e3:.0f} mm, deviation {deviation * 1e3:.1f} mm"
    )
    return Judgement(Verdict.VALID, deviation, event, at, length, detail, reached)
