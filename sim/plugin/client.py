"""The sim's client extension: ``srv/sim/*`` for experiments, demos and tests.

A generic client knows no sim words; this extension, which the sim contributes through the
entry-point group ``tether.client_extensions``, adds them::

    with TetherClient() as robot:
        sim = SimClient(robot)              # or robot.extension("sim")
        sim.load_scene("latch_lock_2", seed=3)
        ...
        opened = sim.ground_truth().is_open  # experiments judge by it; policies never do

``reset`` and ``load_scene`` make the client's ``state()`` answer from the new world only.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from controller.client import TetherClient
from sim.plugin import sim_pb2 as spb

#: Scene loads compile a model and restart the renderer [s].
SCENE_TIMEOUT_S = 90.0


class SimClient:
    """Args: client: a connected client of a daemon running the sim backend."""

    def __init__(self, client: TetherClient) -> None:
        self.client = client

    def available(self) -> bool:
        """Whether the daemon offers the sim's services (it runs the sim backend)."""
        return "sim/ground_truth" in self.client.info().services

    def reset(self, seed: int | None = None, start: str = "grasp") -> spb.SceneReply:
        """Reset the scene, the hand on the grasp (``start`` ``grasp``) or open and free
        20-40 cm back from it (``free``); ``state()`` answers from the new world from now
        on."""
        request = spb.ResetRequest(seed=seed, start=start)
        reply = self.client.call("sim/reset", request, spb.SceneReply, 10.0)
        self.client.skip_states_until(reply.state_seq)
        return reply

    def load_scene(self, scene: str, seed: int | None = None) -> spb.SceneReply:
        """Load a scene by name or spec file; ``state()`` answers from it from now on."""
        request = spb.SceneRequest(scene=scene, seed=seed)
        reply = self.client.call("sim/scene", request, spb.SceneReply, SCENE_TIMEOUT_S)
        self.client.skip_states_until(reply.state_seq)
        return reply

    def scene(self) -> str:
        return self.client.call("sim/scene", spb.SceneRequest(), spb.SceneReply).scene

    def demonstrate(
        self,
        style: str,
        name: str,
        seed: int | None = None,
        topics: Sequence[str] | None = None,
        metadata: Mapping[str, Mapping[str, str]] | None = None,
        overwrite: bool = False,
        task: str = "open",
    ) -> spb.DemonstrateReply:
        """Reset the scene, switch to teach mode, start recording ``topics`` to ``name`` (in
        the daemon's recordings folder) and let the simulated person (``expert`` or
        ``forceful``) open the mechanism (``task`` ``open``) or, from a free start, bring
        the open hand to its grasp (``grasp``: close the gripper once the demonstrator says
        ``at_grasp``). Poll ``demonstrator`` until it is done, then stop the recording (and
        ``fetch_recording`` it)."""
        request = spb.DemonstrateRequest(
            task=task,
            style=style,
            name=name,
            seed=seed,
            topics=list(topics or ()),
            overwrite=overwrite,
            metadata={
                k: spb.MetadataRecord(entries={str(a): str(b) for a, b in v.items()})
                for k, v in (metadata or {}).items()
            },
        )
        reply = self.client.call("sim/demonstrate", request, spb.DemonstrateReply, SCENE_TIMEOUT_S)
        self.client.skip_states_until(reply.state_seq)
        return reply

    def appearance(
        self,
        seed: int | None = None,
        randomize: bool = True,
        distractors: int = 3,
        parts: Sequence[str] = (),
    ) -> spb.AppearanceReply:
        """Give the scene a look drawn from ``seed`` (``randomize``; ``parts`` of table,
        mechanism, background, lighting, camera, empty for all; ``distractors`` objects on
        the table), or with ``randomize=False`` its own look back. The physics state stays
        (the arm holds where it was) and ``state()`` answers from the new look from now on.
        Takes about a second: the model and the camera's renderer are rebuilt."""
        request = spb.AppearanceRequest(
            seed=seed,
            randomize=randomize,
            distractors=distractors if randomize else 0,
            parts=list(parts),
        )
        reply = self.client.call("sim/appearance", request, spb.AppearanceReply, SCENE_TIMEOUT_S)
        self.client.skip_states_until(reply.state_seq)
        return reply

    def demonstrator(self) -> spb.DemonstratorReply:
        """The simulated demonstrator: ``active``, ``done``, ``opened``, ``events``."""
        return self.client.call(
            "sim/demonstrator", spb.DemonstratorRequest(), spb.DemonstratorReply
        )

    def move(self, dx_m: float, dy_m: float, dyaw_deg: float) -> spb.MoveReply:
        """Move the mechanism across the table, as a person pushing it aside mid-trial
        (``sim/move``); a reset puts it back."""
        request = spb.MoveRequest(dx_m=dx_m, dy_m=dy_m, dyaw_deg=dyaw_deg)
        reply: spb.MoveReply = self.client.call("sim/move", request, spb.MoveReply)
        return reply

    def snapshot(self, width: int = 320, height: int = 240) -> NDArray[np.uint8]:
        """The scene camera's colour image now (height, width, 3), for a trial's figures
        (``sim/snapshot``)."""
        request = spb.SnapshotRequest(width=width, height=height)
        reply = self.client.call("sim/snapshot", request, spb.SnapshotReply, SCENE_TIMEOUT_S)
        image = np.frombuffer(reply.rgb8, np.uint8)
        return image.reshape(reply.height, reply.width, 3)

    def ground_truth(self) -> spb.GroundTruthReply:
        """The simulator's mechanism state. For experiments judging success; a policy must
        never read it (it sees what a real robot sees)."""
        return self.client.call("sim/ground_truth", spb.GroundTruthRequest(), spb.GroundTruthReply)
