"""The command lease: one client at a time may move the arm (docs/protocol.md, "The command
lease").

A client takes the lease with ``srv/control/acquire``. While it holds it, the commands of
every other client (twists, mode requests, skill starts, gripper moves) are refused with
"controlled by NAME"; stops are never refused, whoever sends them. The holder's own commands
renew the lease, and it lapses after ``lapse_s`` of silence, so a client that dies or loses
its link gives the arm back by itself. While a skill the holder started runs, the lease
does not lapse: that skill is the holder's command in progress.

When nobody holds the lease, any client may command, as before there was a lease: a twist
stream then belongs to its streamer until it lapses (``controller.daemon.watchdog``).

Times are a monotonic wall clock: the lease measures a client's silence, which the network
and the client's host decide, not the device clock. Thread-safe: the loop thread checks
twists, the service threads everything else.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

#: How long the lease lasts after the holder's last command, by default [s]: several twist
#: deadlines (100 ms by default), so a stream with a late packet or two keeps it.
DEFAULT_LAPSE_S = 0.5
#: The bounds of a configured lapse [s].
MIN_LAPSE_S, MAX_LAPSE_S = 0.05, 60.0


@dataclass(frozen=True)
class Grant:
    """What ``acquire`` answers: the holder, and whether it held the lease already."""

    holder: str
    lapse_s: float
    renewed: bool


class LeaseHeldError(ValueError):
    """A client's command was refused: another client holds the lease (``field`` and
    ``reason`` as a request's errors have them)."""

    def __init__(self, holder: str, left_s: float, detail: str = "") -> None:
        detail = detail or (
            f"its lease lapses in {left_s * 1e3:.0f} ms unless it commands again, "
            "or when it releases it"
        )
        super().__init__(f"the arm is controlled by {holder} ({detail})")
        self.holder = holder
        self.reason = str(self)
        self.field = "client"


class CommandLease:
    """Args:
    lapse_s: How long the lease lasts after the holder's last command [s].
    clock: Monotonic seconds (tests pass their own).
    """

    def __init__(
        self, lapse_s: float = DEFAULT_LAPSE_S, clock: Callable[[], float] = time.monotonic
    ) -> None:
        if not MIN_LAPSE_S <= lapse_s <= MAX_LAPSE_S:
            raise ValueError(f"lapse_s: {lapse_s} outside [{MIN_LAPSE_S}, {MAX_LAPSE_S}]")
        self.lapse_s = lapse_s
        self._clock = clock
        self._lock = threading.Lock()
        self._holder = ""
        self._expires = 0.0
        self._busy: list[Callable[[], bool]] = []

    def _current(self, now: float) -> str:
        """The holder at ``now``, after any lapse (call with the lock held)."""
        if self._holder and now >= self._expires:
            self._busy = [busy for busy in self._busy if busy()]
            if self._busy:  # the holder's skill (or gripper move) is still under way
                self._expires = now + self.lapse_s
            else:
                self._holder = ""
        return self._holder

    @property
    def holder(self) -> str:
        """Who holds the lease now ("" when nobody does)."""
        with self._lock:
            return self._current(self._clock())

    def acquire(self, client: str) -> Grant:
        """Give ``client`` the lease, or renew it; raises LeaseHeldError while another holds it."""
        with self._lock:
            now = self._clock()
            holder = self._current(now)
            if holder and holder != client:
                raise LeaseHeldError(holder, self._expires - now)
            if holder != client:
                self._busy = []
            self._holder, self._expires = client, now + self.lapse_s
            return Grant(client, self.lapse_s, renewed=holder == client)

    def release(self, client: str) -> bool:
        """``client`` gives the lease back; False if it did not hold it."""
        with self._lock:
            if self._current(self._clock()) != client:
                return False
            self._holder, self._busy = "", []
            return True

    def command(self, client: str) -> None:
        """A command of ``client`` is about to be applied: refused (LeaseHeldError) while
        another client holds the lease; renews it when ``client`` holds it; allowed, and
        nothing held, when nobody does."""
        with self._lock:
            now = self._clock()
            holder = self._current(now)
            if not holder:
                return
            if holder != client:
                raise LeaseHeldError(holder, self._expires - now)
            self._expires = now + self.lapse_s

    def hold_while(self, client: str, busy: Callable[[], bool]) -> None:
        """While ``busy()`` (a skill ``client`` started runs, its gripper move is under way),
        its lease does not lapse. Nothing happens when ``client`` does not hold the lease."""
        with self._lock:
            if self._current(self._clock()) == client:
                self._busy = [*(b for b in self._busy if b()), busy]
