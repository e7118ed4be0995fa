"""Record a kinesthetic demonstration through the controller daemon, as on the real robot.

The daemon (started here for the scene, or one already running) switches to teach mode,
tares the F/T sensor, records and lets the simulated person (``sim.teacher``) take the
wrist handle, all on one loop tick, so a seeded demonstration is the same every time. The
recording holds ``state`` and ``wrench`` at 100 Hz (the RA-L data: EE pose and the F/T
wrench in the base frame), the wrist camera at 5 Hz, and the events, including the
demonstrator's phases. On a real rig the same recording comes from a person guiding the
arm while ``tether record`` runs.
"""

from __future__ import annotations

import platform
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco

from controller.client import TetherClient
from sim.mechanisms import load_spec
from sim.plugin.client import SimClient
from tether import __version__
from tether.daemon_process import DaemonProcess
from tether.demos.recording import METADATA, TOPICS

#: 1 kHz loop -> 100 Hz state and wrench (RA-L Sec. IV); wrist frames at 5 Hz. The forceful
#: demonstrator snaps the pin into the slot's end like a person does (impacts of 50–150 N
#: for a few ms): the daemon's 40 N stop would end the demonstration, so while a person
#: (here the simulated one) guides the arm the limit is theirs: 150 N.
DAEMON_ARGS = (
    "--max-force-n",
    "150",
    "--pace",
    "fast",
    "--state-decimation",
    "10",
    "--wrench-decimation",
    "10",
)
#: Wrist frames of an opening demonstration [Hz].
CAMERA_HZ = "5"
#: A grasp demonstration's wrist camera runs at 8 Hz: its 5-8 s approach gives about the
#: 50 images of the augmentation paper's demonstrations (Sec. IV).
GRASP_CAMERA_HZ = "8"
#: Recording goes on this long after the demonstrator is done [s of sim time].
TAIL_S = 0.5
#: The Franka Hand's grasp on a knob: any width it closes to within its 8 cm [m], at [N].
GRASP_FORCE_N = 20.0
GRASP_EPSILON_OUTER_M = 0.08


@dataclass(frozen=True)
class DemoSummary:
    """What a recording holds."""

    path: Path
    scene: str
    teacher: str
    seed: int
    opened: bool  # the task done: opened, or (task ``grasp``) the fingers closed on the knob
    duration_s: float
    counts: dict[str, int]
    wall_s: float


