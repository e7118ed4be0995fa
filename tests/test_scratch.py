"""Scratch folders: a live owner's are kept, a killed owner's are removed by the next one made
(``experiments.scratch``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path

from experiments.scratch import OWNER, release, scratch_dir, sweep

HOLD = """
import sys, time
from experiments.scratch import scratch_dir
print(scratch_dir(sys.argv[1]), flush=True)
time.sleep(120)
"""


def _prefix() -> str:
    return f"tether-test-scratch-{uuid.uuid4().hex[:8]}-"


def test_a_killed_owner_s_folder_goes_with_the_next_one_made_and_a_live_one_s_stays() -> None:
    prefix = _prefix()
    owner = subprocess.Popen(
        [sys.executable, "-c", HOLD, prefix], stdout=subprocess.PIPE, text=True
    )
    mine = None
    try:
        assert owner.stdout is not None
        held = Path(owner.stdout.readline().strip())
        assert (held / OWNER).exists()
        assert sweep(prefix) == [] and held.exists()  # its owner lives
        os.kill(owner.pid, signal.SIGKILL)  # no clean-up of its own runs
        owner.wait(10)
        assert held.exists()
        mine = scratch_dir(prefix)
        assert not held.exists() and mine.exists()
    finally:
        owner.kill()
        if mine is not None:
            release(mine)
    assert mine is not None and not mine.exists()


def test_a_process_keeps_its_own_folders_and_leaves_a_folder_without_an_owner() -> None:
    prefix = _prefix()
    first = scratch_dir(prefix)
    stranger = Path(first.parent, f"{prefix}stranger")
    stranger.mkdir()
    try:
        second = scratch_dir(prefix)
        assert first.exists() and second.exists() and stranger.exists()
        release(first)
        release(first)  # again: nothing more to do
        assert not first.exists() and second.exists()
        release(second)
        assert sweep(prefix) == [] and stranger.exists()
    finally:
        stranger.rmdir()
