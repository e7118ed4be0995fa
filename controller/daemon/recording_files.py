"""The daemon's recordings folder: requests name a recording, they never give a path.

A client reaches the daemon over the network, and the daemon may run as root on the robot PC,
so a recording request must not be able to write (or overwrite) any file it likes. It names
a file in the folder the daemon was configured with (``--record-dir``): one path component of
letters, digits, ``.``, ``_`` and ``-``, not starting with a dot, ending in ``.mcap``. The
file is created in that folder only (no folders are made, no symlink is followed out of it),
and ``record/fetch`` hands finished files to clients piece by piece, so a client on another
host gets its recording too.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from controller.daemon.requests import RequestError

NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]{0,122}\.mcap")
#: Largest piece of a file one ``record/fetch`` reply carries [bytes].
MAX_PIECE_BYTES = 1 << 20


def default_record_dir() -> Path:
    """``$XDG_DATA_HOME/tether/recordings`` (``~/.local/share/tether/recordings``)."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "tether" / "recordings"


class RecordingFolder:
    """Args: root: the folder (created if missing)."""

    def __init__(self, root: Path) -> None:
        root.mkdir(parents=True, exist_ok=True)
        self.root = root.resolve()

    def path(self, name: object, field: str = "name") -> Path:
        """The file of recording ``name``; raises RequestError naming ``field``."""
        if not isinstance(name, str) or not NAME.fullmatch(name):
            raise RequestError(
                field,
                f"{str(name)[:200]!r} is not a recording name: letters, digits, '.', '_' and "
                "'-', ending in .mcap (no folders: recordings live in the daemon's --record-dir)",
            )
        path = self.root / name
        if path.is_symlink() or path.resolve().parent != self.root:
            raise RequestError(field, f"{name!r} leads out of the recordings folder")
        return path

    def listing(self) -> list[tuple[str, int]]:
        """(name, size [bytes]) of the finished and running recordings in the folder."""
        return [
            (p.name, p.stat().st_size)
            for p in sorted(self.root.glob("*.mcap"))
            if p.is_file() and not p.is_symlink()
        ]

    def piece(self, name: str, offset: int, length: int) -> tuple[bytes, int]:
        """(up to ``length`` bytes of ``name`` from ``offset``, the file's size)."""
        path = self.path(name)
        try:
            with path.open("rb") as f:
                size = os.fstat(f.fileno()).st_size
                if offset > size:
                    raise RequestError("offset", f"{offset} is past the end ({size} bytes)")
                f.seek(offset)
                return f.read(min(length, MAX_PIECE_BYTES)), size
        except FileNotFoundError:
            raise RequestError("name", f"no recording {name!r} in {self.root}") from None
