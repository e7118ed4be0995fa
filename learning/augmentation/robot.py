"""The robot side of augmentation: skills run through the daemon's client, watched live.

Augmentation talks to the daemon only through the generic client: the state and event
streams, ``start_skill``/``skill_status``/``abort_skill`` and ``set_mode``. ``DaemonClient``
is that surface; ``controller.client.TetherClient`` has it, and a test can script it.

Two things run here:

- ``run_watched``: a skill (an ECE under test) while a watcher sees every state it
  produces and may abort it (a test that has clearly left the demonstrated path);
- ``follow_path``: timed poses tracked under a compliant Cartesian impedance
  (``track_trajectory``), to retrace a path backward with the knob in hand, so the mechanism
  follows the hand back, or to replay one forward after a reset.
"""

from __future__ import annotations

import contextlib
import itertools
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from controller.client import RequestRejectedError, SkillResult
from controller.streams import Event, RobotState

T_co = TypeVar("T_co", covariant=True)

#: Compliant tracking while retracing: stiff enough to drag the mechanism's friction along
#: within a few mm (2000 N/m: 5 mm per 10 N), soft enough that its constraints guide the
#: hand where the path and the mechanism disagree by a little (the oracle's gains).
FOLLOW_STIFFNESS_N_PER_M = 2000.0
#: The orientation follows the knob; the path's own orientations are tracked loosely.
FOLLOW_ROTATIONAL_STIFFNESS_NM_PER_RAD = 30.0
#: Speed along a followed path [m/s]: a demonstrator's pace, well under the ECE's v_d.
FOLLOW_SPEED_M_PER_S = 0.04
#: Points of a followed path are at least this far apart [m].
FOLLOW_STEP_M = 0.001
#: How long the end of a followed path is held before it is judged [s].
FOLLOW_HOLD_S = 0.4
#: States buffered per watched run (a 1 kHz daemon and a 30 s skill fit).
STATE_BUFFER = 40_000
#: How often the skill's status is polled in case its end event was lost [s].
STATUS_POLL_S = 0.5

_ids = itertools.count(1)


class Feed(Protocol[T_co]):
    """A stream of the daemon's messages (``controller.streams.Stream``)."""

    def drain(self) -> Sequence[T_co]: ...

    def close(self) -> None: ...


class DaemonClient(Protocol):
    """What augmentation uses of ``controller.client.TetherClient``."""

    def state(self, timeout_s: float = ...) -> RobotState: ...

    def subscribe_state(self, capacity: int = ...) -> Feed[RobotState]: ...

    def events(self, capacity: int = ...) -> Feed[Event]: ...

    def start_skill(self, spec: Mapping[str, Any]) -> str: ...

    def skill_status(self, skill_id: str | None = ...) -> SkillResult: ...

    def abort_skill(self, skill_id: str | None = ...) -> None: ...

    def set_mode(self, mode: str) -> str: ...


@dataclass
class SkillRun:
    """A skill run through the daemon and what the state stream showed of it.

    Attributes:
        result: How the daemon says it ended (device times [s]).
        times_s: Device time of each state while it ran (n,) [s].
        poses: End-effector poses (n, 4, 4) while it ran.
        aborted_for: Why the watcher aborted it ("" if it did not).
        safety_stop: The daemon's reason if a safety stop or reflex ended it.
    """

    result: SkillResult
    times_s: NDArray[np.float64]
    poses: NDArray[np.float64]
    aborted_for: str = ""
    safety_stop: str = ""

    @property
    def positions(self) -> NDArray[np.float64]:
        return self.poses[:, :3, 3]

    @property
    def robot_time_s(self) -> float:
        """Device time the skill ran [s]."""
        if self.result.ended_s is None:
            return float(self.times_s[-1] - self.times_s[0]) if len(self.times_s) > 1 else 0.0
        return max(0.0, self.result.ended_s - self.result.started_s)

    @property
    def contact_event(self) -> str:
        """The contact event that ended an ECE (``breaking``/``making``), "" if none did."""
        events = self.result.result.get("events") or []
        kind = str(events[-1].get("event", "")) if events else ""
        return kind if kind in ("breaking", "making") else ""


def new_id(prefix: str) -> str:
    """A skill id unique within this process (the daemon's pattern: [A-Za-z0-9_.:-])."""
    return f"{prefix}-{next(_ids)}"


def _safety_reason(result: SkillResult) -> str:
    message = result.message
    return message if message.startswith(("safety stop", "the arm stopped")) else ""


