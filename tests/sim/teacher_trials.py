"""Demonstrations by the scripted teacher, in process: the daemon's teach mode without the
daemon or zenoh.

What ``tether demo record --scene S --teacher T --seed N`` does on the daemon's loop, tick
for tick: the world reset with the seed, teach mode (``TeachMode`` with its damping), the
daemon's safety layer shaping every torque (soft joint and workspace limits, torque
clipping) and its stop conditions (a stop would end the demonstration: counted as a
failure), and the simulated person taking the handle ``DEMONSTRATOR_DELAY_S`` after the
request. Only the recording, the camera and the F/T sensor are left out: the teacher reads
none of them.

Run as a module for the benchmark-style check over every named mechanism::

    python -m tests.sim.teacher_trials [--style expert] [--seeds 20] [--jobs 2] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import multiprocessing
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from controller.daemon.safety import SafetyConfig, SafetyMonitor
from controller.laws import ModelTerms, TeachMode
from drivers.arm import ControlMode, TorqueCommand
from drivers.errors import ControlError
from sim.backends.arm import DEMONSTRATOR_DELAY_S, SimArm
from sim.teacher import Teacher

#: Every named mechanism (``tether scenes``).
SCENES = (
    "latch_lock_1",
    "latch_lock_2",
    "latch_lock_3",
    "latch_lock_4",
    "latch_lock_5",
    "drawer_handle_1",
    "drawer_handle_2",
    "chain_lock_1",
    "chain_lock_2",
    "chain_lock_3",
    "cabinet_drawer",
    "cabinet_door",
    "cabinet_handle_drawer",
)
#: ``record_demo``'s default limit on a demonstration [s of sim time].
MAX_DURATION_S = 90.0
#: The demonstration daemon's contact-force stop (``tether.demos.record.DAEMON_ARGS``).
DEMO_MAX_FORCE_N = 150.0

_worlds = itertools.count()


@dataclass
class Trial:
    """One demonstration: whether the mechanism opened and the teacher said so, how long it
    took (sim and wall), the teacher's events, the mechanism's joints every 10 ms, and any
    safety stop the daemon would have made."""

    scene: str
    style: str
    seed: int
    opened: bool
    succeeded: bool
    sim_s: float
    wall_s: float
    cpu_s: float
    events: list[tuple[float, str, str]] = field(default_factory=list)
    joints: list[dict[str, float]] = field(default_factory=list)
    safety_stops: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.opened and self.succeeded and not self.safety_stops

    def gave_up_in(self) -> str:
        """The stretch the teacher was in when it stopped ("" if it opened)."""
        stretches = [e[1] for e in self.events if e[1] not in ("pause", "done")]
        return "" if self.ok else (stretches[-1] if stretches else "?")


def demonstrate(
    scene: str,
    style: str,
    seed: int,
    max_duration_s: float = MAX_DURATION_S,
    keep_joints: bool = False,
) -> Trial:
    """One demonstration of ``scene`` by the ``style`` teacher, seeded as the daemon seeds it."""
    began, began_cpu = time.perf_counter(), time.process_time()
    name = f"teacher-trial-{next(_worlds)}"
    with SimArm(world=name, scene=scene, pace="fast", seed=seed) as arm:
        world = arm.world
        arm.reset_simulation(seed)
        law = TeachMode()
        safety = SafetyMonitor(SafetyConfig(max_force_n=DEMO_MAX_FORCE_N))
        arm.start_control(ControlMode.TORQUE)
        state = arm.read_once()
        teacher = Teacher(world, style, seed, law.damping)
        teacher.attach(DEMONSTRATOR_DELAY_S)
        stops: list[str] = []
        joints: list[dict[str, float]] = []
        tick = 0
        try:
            while not teacher.done and state.time_s < max_duration_s:
                terms = ModelTerms.of(arm.model, state)
                violation = safety.assess(state.q, state.dq, state.ee_pose[:3, 3], math.nan)
                if violation is not None:
                    stops.append(f"{state.time_s:.2f} s: {violation.message}")
                    break
                tau = safety.shape(
                    law.torques(state, terms),
                    state.q,
                    state.dq,
                    terms.jacobian,
                    state.ee_pose[:3, 3],
                )
                arm.write_once(TorqueCommand(tau))
                try:
                    state = arm.read_once()
                except ControlError as exc:  # the arm's reflex: the daemon's loop stops too
                    stops.append(f"{float(world.data.time):.2f} s: {exc}")
                    break
                tick += 1
                if keep_joints and tick % 10 == 0:
                    joints.append(dict(arm.ground_truth()["joints"]))  # type: ignore[call-overload]
        finally:
            arm.stop_control()
            teacher.detach()
        truth = arm.ground_truth()
        return Trial(
            scene,
            style,
            seed,
            bool(truth["is_open"]),
            teacher.succeeded,
            float(state.time_s),
            time.perf_counter() - began,
            time.process_time() - began_cpu,
            [(round(e.time_s, 3), e.phase, e.message) for e in teacher.events],
            joints,
            stops,
        )


Work = tuple[str, str, int]  # (scene, style, seed)


def _run(work: Work) -> Trial:
    return demonstrate(*work)


def run_work(
    work: Sequence[Work], jobs: int = 1, progress: Callable[[Trial], None] | None = None
) -> list[Trial]:
    """The demonstrations ``work`` names, in order, in ``jobs`` worker processes (spawned:
    a forked copy of a process with a MuJoCo world and its threads is no clean start)."""
    if jobs <= 1 or len(work) <= 1:
        trials = []
        for w in work:
            trials.append(_run(w))
            if progress is not None:
                progress(trials[-1])
        return trials
    trials = []
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(min(jobs, len(work)), mp_context=context) as pool:
        for trial in pool.map(_run, work):
            trials.append(trial)
            if progress is not None:
                progress(trial)
    return trials


def run_trials(
    scenes: Iterable[str],
    style: str,
    seeds: Iterable[int],
    jobs: int = 1,
    progress: Callable[[Trial], None] | None = None,
) -> list[Trial]:
    """Every (scene, seed) demonstration by the ``style`` teacher."""
    seeds = list(seeds)
    return run_work([(scene, style, seed) for scene in scenes for seed in seeds], jobs, progress)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--style", default="expert", choices=["expert", "forceful"])
    parser.add_argument("--scenes", nargs="*", default=list(SCENES))
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--min-opened", type=int, default=19, help="of --seeds, per scene")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--log", help="append every trial to this file as a JSON line")
    args = parser.parse_args(argv)
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    began = time.perf_counter()

    def report(t: Trial) -> None:
        if args.log:
            with open(args.log, "a", encoding="utf-8") as log:
                log.write(json.dumps(asdict(t), default=str) + "\n")
        verdict = "opened" if t.ok else f"FAILED in {t.gave_up_in()} {t.safety_stops or ''}"
        print(
            f"{t.scene} seed {t.seed}: {verdict} "
            f"({t.sim_s:.1f} s sim, {t.wall_s:.1f} s wall, {t.cpu_s:.1f} s CPU)",
            file=sys.stderr,
            flush=True,
        )

    trials = run_trials(args.scenes, args.style, seeds, args.jobs, report)
    wall = time.perf_counter() - began
    table: dict[str, dict[str, Any]] = {}
    for scene in args.scenes:
        mine = [t for t in trials if t.scene == scene]
        table[scene] = {
            "opened": sum(t.ok for t in mine),
            "of": len(mine),
            "failed": {t.seed: t.gave_up_in() for t in mine if not t.ok},
            "wall_s_mean": float(np.mean([t.wall_s for t in mine])),
            "sim_s_mean": float(np.mean([t.sim_s for t in mine])),
            "cpu_s_mean": float(np.mean([t.cpu_s for t in mine])),
        }
    short = [s for s, row in table.items() if row["opened"] < args.min_opened]
    if args.json:
        out = {
            "style": args.style,
            "seeds": seeds,
            "wall_s": wall,
            "table": table,
            "trials": [asdict(t) for t in trials],
        }
        json.dump(out, sys.stdout, default=str)
        sys.stdout.write("\n")
    else:
        for scene, row in table.items():
            failed = ", ".join(f"{s} ({where})" for s, where in row["failed"].items())
            print(
                f"{scene:24s} {row['opened']:2d}/{row['of']:<2d}  "
                f"sim {row['sim_s_mean']:5.1f} s  wall {row['wall_s_mean']:5.1f} s  "
                f"CPU {row['cpu_s_mean']:5.1f} s  "
                f"{'failed: ' + failed if failed else ''}"
            )
        print(f"total wall {wall:.0f} s; below {args.min_opened}/{len(seeds)}: {short or 'none'}")
    return 1 if short else 0


if __name__ == "__main__":
    sys.exit(main())
