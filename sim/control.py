"""What may be done to a simulation but not to a robot; the sim arm has it. The sim's
daemon plug-in (``sim.plugin.daemon``) offers it as ``srv/sim/*``.

``ground_truth`` is for experiments, which judge success by it. Policies (learning/,
vision/) never read it: they see what a real robot sees. A test enforces this.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from sim.appearance.look import AppearanceOptions, Look

#: Where ``reset_simulation`` may put the hand.
START_POSES = ("grasp", "free")


class SimulationControl(ABC):
    """Reset, reload and inspect a simulation."""

    @property
    @abstractmethod
    def scene_name(self) -> str:
        """The loaded scene: a name, or the path of a mechanism spec file."""

    @property
    @abstractmethod
    def has_mechanism(self) -> bool:
        """Whether the scene holds a mechanism (which demonstrations and free starts need)."""

    @abstractmethod
    def reset_simulation(self, seed: int | None = None, start: str = "grasp") -> None:
        """Put the scene back in its initial state; ``seed`` reseeds every noise source.
        ``start``: ``grasp`` (the hand closed on the mechanism's grasp) or ``free`` (the
        hand open, 20-40 cm back along the grasp's approach: ``sim.free_start``). Raises
        ValueError naming a bad start, or a free start in a scene without a mechanism."""

    @abstractmethod
    def load_scene(self, scene: str, seed: int | None = None) -> None:
        """Replace the scene (a name or a spec-file path). Raises ValueError naming a bad scene."""

    @abstractmethod
    def move_mechanism(self, dx_m: float, dy_m: float, dyaw_rad: float) -> list[float]:
        """Move the mechanism across the table as a person would mid-trial: turned
        ``dyaw_rad`` about the vertical through its grasp, then shifted (``dx_m``, ``dy_m``)
        (``sim.mechanisms.placement``); a reset puts it back. Returns the grasp's new
        position [m]. Raises ValueError naming a bad move, a scene without a mechanism, or
        the hand touching it."""

    @abstractmethod
    def scene_snapshot(self, width: int, height: int) -> tuple[float, NDArray[np.uint8]]:
        """The scene camera's colour image now (H, W, 3), for a trial's figures
        (``sim.snapshot``), and the sim time [s] it shows. Raises ValueError naming a bad
        size."""

    @abstractmethod
    def ground_truth(self) -> dict[str, object]:
        """Mechanism state known only to the simulator (joint positions, ``is_open``, ...)."""

    @abstractmethod
    def start_demonstrator(
        self,
        style: str,
        seed: int | None,
        arm_damping_nm_s_per_rad: Sequence[float],
        task: str = "open",
    ) -> None:
        """Let the simulated person (``expert`` or ``forceful``) take the wrist handle while
        the arm is in teach mode, and open the mechanism (``task`` ``open``, from the
        grasp: ``sim.teacher``) or guide the open hand to its grasp (``grasp``, from a free
        start: ``sim.grasp_teacher``). ``arm_damping_nm_s_per_rad`` (7,) is the teach
        mode's joint damping, which a person feels and carries. Raises ValueError naming a
        bad style or task, or a scene without a mechanism."""

    @abstractmethod
    def demonstrator_status(self) -> dict[str, object]:
        """``active``, ``done``, ``opened`` and the demonstrator's ``events`` so far."""

    @abstractmethod
    def apply_appearance(self, options: AppearanceOptions) -> Look | None:
        """Rebuild the scene wearing the look ``options`` ask for (sim.appearance), or its
        own look, keeping the physics state; returns the look applied (None: its own). Nobody
        may control the arm meanwhile. Raises ValueError naming a knob asked of a scene
        without a latch lock's knob."""