def run_watched(
    client: DaemonClient,
    spec: Mapping[str, Any],
    watch: Callable[[RobotState], str] | None = None,
    timeout_s: float = 60.0,
) -> SkillRun:
    """Run the skill ``spec`` (it must carry an ``id``) and wait for it to end. ``watch``
    sees each of its states and returns a reason to abort it ("" to go on). After
    ``timeout_s`` of wall clock the skill is aborted."""
    skill_id = str(spec["id"])
    states = client.subscribe_state(capacity=STATE_BUFFER)
    events = client.events()
    times: list[float] = []
    poses: list[NDArray[np.float64]] = []
    aborted_for = ""
    safety = ""

    def take_states() -> None:
        nonlocal aborted_for
        for state in states.drain():
            if state.active_skill != skill_id:
                continue
            times.append(state.time_s)
            poses.append(state.ee_pose)
            if watch is not None and not aborted_for:
                reason = watch(state)
                if reason:
                    aborted_for = reason
                    _abort(client, skill_id)

    running = False
    try:
        if client.state(timeout_s=5.0).mode == "stopped":
            client.set_mode("hold")  # a reflex stopped the arm: a mode request recovers it
        client.start_skill(spec)
        running = True
        deadline = time.monotonic() + timeout_s
        next_poll = time.monotonic() + STATUS_POLL_S
        while True:
            take_states()
            ended, stopped = _scan(events.drain(), skill_id)
            safety = safety or stopped
            if ended or time.monotonic() > next_poll:
                next_poll = time.monotonic() + STATUS_POLL_S
                result = client.skill_status(skill_id)
                if result.status != "running":
                    running = False
                    break
            if time.monotonic() > deadline and not aborted_for:
                aborted_for = f"no end within {timeout_s:g} s"
                _abort(client, skill_id)
            time.sleep(0.005)
        time.sleep(0.05)  # the last states travel apart from the end event
        take_states()
    finally:
        if running:  # interrupted (Ctrl-C, a lost link): leave nothing pressing on
            with contextlib.suppress(Exception):
                client.abort_skill(skill_id)
        states.close()
        events.close()
    return SkillRun(
        result,
        np.array(times, dtype=np.float64),
        np.array(poses, dtype=np.float64).reshape(-1, 4, 4),
        aborted_for,
        safety or _safety_reason(result),
    )


def _scan(events: Sequence[Event], skill_id: str) -> tuple[bool, str]:
    """(whether the skill's end is among ``events``, a safety stop's message that ended it)."""
    ended, safety = False, ""
    for event in events:
        if event.source == f"skill:{skill_id}" and event.kind in ("SKILL_DONE", "SKILL_FAILED"):
            ended = True
        elif event.kind == "SAFETY_STOP" and event.details.get("skill") == skill_id:
            safety = event.message
    return ended, safety


def _abort(client: DaemonClient, skill_id: str) -> None:
    try:
        client.abort_skill(skill_id)
    except RequestRejectedError:
        pass  # it ended meanwhile


def path_skill(
    skill_id: str,
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    speed_m_per_s: float = FOLLOW_SPEED_M_PER_S,
) -> dict[str, Any] | None:
    """A ``track_trajectory`` skill along positions (n, 3) [m] with orientations (n, 3, 3),
    at ``speed_m_per_s``, under compliant gains; None if the path is shorter than a step."""
    keep = [0]
    for i in range(1, len(positions)):
        if float(np.linalg.norm(positions[i] - positions[keep[-1]])) >= FOLLOW_STEP_M:
            keep.append(i)
    if len(keep) < 2:
        return None
    last = len(positions) - 1
    if keep[-1] != last:  # end exactly where asked
        far = float(np.linalg.norm(positions[last] - positions[keep[-1]])) > 1e-5
        keep[-1:] = [keep[-1], last] if far else [last]
    points = positions[keep]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    times = arc / speed_m_per_s
    quaternions = Rotation.from_matrix(rotations[keep]).as_quat()  # x, y, z, w
    duration = float(times[-1])
    return {
        "type": "track_trajectory",
        "id": skill_id,
        "timeout_s": duration + FOLLOW_HOLD_S + 20.0,
        "params": {
            "times_s": times.round(6).tolist(),
            "positions": points.round(6).tolist(),
            "quaternions": quaternions.round(8).tolist(),
            "hold_s": FOLLOW_HOLD_S,
            "max_start_offset_m": 0.03,
            "stiffness_n_per_m": FOLLOW_STIFFNESS_N_PER_M,
            "rotational_stiffness_nm_per_rad": FOLLOW_ROTATIONAL_STIFFNESS_NM_PER_RAD,
            "damping_ratio": 1.0,
        },
    }


def follow_path(
    client: DaemonClient,
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    prefix: str = "aug-follow",
) -> SkillRun | None:
    """Track a path from the current pose along positions (n, 3) [m] and orientations
    (n, 3, 3); None if there was nothing to follow. The current pose is prepended, so the
    track starts where the hand is."""
    here = client.state(timeout_s=5.0).ee_pose
    positions = np.vstack([here[:3, 3], np.asarray(positions, dtype=np.float64)])
    rotations = np.concatenate([here[None, :3, :3], np.asarray(rotations, dtype=np.float64)])
    spec = path_skill(new_id(prefix), positions, rotations)
    if spec is None:
        return None
    duration = float(spec["params"]["times_s"][-1])
    return run_watched(client, spec, None, timeout_s=3.0 * duration + 60.0)
