"""A worker process for RA-L trials: its own sim daemon (fast pace, no camera) and a client.

A trial loads its randomised scene, tares the F/T sensor, runs the method's skill through
the daemon as a user would, and asks the simulator's ground truth whether it opened.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path

from controller.client import TetherClient
from experiments.ral_methods import LearnedMethods
from experiments.runner import TrialResult, TrialSpec
from experiments.scenes import trial_scene
from experiments.scratch import release, scratch_dir
from learning.demonstration import load_demonstration
from sim.plugin.client import SimClient
from tether.daemon_process import DaemonProcess
from tether.view.launch import ViewProcess

#: The daemon's contact-force limit in the experiments [N]. The daemon's default, 40 N, is
#: a conservative guard for users; at 40 N the safety stop, not the method, ends ~10 % of
#: the rotated-lock and cabinet trials (the arm pushing a stuck ECE with two joints inside
#: their soft-limit zones, and impacts on the locks' metal stops, both read 41-46 N through
#: the 30 ms filter). Every method runs under the same limit.
MAX_FORCE_N = 60.0


def daemon_args(scene: str = "empty", seed: int | None = None) -> tuple[str, ...]:
    """An experiment daemon's arguments: fast pace, no camera, state at 100 Hz, the
    experiments' force limit; on ``scene`` (a trial loads its own), seeded if ``seed``."""
    seeded = () if seed is None else ("--seed", str(seed))
    return (
        *("--scene", scene, *seeded, "--pace", "fast", "--no-camera"),
        *("--state-decimation", "10", "--max-force-n", f"{MAX_FORCE_N:g}"),
    )


DAEMON_ARGS = daemon_args()
#: The folders of a worker's trial scene files (``experiments.scratch``).
TRIALS_PREFIX = "tether-trials-"


class RalWorker:
    """Args:
    demos: demonstration MCAP by name (``params["demo"]`` of a trial picks one).
    augmented: the augmented policy file of a demonstration, by the same name.
    paths: where the files named above (and a trial's spec file, if its instance is one) lie
        on this host, when they were shipped here (``experiments.cluster``).

    view: with index 0, show this worker's trials in ``tether view`` (``--view``).

    A trial runs ``params["method"]`` if it has one (``augmented`` for the augmentation
    paper's "ours"), else its row's method."""

    def __init__(
        self,
        index: int,
        demos: dict[str, str],
        augmented: dict[str, str] | None = None,
        paths: Mapping[str, str] | None = None,
        view: bool = False,
    ) -> None:
        self.index = index
        self.paths = dict(paths or {})
        policies = {
            name: json.loads(Path(self.here(path)).read_text())
            for name, path in (augmented or {}).items()
        }
        self.methods = {
            name: LearnedMethods.from_demo(load_demonstration(self.here(path)), policies.get(name))
            for name, path in demos.items()
        }
        for name, policy in policies.items():  # a policy file without its demonstration
            self.methods.setdefault(name, LearnedMethods.from_policy(policy))
        self.scenes = scratch_dir(TRIALS_PREFIX)
        self.daemon = DaemonProcess(DAEMON_ARGS).start()
        self.client = TetherClient(transport=self.daemon.transport, name=f"experiment-{index}")
        self.sim = SimClient(self.client)
        self.view: ViewProcess | None = None
        if view and index == 0:
            self.view = ViewProcess(self.daemon.endpoint)
            self.view.wait_connected(self.client)

    def here(self, path: str) -> str:
        """Where the file the driver named ``path`` lies on this host."""
        return self.paths.get(path, path)

    def run(self, spec: TrialSpec) -> TrialResult:
        began = time.perf_counter()
        scene = trial_scene(
            self.here(spec.instance),
            spec.seed,
            self.scenes,
            float(spec.params.get("yaw_deg", 0.0)),
            spec.params.get("grasp"),
        )
        self.sim.load_scene(str(scene.path), seed=spec.seed)
        if self.client.state().mode == "stopped":
            # The last trial ended in a reflex (a joint-velocity stop, say): the daemon keeps
            # the arm stopped across a scene load until a client asks, as a user would.
            self.client.set_mode("hold")
        self.client.bias_ft(samples=50)
        methods = self.methods[spec.params.get("demo", "default")]
        method = str(spec.params.get("method", spec.method))
        skill = methods.skill(method, self.client.state().ee_pose, spec.seed)
        skill["id"] = f"trial-{spec.index}"
        result = self.client.run_skill(skill, timeout_s=300.0, check=False)
        truth = self.sim.ground_truth()
        details = {
            "scene": scene.describe(),
            "skill_status": result.status,
            "skill_message": result.message,
            "opened": truth.is_open,
            "joints": dict(truth.joints),
            "sim_time_s": truth.time_s,
        }
        if isinstance(result.result, dict) and "events" in result.result:
            details["events"] = result.result["events"]
        # A success is the mechanism open and the skill done: one that a safety stop or an
        # error ended did not succeed, whatever state it left the mechanism in.
        succeeded = truth.is_open and result.status == "done"
        return TrialResult(spec, succeeded, time.perf_counter() - began, details)

    def close(self) -> None:
        if self.view is not None:
            self.view.stop()
        self.client.close()
        self.daemon.stop()
        release(self.scenes)  # the trials' scene files