def record_demo(
    scene: str,
    teacher: str,
    out: str | Path,
    seed: int | None = None,
    max_duration_s: float = 90.0,
    robot: str = "panda",
    progress: Callable[[str], None] | None = None,
    client: TetherClient | None = None,
    task: str = "open",
) -> DemoSummary:
    """Record one demonstration of ``scene`` by the ``teacher`` style into ``out``: the
    mechanism opened from the grasp (``task`` ``open``), or the approach and the grasp
    from a free start (``grasp``), the gripper closed on the knob when the demonstrator
    says it is there, as the person would press its button.

    Without ``client`` a daemon is started for the scene (recording into ``out``'s folder)
    and stopped afterwards; with one, the daemon records into its own folder and the file is
    fetched to ``out``. Without a seed one is drawn (and recorded in the metadata), so every
    recording can be reproduced and unseeded ones differ."""
    load_spec(scene)  # a clear error before any daemon starts: the scene must have a mechanism
    seed = secrets.randbits(31) if seed is None else int(seed)
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    began = time.perf_counter()
    daemon = None
    if client is None:
        daemon = DaemonProcess(
            [
                *("--scene", str(scene), "--seed", str(seed), "--robot", robot),
                *("--record-dir", str(out.parent)),
                *DAEMON_ARGS,
                *("--camera-hz", GRASP_CAMERA_HZ if task == "grasp" else CAMERA_HZ),
            ]
        ).start()
        own = TetherClient(robot=robot, transport=daemon.transport, name=f"demo-record-{seed}")
    else:
        own = None
    demo_client = own or client
    assert demo_client is not None
    sim = SimClient(demo_client)
    try:
        if daemon is None:
            sim.load_scene(str(scene), seed=seed)
        meta = {
            "scene": str(scene),
            "teacher": teacher,
            "seed": str(seed),
            "robot": robot,
            "task": task,
            "state_rate_hz": "100",
            "image_rate_hz": GRASP_CAMERA_HZ if task == "grasp" else CAMERA_HZ,
            "tether_version": __version__,
            "mujoco_version": mujoco.__version__,
            "python_version": platform.python_version(),
        }
        topics = (*TOPICS, "gripper") if task == "grasp" else TOPICS
        started = sim.demonstrate(teacher, out.name, seed, topics, overwrite=True, task=task)
        done_at, stopped = _wait_for_the_demonstrator(sim, max_duration_s, progress)
        if stopped:
            meta["stopped"] = "true"  # a safety stop ended it: the demonstration failed
        truth = sim.ground_truth()
        if task == "grasp":
            opened = (
                not stopped
                and sim.demonstrator().opened
                and _close_the_gripper(demo_client, progress)
            )
            done_at = _sim_time(demo_client)
            meta["grasped"] = str(opened).lower()
        else:
            opened = truth.is_open and not stopped
            meta["opened"] = str(opened).lower()
        # End on the device clock, a fixed tail after the demonstrator let go or gave up
        # (or the fingers closed): a seeded recording of an opening then holds the very
        # same samples every time.
        duration = done_at if stopped else done_at + TAIL_S
        meta |= {"duration_s": f"{duration:.3f}", "mechanism": truth.type}
        # A stopped arm's clock stands still at fast pace: that recording ends where it is.
        end_at = None if stopped else duration
        summary = demo_client.stop_recording(started.name, {METADATA: meta}, at_time_s=end_at)
        demo_client.set_mode("hold")
        if not _same_file(Path(started.path), out):
            demo_client.fetch_recording(started.name, out)
    finally:
        if own is not None:
            own.close()
        if daemon is not None:
            daemon.stop()
    return DemoSummary(
        out,
        str(scene),
        teacher,
        seed,
        opened,
        duration,
        dict(summary.counts),
        time.perf_counter() - began,
    )


def _close_the_gripper(client: TetherClient, progress: Callable[[str], None] | None) -> bool:
    """Close the hand on whatever is between the fingers; whether it holds something."""
    grasped = client.gripper_grasp(
        0.0, GRASP_FORCE_N, epsilon_inner_m=0.0, epsilon_outer_m=GRASP_EPSILON_OUTER_M
    )
    width = client.state(timeout_s=5.0).gripper_width_m
    if progress is not None:
        verdict = "closed on the knob" if grasped else "closed on nothing"
        progress(f"gripper {verdict} at {width * 1000:.1f} mm")
    return grasped and width > 0.002


def _wait_for_the_demonstrator(
    sim: SimClient, max_duration_s: float, progress: Callable[[str], None] | None
) -> tuple[float, bool]:
    """The device time [s] at which the demonstrator was done (or gave up, or ran out of
    ``max_duration_s``), telling ``progress`` its phases; and whether the arm stopped on a
    safety stop instead (its clock then stands still at fast pace: nothing more comes)."""
    told = 0
    while True:
        status = sim.demonstrator()
        events = status.events
        for event in events[told:]:
            if progress is not None:
                progress(f"{event.time_s:6.2f} s  {event.message}")
        told = len(events)
        if status.done and events:
            return events[-1].time_s, False  # the demonstrator's last word
        state = sim.client.state(timeout_s=5.0)
        if state.mode == "stopped":
            if progress is not None:
                progress(f"{state.time_s:6.2f} s  the arm stopped (a safety stop): no demo")
            return float(state.time_s), True
        if state.time_s > max_duration_s:
            return float(state.time_s), False
        time.sleep(0.02)


def _same_file(a: Path, b: Path) -> bool:
    """Whether the daemon's file is ``b`` already (it recorded into ``b``'s folder)."""
    try:
        return a.samefile(b)
    except OSError:
        return False


def _sim_time(client: TetherClient) -> float:
    return float(client.state(timeout_s=5.0).time_s)
