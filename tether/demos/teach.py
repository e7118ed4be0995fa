"""A person's kinesthetic demonstration, recorded through the daemon: the real robot's way to
the demonstration that ``tether learn`` and ``tether augment`` start from.

The daemon does the work a person cannot: it holds the arm while the person gets ready, tares
the F/T sensor, switches to teach mode (gravity compensation, no stiffness) and records state,
wrench, events and the wrist camera. The person guides the hand by the handle above the
sensor, so the sensor measures only what the hand does to the mechanism, and says when they
are done and whether the mechanism opened. The file comes back to this host whether the
daemon runs here or on the robot PC.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from controller.client import TetherClient
from tether import __version__
from tether.demos.recording import METADATA, TOPICS

STEPS = """\
Teaching a demonstration on the robot, step by step:
  1. The arm holds where it is. Stand clear of its reach, with the user stop in hand.
  2. The arm goes into teach mode: guide the hand to the knob or handle of the mechanism,
     then press Enter.{grasp}
  3. Let go of the arm: it holds while the F/T sensor is tared (keep off it for 1 s).
  4. The arm goes into teach mode and the recording starts. Guide it by the handle above the
     F/T sensor and open the mechanism as you would by hand, the way it wants to move.
     Press Enter when it is open (or after {max_s:g} s the recording stops by itself).
  5. The arm holds. Say whether the mechanism opened: the learner needs to know.
"""


@dataclass(frozen=True)
class TeachSummary:
    path: Path
    opened: bool
    duration_s: float
    messages: int
    dropped: int


#: ``ask(prompt, timeout_s)``: what the person typed (Enter is ""), or None after
#: ``timeout_s`` (None: wait as long as it takes).
Ask = Callable[[str, float | None], str | None]


def teach(
    client: TetherClient,
    out: Path,
    ask: Ask,
    say: Callable[[str], None],
    max_duration_s: float = 120.0,
    mechanism: str = "",
    grasp: bool = True,
) -> TeachSummary:
    """Record a person's demonstration into ``out``, prompting with ``ask`` and reporting
    with ``say``."""
    info = client.info()
    say(STEPS.format(grasp=" The gripper closes on it." if grasp else "", max_s=max_duration_s))
    client.set_mode("hold")
    client.set_mode("teach")
    ask("Guide the hand to the handle, then press Enter: ", None)
    client.set_mode("hold")
    if grasp and info.backends.get("gripper"):
        if not client.gripper_grasp(0.0, force_n=40.0, epsilon_outer_m=0.08):
            say("the gripper closed on nothing; go on only if the hand holds the handle")
    say("Taring the F/T sensor: keep off the arm.")
    time.sleep(0.5)
    client.bias_ft(samples=200)
    name = out.name
    started_s = client.state().time_s
    client.start_recording(name, TOPICS, overwrite=True)
    try:
        client.set_mode("teach")
        say("Recording. Open the mechanism now.")
        prompt = f"Press Enter when done (it stops by itself after {max_duration_s:g} s): "
        if ask(prompt, max_duration_s) is None:
            say(f"{max_duration_s:g} s are up: the recording stops")
    finally:
        client.set_mode("hold")
    ended_s = client.state().time_s
    answer = ""
    while answer not in ("y", "n"):
        answer = (ask("Did the mechanism open? [y/n]: ", None) or "").strip().lower()[:1]
    opened = answer == "y"
    metadata = {
        "scene": mechanism,
        "mechanism": mechanism,
        "teacher": "person",
        "opened": str(opened).lower(),
        "duration_s": f"{ended_s - started_s:.3f}",
        "robot": client.keys.robot,
        "backends": ",".join(f"{k}={v}" for k, v in sorted(info.backends.items())),
        "state_rate_hz": f"{info.state_rate_hz:g}",
        "tether_version": __version__,
        "python_version": platform.python_version(),
    }
    summary = client.stop_recording(name, {METADATA: metadata})
    client.fetch_recording(name, out)
    return TeachSummary(out, opened, ended_s - started_s, summary.messages, summary.dropped)
