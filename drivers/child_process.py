"""What a device's helper process (a renderer, a camera's capture process) does about its
parent: it leaves at once when the parent is gone, however the parent ended. A SIGKILLed
daemon would otherwise leave it waiting forever, and with it multiprocessing's resource
tracker (which exits, unlinking the shared memory, once no process holds its pipe).

Polled rather than prctl(PR_SET_PDEATHSIG): that fires when the forking *thread* ends, and
these processes are started by whichever thread connects the device. An orphan is
re-parented, so its parent id changes.
"""

from __future__ import annotations

import os
import threading
import time

#: How often a helper process checks that its parent still lives [s].
PARENT_CHECK_S = 0.25


def _exit_without(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(PARENT_CHECK_S)
    os._exit(0)


def exit_with_parent(parent_pid: int) -> None:
    """Start a thread that ends this process when ``parent_pid`` is no longer its parent,
    wherever the main thread is (blocked in a lock a killed parent held, in a driver)."""
    threading.Thread(target=_exit_without, args=(parent_pid,), daemon=True).start()


def orphaned(parent_pid: int) -> bool:
    return os.getppid() != parent_pid
