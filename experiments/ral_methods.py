"""The methods of RA-L Sec. VII as skills for the daemon, built from one demonstration.

``ours`` (in the RA-L tables) and ``ral`` (the augmentation paper's baseline, "w/o
augmentation") are the RA-L hybrid automaton learned from the demonstration; ``augmented``
is the augmentation paper's policy, the same demonstration augmented on the robot (made
beforehand by ``learning.augmentation``, and handed in); ``dmp`` and ``dmp_force`` replay a
DMP of the demonstrated pose from the new grasp (the latter with the demonstrated force
profile as feed-forward); ``geometric`` replays least-squares joint models fitted to the
segments. All of them see only what a real robot has: the demonstration, what the robot
learned on its own, and the robot's own state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from learning.baselines.dmp import dmp_trajectory
from learning.baselines.geometric import geometric_trajectory
from learning.demonstration import Demonstration
from learning.ral import learn_policy
from learning.segmentation import segment

METHODS = ("ours", "ral", "augmented", "dmp", "dmp_force", "geometric")
#: How long a trajectory baseline holds its last pose before it is judged [s].
HOLD_S = 1.0


@dataclass(frozen=True)
class LearnedMethods:
    """Everything learned from one demonstration, ready to run on any instance."""

    policy: dict[str, Any]
    times_s: NDArray[np.float64]
    positions: NDArray[np.float64]
    rotations: NDArray[np.float64]
    applied_forces: NDArray[np.float64]
    augmented: dict[str, Any] | None = None

    @classmethod
    def from_demo(
        cls, demo: Demonstration, augmented: dict[str, Any] | None = None
    ) -> LearnedMethods:
        """Args: augmented: the augmented policy of ``demo`` (a policy file's JSON), for the
        ``augmented`` method."""
        policy = learn_policy(
            demo.times_s, demo.positions, demo.forces_base, {"demo": str(demo.path)}
        )
        # The motion starts where the demonstrator first moves: trim the still lead-in and
        # tail, which a DMP would only reproduce as waiting.
        first, last = _moving_span(demo.times_s, demo.positions)
        return cls(
            policy.to_json(),
            demo.times_s[first : last + 1],
            demo.positions[first : last + 1],
            demo.rotations[first : last + 1],
            demo.applied_forces_base[first : last + 1],
            augmented,
        )

    @classmethod
    def from_policy(cls, policy: dict[str, Any]) -> LearnedMethods:
        """A policy file's JSON alone, with no demonstration: only ``augmented`` runs (the
        policy as it is); the methods that learn from a demonstration have none."""
        empty = np.empty((0, 3))
        return cls({}, np.empty(0), empty, np.empty((0, 3, 3)), empty, policy)

    def skill(self, method: str, ee_pose: NDArray[np.float64], seed: int) -> dict[str, Any]:
        """The skill description that runs ``method`` from the robot's pose ``ee_pose``."""
        if method != "augmented" and not self.times_s.size:
            raise ValueError(f"method {method!r} learns from a demonstration, and none was given")
        if method in ("ours", "ral", "augmented"):
            policy = self.policy
            if method == "augmented":
                if self.augmented is None:
                    raise ValueError("method 'augmented': no augmented policy was given")
                policy = self.augmented
            return {
                "type": "hybrid_automaton",
                "timeout_s": 90.0,
                "params": {**policy, "seed": seed},
            }
        start_p, start_r = ee_pose[:3, 3], ee_pose[:3, :3]
        if method in ("dmp", "dmp_force"):
            forces = self.applied_forces if method == "dmp_force" else None
            traj = dmp_trajectory(
                self.times_s, self.positions, self.rotations, start_p, start_r, forces
            )
        elif method == "geometric":
            segments = segment(self.times_s, self.positions)
            traj, _ = geometric_trajectory(self.times_s, self.positions, segments, start_p, start_r)
        else:
            raise ValueError(f"method: {method!r}; valid: {', '.join(METHODS)}")
        return {
            "type": "track_trajectory",
            "timeout_s": traj.duration_s + HOLD_S + 10.0,
            "params": {**traj.to_json(every=10), "hold_s": HOLD_S},
        }


def _moving_span(times_s: NDArray[np.float64], positions: NDArray[np.float64]) -> tuple[int, int]:
    moved = np.linalg.norm(positions - positions[0], axis=1) > 0.001
    rest = np.linalg.norm(positions - positions[-1], axis=1) > 0.001
    first = max(0, int(np.argmax(moved)) - 10)
    last = min(len(times_s) - 1, len(times_s) - int(np.argmax(rest[::-1])) + 10)
    return first, last
