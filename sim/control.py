"""What may be done to a simulation but not to a robot; the sim arm has it. The sim's
daemon plug-in (``sim.plugin.daemon``) offers it as ``srv/sim/*``.

``ground_truth`` is for experiments, which judge success by it. Policies (learning/,
vision/) never read it: they see what a real robot sees. A test enforces this.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence


class SimulationControl(ABC):
    """Reset, reload and inspect a simulation."""

    @property
    @abstractmethod
    def scene_name(self) -> str:
        """The loaded scene: a name, or the path of a mechanism spec file."""

    @abstractmethod
    def reset_simulation(self, seed: int | None = None) -> None:
        """Put the scene back in its initial state; ``seed`` reseeds every noise source."""

    @abstractmethod
    def load_scene(self, scene: str, seed: int | None = None) -> None:
        """Replace the scene (a name or a spec-file path). Raises ValueError naming a bad scene."""

    @abstractmethod
    def ground_truth(self) -> dict[str, object]:
        """Mechanism state known only to the simulator (joint positions, ``is_open``, ...)."""

    @abstractmethod
    def start_demonstrator(
        self, style: str, seed: int | None, arm_damping_nm_s_per_rad: Sequence[float]
    ) -> None:
        """Let the simulated person (``expert`` or ``forceful``) take the wrist handle and
        open the mechanism while the arm is in teach mode. ``arm_damping_nm_s_per_rad`` (7,)
        is the teach mode's joint damping, which a person feels and carries. Raises
        ValueError naming a bad style or a scene without a mechanism."""

    @abstractmethod
    def demonstrator_status(self) -> dict[str, object]:
        """``active``, ``done``, ``opened`` and the demonstrator's ``events`` so far."""
