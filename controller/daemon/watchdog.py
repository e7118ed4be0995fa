"""The command watchdog: a streamed twist is good until its deadline, then the robot holds.

Zenoh's liveliness lease (~10 s) is far too slow for safety, so the daemon judges a stream by
its own deadlines (docs/protocol.md, "Streamed twists"). Times are the loop's clock: the
device clock (sim time in sim, robot time on the Panda), checked once per tick, so the hold
begins on the first tick at or after the deadline.

A live stream belongs to the client that started it: another client's twists are refused
until it lapses, so no client takes the arm from another by sending a larger sequence number.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Expiry:
    """What the watchdog reports when a stream goes stale (all times device clock [s])."""

    client: str
    last_seq: int
    received_s: float
    deadline_s: float
    tripped_s: float
    previous_tick_s: float

    @property
    def late_s(self) -> float:
        """How long after the deadline the hold began (less than one tick by construction)."""
        return self.tripped_s - self.deadline_s

    def as_dict(self) -> dict[str, float | int | str]:
        return {
            "client": self.client,
            "last_seq": self.last_seq,
            "received_s": self.received_s,
            "deadline_s": self.deadline_s,
            "tripped_s": self.tripped_s,
            "previous_tick_s": self.previous_tick_s,
            "late_ms": self.late_s * 1e3,
        }


class CommandWatchdog:
    """Tracks the live stream: its owner, its newest accepted command and its deadline.

    Sequence numbers must increase within a live stream. Once a stream has lapsed, any client
    with any sequence number starts a new one, so a client that restarts (or a second client)
    is not locked out by the first one's counter.
    """

    def __init__(self) -> None:
        self.owner = ""
        self._seq = 0
        self._received_s = 0.0
        self._deadline_s = float("-inf")
        self._previous_tick_s = float("-inf")
        self.armed = False

    def live(self, now_s: float) -> bool:
        """Whether a stream is live at ``now_s``."""
        return self.armed and now_s < self._deadline_s

    def refusal(self, client: str, seq: int, now_s: float) -> tuple[str, str] | None:
        """(field, reason) why command ``seq`` of ``client`` cannot join the stream at
        ``now_s``, or None if it may."""
        if not self.live(now_s) or not self.owner:
            return None
        if client != self.owner:
            left_ms = (self._deadline_s - now_s) * 1e3
            return (
                "client",
                f"the twist stream is controlled by {self.owner} (it lapses {left_ms:.0f} ms "
                "after its last command)",
            )
        if seq <= self._seq:
            return "seq", f"{seq} is not after {self._seq}, the stream's last"
        return None

    def accept(self, client: str, seq: int, now_s: float, deadline_s: float) -> None:
        """Command ``seq`` of ``client`` taken at ``now_s``; good for ``deadline_s`` more
        seconds. An empty ``client`` arms the watchdog for whoever streams first."""
        self.owner = client
        self._seq = seq
        self._received_s = now_s
        self._deadline_s = now_s + deadline_s
        self.armed = True

    def check(self, now_s: float) -> Expiry | None:
        """Call once per tick: the expiry if the deadline passed (then disarmed), else None."""
        previous = self._previous_tick_s
        self._previous_tick_s = now_s
        if not self.armed or now_s < self._deadline_s:
            return None
        self.disarm()
        return Expiry(self.owner, self._seq, self._received_s, self._deadline_s, now_s, previous)

    def disarm(self) -> None:
        self.armed = False
