"""A 1 kHz counter: a thread that sleeps to each 1 ms slot and counts the slots it woke
within. Inside the daemon's process it says how much of the interpreter lock the loop leaves
to the daemon's other threads; run alone in a process of its own beside it, it says what the
host leaves any 1 kHz thread (on a 2-core VM with franky-sim's physics, the loop and the I/O
process all busy, that is the floor the daemon's counter is read against).

Run as ``python -m tether.bench.slot_counter SECONDS``; prints one JSON object.
"""

from __future__ import annotations

import json
import sys
import threading
import time


class SlotCounter:
    """A thread's 1 kHz schedule: it sleeps to each 1 ms slot and counts the slots it woke
    within (a slot it overran is lost, and the schedule moves on)."""

    PERIOD_S = 0.001

    def __init__(self) -> None:
        self._stopping = threading.Event()
        self.kept = 0
        self.slots = 0

    def run(self) -> None:
        began = time.perf_counter()
        slot = 0
        while not self._stopping.is_set():
            slot += 1
            due = began + slot * self.PERIOD_S
            delay = due - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            late = time.perf_counter() - due
            if late < self.PERIOD_S:
                self.kept += 1
            else:  # overran: the slots it slept through are lost
                slot += int(late / self.PERIOD_S)
            self.slots = slot

    def stop(self) -> None:
        self._stopping.set()

    def report(self) -> dict[str, float | int]:
        kept = self.kept / self.slots if self.slots else float("nan")
        return {"slots": self.slots, "kept": self.kept, "kept_fraction": round(kept, 4)}


def count_for(seconds: float) -> dict[str, float | int]:
    """Count ``seconds`` of slots on a thread of this process; return the report."""
    counter = SlotCounter()
    timer = threading.Timer(seconds, counter.stop)
    timer.start()
    counter.run()
    return counter.report()


if __name__ == "__main__":
    print(json.dumps(count_for(float(sys.argv[1]))))
