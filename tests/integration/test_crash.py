"""A daemon SIGKILLed mid-recording: the file keeps everything but its last second,
``tether record recover`` makes it whole, and no process the daemon started outlives it.

One daemon (sim, camera on) is started and killed for the module; each test checks one
consequence.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from mcap.reader import make_reader

from controller.client import TetherClient
from controller.recording import read_messages, read_metadata
from tests.integration.conftest import wait_for
from tether.cli import main
from tether.daemon_process import DaemonProcess

STATE = "tether/panda/state"
RECORD_S = 3.0
DAEMON_ARGS = ["--backend", "sim", "--scene", "empty", "--pace", "realtime", "--camera-hz", "5"]


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, parent pid, start time [clock ticks]) of a process, None if it is gone."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat.rsplit(")", 1)[1].split()  # the name, in parentheses, may hold spaces
    return fields[0], int(fields[1]), int(fields[19])


def children(pid: int) -> list[tuple[int, int]]:
    """(pid, start time) of the processes whose parent is ``pid``, by scanning /proc (this
    kernel has no /proc/<pid>/task/*/children)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit() and (stat := _stat(int(entry))) is not None and stat[1] == pid:
            found.append((int(entry), stat[2]))
    return found


def alive(child: tuple[int, int]) -> bool:
    """Whether this very process (not a later one with its pid) still runs; a zombie that an
    init which does not reap leaves behind counts as gone."""
    stat = _stat(child[0])
    return stat is not None and stat[2] == child[1] and stat[0] != "Z"


@dataclass(frozen=True)
class Killed:
    path: Path  # the recording the daemon was writing
    killed_ns: int  # wall time just before the SIGKILL
    children: list[tuple[int, int]]  # the daemon's children just before it


@pytest.fixture(scope="module")
def killed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Killed]:
    folder = tmp_path_factory.mktemp("crash")
    daemon = DaemonProcess([*DAEMON_ARGS, "--record-dir", str(folder)]).start()
    kids: list[tuple[int, int]] = []
    try:
        with TetherClient(transport=daemon.transport, name="crash-test") as client:
            # The camera connects after the ready line: wait for its renderer process (and
            # multiprocessing's resource tracker beside it).
            wait_for(lambda: len(children(daemon.pid)) >= 2, 30.0, "the render worker")
            client.start_recording("crash.mcap", ["state", "events"], {"test": {"case": "kill"}})
            time.sleep(RECORD_S)
            kids = children(daemon.pid)
            killed_ns = time.time_ns()
            os.kill(daemon.pid, signal.SIGKILL)
            assert daemon.process is not None
            daemon.process.wait(10)
        yield Killed(folder / "crash.mcap", killed_ns, kids)
    finally:
        daemon.kill()
        for child in kids:  # whatever a failed test left running
            if alive(child):
                os.kill(child[0], signal.SIGKILL)


def test_a_killed_recording_is_recovered_up_to_a_second_before_the_kill(
    killed: Killed, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ValueError, match=r"cut off.*tether record recover"):
        read_metadata(killed.path)  # a RecordingError, not the mcap library's traceback
    out = tmp_path / "fixed.mcap"
    assert main(["record", "recover", str(killed.path), "--out", str(out)]) == 0
    report = capsys.readouterr().out
    assert f"{killed.path}: cut off" in report and f"{STATE}: " in report
    with out.open("rb") as stream:  # the default reader, as Foxglove and mcap's CLI read it
        reader = make_reader(stream)
        summary = reader.get_summary()
        count = sum(1 for _ in reader.iter_messages(topics=[STATE]))
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count >= count > 300  # seconds of it, on a loaded host
    # Log times follow the device clock; the headers' stamps are the wall clock.
    published_ns = [m.message.header.stamp.ToNanoseconds() for m in read_messages(out, [STATE])]
    assert killed.killed_ns - max(published_ns) <= 1_000_000_000
    # Nothing is missing before the cut: one state per 1 ms tick, from the first.
    seqs = [m.message.header.seq for m in read_messages(out, [STATE])]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    metadata = read_metadata(out)
    assert metadata["test"] == {"case": "kill"}
    assert metadata["tether.recording"]["scene"] == "empty"


def test_no_process_the_daemon_started_outlives_it(killed: Killed) -> None:
    assert len(killed.children) >= 2  # the render worker and the resource tracker
    deadline = time.monotonic() + 5.0
    while survivors := [c for c in killed.children if alive(c)]:
        if time.monotonic() > deadline:
            commands = [Path(f"/proc/{pid}/cmdline").read_bytes() for pid, _ in survivors]
            raise AssertionError(f"still running 5 s after the daemon's SIGKILL: {commands}")
        time.sleep(0.1)
