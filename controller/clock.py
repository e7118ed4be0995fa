"""Which wall clock this process reads: its kernel's boot id (Linux).

Processes that read the same boot id run on one kernel and share its ``CLOCK_REALTIME``, so
a client that reads the daemon's id stamps with its own clock, with no offset to estimate
(docs/protocol.md, Clocks). On the daemon's host an estimate would only add its error:
Cristian's method over a loaded host's ``srv/time`` round trip was off by up to 0.5 ms.
"""

from __future__ import annotations

import functools
from pathlib import Path

BOOT_ID = Path("/proc/sys/kernel/random/boot_id")


@functools.cache
def clock_id() -> str:
    """This kernel's boot id, or "" where there is none to read (not Linux): "" matches no
    daemon's, so such a client estimates its offset."""
    try:
        return BOOT_ID.read_text().strip()
    except OSError:
        return ""
