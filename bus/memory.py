"""`InMemoryBus`: the synchronous, deterministic bus for tests and in-process pipelines.

Buses that share an `InMemoryNetwork` see each other's messages, as processes sharing a Zenoh router would. Delivery
is synchronous and in subscription order: `publish` returns after every matching callback has run, and `query`
returns the handler's reply (or raises `QueryTimeout` at once when no server exists, and after a handler that took
longer than the timeout). Every message still goes
through the real codec and attachment, so a type error or an unencodable field shows in a unit test exactly as it
would on Zenoh.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from bus.base import BusBase, RawQuery, RawReply, RawSample
from bus.keys import key_matches
from schemas.topics import Delivery


@dataclass
class _Entry:
    key_expr: str
    callback: Callable
    network: "InMemoryNetwork"
    table: list
    closed: bool = False

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            with self.network.lock:
                if self in self.table:
                    self.table.remove(self)


@dataclass
class InMemoryNetwork:
    """The shared medium of a group of `InMemoryBus` instances (one per worker, as on a real network).

    Attributes:
        subscriptions: Live raw subscriptions, in declaration order.
        queryables: Live raw queryables, in declaration order.
        alive: Liveliness keys currently declared.
        delivered: Samples delivered so far (a counter tests can wait on).
    """

    subscriptions: list = field(default_factory=list)
    queryables: list = field(default_factory=list)
    alive: dict = field(default_factory=dict)
    delivered: int = 0
    lock: threading.RLock = field(default_factory=threading.RLock)


@dataclass
class _AliveToken:
    key: str
    network: "InMemoryNetwork"

    def close(self) -> None:
        with self.network.lock:
            self.network.alive.pop(self.key, None)


@dataclass
class _Query:
    key: str
    payload: bytes
    attachment: bytes | None
    replies: list = field(default_factory=list)

    def reply(self, payload: bytes, attachment: bytes | None) -> None:
        self.replies.append(RawReply(bytes(payload), False, attachment))

    def reply_error(self, payload: bytes) -> None:
        self.replies.append(RawReply(bytes(payload), True))

    def finish(self) -> None:
        """Nothing to send: the query returns when the server's callback does."""


class InMemoryBus(BusBase):
    """A `Bus` whose transport is a list of callbacks.

    Args:
        cell: The cell this bus publishes in.
        source: Name written into every header this bus publishes.
        network: The medium shared with other buses; a new private one by default.
    """

    def __init__(self, cell: str = "test", source: str = "test", network: InMemoryNetwork | None = None) -> None:
        super().__init__(cell, source)
        self.network = network if network is not None else InMemoryNetwork()
        self._start()

    def _put(self, key: str, payload: bytes, encoding: str, attachment: bytes | None, delivery: Delivery) -> None:
        sample = RawSample(key, bytes(payload), encoding, attachment, time.time_ns())
        with self.network.lock:
            targets = [s for s in self.network.subscriptions if key_matches(s.key_expr, key)]
        for subscription in targets:
            if not subscription.closed:
                self.network.delivered += 1
                subscription.callback(sample)

    def _subscribe_raw(self, key_expr: str, callback: Callable[[RawSample], None]) -> _Entry:
        entry = _Entry(key_expr, callback, self.network, self.network.subscriptions)
        with self.network.lock:
            self.network.subscriptions.append(entry)
        return entry

    def _serve_raw(self, key: str, callback: Callable[[RawQuery], None]) -> _Entry:
        entry = _Entry(key, callback, self.network, self.network.queryables)
        with self.network.lock:
            self.network.queryables.append(entry)
        return entry

    def _get_raw(self, key: str, payload: bytes, attachment: bytes | None, timeout_s: float) -> list[RawReply]:
        with self.network.lock:
            servers = [q for q in self.network.queryables if key_matches(q.key_expr, key) or key_matches(key, q.key_expr)]
        query = _Query(key, bytes(payload), attachment)
        started = time.monotonic()
        for server in servers:
            server.callback(query)
        # Same contract as Zenoh: a reply later than the timeout is no reply.
        return query.replies if time.monotonic() - started <= timeout_s else []

    def _has_subscribers(self, key: str) -> bool:
        with self.network.lock:
            return any(key_matches(s.key_expr, key) for s in self.network.subscriptions)

    def _declare_alive(self, key: str) -> "_AliveToken":
        with self.network.lock:
            self.network.alive[key] = True
        return _AliveToken(key, self.network)

    def _alive(self, key_expr: str, timeout_s: float) -> list[str]:
        with self.network.lock:
            return [k for k in self.network.alive if key_matches(key_expr, k)]

    def _close(self) -> None:
        """Nothing to release beyond the handles `BusBase.close` closed."""
