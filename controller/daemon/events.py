"""The ``events`` topic: skill progress, safety stops, watchdog holds, rejected commands.

Any thread may publish. Rejections are rate-limited per source (a client flooding garbage
must not flood the event stream or the loop): past the budget they are counted, and the next
event that goes out reports how many were suppressed.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

from controller.daemon.ports import Kind, RejectBudget
from controller.protocol import tether_pb2 as pb
from controller.protocol.codec import header

__all__ = ["EventPublisher", "Kind"]
REJECT_BURST = RejectBudget.BURST

Sink = Callable[[bytes, int], None]


def _json(details: Mapping[str, Any] | None) -> str:
    if not details:
        return ""
    try:
        return json.dumps(details, default=str, allow_nan=True)
    except (TypeError, ValueError) as exc:
        return json.dumps({"unserialisable_details": str(exc)})


class EventPublisher:
    """Args:
    sink: Called with (serialized Event, device time [ns]) for each event (zenoh put,
        recorder).
    clock: Device clock [s] for the event header.
    """

    def __init__(self, sink: Sink, clock: Callable[[], float]) -> None:
        self._sink = sink
        self._clock = clock
        self._lock = threading.Lock()
        self._seq = 0
        self._budget = RejectBudget()
        self.published = 0

    def publish(
        self,
        kind: int,
        source: str,
        message: str,
        details: Mapping[str, Any] | None = None,
        time_s: float | None = None,
    ) -> None:
        """``time_s``: the device time the event happened at (default: now)."""
        with self._lock:
            self._seq += 1
            device_s = self._clock() if time_s is None else time_s
            event = pb.Event(
                header=header(self._seq, device_s, time.time_ns()),
                kind=kind,  # type: ignore[arg-type]
                source=source,
                message=message,
                details_json=_json(details),
            )
            data = event.SerializeToString()
            self.published += 1
        self._sink(data, round(device_s * 1e9))

    def reject(
        self, source: str, field: str, reason: str, extra: Mapping[str, Any] | None = None
    ) -> None:
        """A REJECTED event for a command or request, within the per-source budget."""
        event = self._budget.rejection(source, field, reason, extra)
        if event is not None:
            self.publish(Kind.REJECTED, source, *event)
