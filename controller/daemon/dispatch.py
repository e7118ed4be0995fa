"""Queries to ``srv/*``: checked, routed to a lane, answered once, whatever happens.

Each service takes its own request message and answers its own reply message
(``tether.proto``); a refused request is answered with an ``Error`` as a zenoh error reply.

One pull-mode queryable on ``srv/**`` feeds a dispatcher thread, which hands each query to the
worker pool of its service's lane:

- ``stop`` has a lane of its own, so a stop never queues behind other work;
- ``quick`` services touch the loop for a tick or read state (a few ms, bounded by
  ``LOOP_TIMEOUT_S``);
- ``slow`` ones may take seconds (a gripper move, a world reload, a recording stopped at a
  device time), each with a bounded wait of its own.

Each lane takes at most its ``in_flight`` queries at once and answers "busy" beyond that, so a
flood of slow requests costs bounded threads and memory and never starves the other lanes.

A request is checked before its handler runs (``controller.protocol.wire``: its encoding, the
protocol version, the bytes, unknown fields; its ``client``; then its values by the handler).
Every request names its client in its last field (15), so a request cut short, or an empty
or random payload that happens to parse, is refused rather than run with defaults. A malformed
request, an unknown service, a bad value or a refused action gets an ``Error`` naming the field
and a REJECTED event; nothing of it is applied. Error replies carry no key, so zenoh delivers
them whatever the query's key: a wildcard such as ``srv/skill/*`` gets its answer too.

With mutual TLS every service key ends in the querier's identity, ``srv/<service>/<name>``,
which zenoh's access control lets only the certificate ``name`` use
(``controller.security.access``): the daemon then knows who asks from the key, and refuses a
request whose ``client`` says otherwise (docs/security.md, "Who is who").
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import zenoh
from google.protobuf.message import Message

from controller.daemon.events import EventPublisher
from controller.daemon.loop import LoopError
from controller.daemon.requests import CLIENT_NAME, RequestError, decode_request
from controller.daemon.skills.base import SkillSpecError
from controller.protocol import tether_pb2 as pb
from controller.protocol.wire import WireError, encoding_of
from drivers.errors import DriverError

#: A service handler: the checked request in, the reply out (raises to refuse).
Handler = Callable[[Any], Message]
#: Errors that mean "this request was refused" (anything else is a bug of ours).
REFUSALS = (RequestError, WireError, SkillSpecError, LoopError, ValueError, TimeoutError)
#: Query channel capacity: the dispatcher empties it at once, so it only absorbs bursts.
QUERY_CHANNEL = 64


@dataclass(frozen=True)
class Lane:
    """Args: workers: threads of the lane. in_flight: queries it takes at once (queued ones
    included) before it answers "busy"."""

    workers: int
    in_flight: int


LANES: dict[str, Lane] = {
    "stop": Lane(workers=2, in_flight=8),
    "quick": Lane(workers=4, in_flight=16),
    "slow": Lane(workers=3, in_flight=6),
}


@dataclass(frozen=True)
class Service:
    """``handler`` takes a checked ``request`` message (its ``client`` says who asks)."""

    handler: Handler
    request: type[Message]
    lane: str = "quick"


class _Pool:
    def __init__(self, name: str, lane: Lane) -> None:
        self.executor = ThreadPoolExecutor(lane.workers, thread_name_prefix=f"srv-{name}")
        self.slots = threading.BoundedSemaphore(lane.in_flight)


class Dispatcher:
    """Args:
    session: The daemon's zenoh session.
    prefix: ``tether/<robot>/srv/``.
    services: name (relative to ``prefix``) -> Service.
    events: Where REJECTED events go.
    extra_lanes: Lanes besides ``LANES`` that services name.
    identity_in_key: Every key ends in the querier's identity (with mutual TLS).
    """

    def __init__(
        self,
        session: zenoh.Session,
        prefix: str,
        services: Mapping[str, Service],
        events: EventPublisher,
        extra_lanes: Mapping[str, Lane] | None = None,
        identity_in_key: bool = False,
    ) -> None:
        self._prefix = prefix
        self._identity_in_key = identity_in_key
        self._services = dict(services)
        self._events = events
        lanes = LANES | dict(extra_lanes or {})
        unknown = {s.lane for s in self._services.values()} - set(lanes)
        if unknown:
            raise ValueError(f"lane: services name unknown lanes {sorted(unknown)}")
        self._pools = {name: _Pool(name, lane) for name, lane in lanes.items()}
        self._queryable = session.declare_queryable(
            prefix + "**", zenoh.handlers.FifoChannel(QUERY_CHANNEL)
        )
        self._queries = self._queryable.handler  # block on the channel (see controller.streams)
        self._thread = threading.Thread(target=self._dispatch, name="srv-dispatch", daemon=True)
        self._thread.start()

    @property
    def names(self) -> list[str]:
        return sorted(self._services)

    def _dispatch(self) -> None:
        while True:
            try:
                query = self._queries.recv()
            except zenoh.ZError:  # the queryable was undeclared: shutting down
                return
            key = str(query.key_expr)
            name = key.removeprefix(self._prefix) if key.startswith(self._prefix) else ""
            if not name or any(c in name for c in "*$"):
                reason = f"{key} is not a service key; services: {self._list()}"
                self._answer_error(query, "srv/unknown", RequestError("key", reason))
                continue
            who = ""
            if self._identity_in_key:
                name, _, who = name.rpartition("/")
                if not name or not CLIENT_NAME.fullmatch(who):
                    reason = (
                        f"{key}: with TLS a service key ends in the client's identity, "
                        f"srv/<service>/<name>; services: {self._list()}"
                    )
                    self._answer_error(query, "srv/unknown", RequestError("key", reason))
                    continue
            service = self._services.get(name)
            pool = self._pools[service.lane if service is not None else "quick"]
            if not pool.slots.acquire(blocking=False):
                self._answer_error(
                    query, "srv/" + name, RequestError("", "busy: too many requests")
                )
                continue
            try:
                pool.executor.submit(self._handle, query, key, name, who, service, pool)
            except RuntimeError:  # the pool is shut down
                pool.slots.release()
                return

    def _list(self) -> str:
        return ", ".join(self.names)

    def _handle(
        self,
        query: zenoh.Query,
        key: str,
        name: str,
        who: str,
        service: Service | None,
        pool: _Pool,
    ) -> None:
        source = f"srv/{name}" if service is not None else "srv/unknown"
        try:
            try:
                if service is None:
                    raise RequestError("service", f"no service {name!r}; services: {self._list()}")
                payload = query.payload.to_bytes() if query.payload is not None else b""
                request = decode_request(service.request, payload, query.encoding)
                claimed = getattr(request, "client", "")
                if who and claimed != who:
                    raise RequestError(
                        "client",
                        f"{claimed[:100]!r}, but the key (and so the certificate) names {who}",
                    )
                reply = service.handler(request)
            except DriverError as exc:
                self._answer_error(query, "", RequestError(getattr(exc, "field", ""), str(exc)))
                return
            except REFUSALS as exc:
                field = str(getattr(exc, "field", "") or "")
                reason = getattr(exc, "reason", None) or str(exc) or type(exc).__name__
                self._answer_error(query, source, RequestError(field, reason))
                return
            self._answer(query, key, reply)
        except Exception as exc:  # a bug in one service must not take the dispatcher down
            self._answer_error(query, "", RequestError("", f"internal error: {exc!r}"))
        finally:
            pool.slots.release()

    def _answer(self, query: zenoh.Query, key: str, reply: Message) -> None:
        try:
            query.reply(key, reply.SerializeToString(), encoding=encoding_of(type(reply)))
        except zenoh.ZError:
            pass  # the querier went away
        finally:
            query.drop()

    def _answer_error(self, query: zenoh.Query, source: str, error: RequestError) -> None:
        """An Error as a zenoh error reply, and a REJECTED event from ``source`` (if any)."""
        if source:
            self._events.reject(source, error.field, error.reason)
        message = pb.Error(reason=error.reason, field=error.field)
        try:
            query.reply_err(message.SerializeToString(), encoding=encoding_of(pb.Error))
        except zenoh.ZError:
            pass
        finally:
            query.drop()

    def close(self) -> None:
        self._queryable.undeclare()
        self._thread.join(2.0)
        for pool in self._pools.values():
            pool.executor.shutdown(wait=False, cancel_futures=True)
