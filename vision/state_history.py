"""The recent robot states' device times and end-effector poses, to look up where the hand
was when a camera frame was exposed (frames and states share the device clock,
docs/protocol.md)."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from controller.streams import RobotState

#: A frame's pose is the state nearest its exposure; none within this is a gap [s].
MAX_STATE_GAP_S = 0.006


class StateHistory:
    """The last ``capacity`` states' times and poses (at 1 kHz, 5 s by default)."""

    def __init__(self, capacity: int = 5000) -> None:
        self.times: deque[float] = deque(maxlen=capacity)
        self.poses: deque[NDArray[np.float64]] = deque(maxlen=capacity)

    def extend(self, states: Iterable[RobotState]) -> None:
        for state in states:
            self.times.append(state.time_s)
            self.poses.append(state.ee_pose)

    def at(self, time_s: float) -> NDArray[np.float64] | None:
        """The pose of the state nearest ``time_s``, or None without one close enough."""
        if not self.times:
            return None
        times = np.fromiter(self.times, dtype=np.float64)
        i = int(np.argmin(np.abs(times - time_s)))
        return self.poses[i] if abs(times[i] - time_s) <= MAX_STATE_GAP_S else None

    def latest(self) -> NDArray[np.float64] | None:
        """The newest state's pose, or None before the first."""
        return self.poses[-1] if self.poses else None
