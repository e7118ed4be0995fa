"""Scratch folders that a killed process does not leave behind for good.

A trial worker removes its folders when it is closed, but a worker that is killed (a lost
Ray worker, an out-of-memory kill) never gets to. So each folder holds an ``.owner`` file
that its process keeps locked (``flock``) while it lives; the kernel drops that lock when
the process dies, however it dies. Making a folder first removes the folders of its kind
whose lock is free. A lock, not a PID: a PID can be reused, and from another PID namespace
(a container sharing ``/tmp``) a live process' PID cannot be seen at all.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
from pathlib import Path

OWNER = ".owner"
#: The lock's file of each folder made here and not yet released, open for the process' life.
_held: dict[Path, int] = {}


def scratch_dir(prefix: str) -> Path:
    """A new folder in the temporary folder, named ``prefix`` and a random part, held by this
    process until ``release``. Folders of the same prefix that no live process holds are
    removed first."""
    sweep(prefix)
    path = Path(tempfile.mkdtemp(prefix=prefix))
    fd = os.open(path / OWNER, os.O_CREAT | os.O_RDWR | os.O_CLOEXEC, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    _held[path] = fd
    return path


def release(path: Path) -> None:
    """Remove ``path`` (made by ``scratch_dir``) and give up its lock. Idempotent."""
    shutil.rmtree(path, ignore_errors=True)
    fd = _held.pop(path, None)
    if fd is not None:
        os.close(fd)


def sweep(prefix: str) -> list[Path]:
    """Remove the folders named ``prefix``… whose owner has died; returns them. A folder
    without an ``.owner`` file is left alone: it is being made, or is not one of these."""
    removed = []
    for folder in Path(tempfile.gettempdir()).glob(f"{prefix}*"):
        try:
            fd = os.open(folder / OWNER, os.O_RDWR | os.O_CLOEXEC)
        except OSError:  # no owner file (or no longer there): not ours to judge
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:  # its process is alive
            continue
        else:
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
        finally:
            os.close(fd)
    return removed
