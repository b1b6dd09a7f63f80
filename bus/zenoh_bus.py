"""`ZenohBus`: the `Bus` over Eclipse Zenoh, between processes and machines. The only module that imports zenoh.

Sessions are configured explicitly: mode (``client`` to a router, ``peer``, or ``router``), connect and listen
endpoints, multicast scouting off (nothing is discovered that was not named), shared memory on, so payloads over a
few KiB between processes on one host travel through shared memory instead of TCP.

Start-up: through a router (client mode), a publisher whose `wait_for_subscribers` returned True delivers from its
first sample on. Between two peers connected directly, Zenoh may report a match a moment before the route carries
samples, so the first samples of a brand-new peer-to-peer route can be lost; handshake (wait for a reply or a
counted sample) when that matters.

Publishers on RELIABLE topics use reliable transport with congestion control BLOCK (a slow subscriber slows the
publisher, nothing is dropped); LATEST topics use DROP and express delivery. Subscriber and queryable callbacks run
on Zenoh's threads: hand heavy work to a queue of your own (the recorder does).
"""

from __future__ import annotations

import json
import logging
import os
import queue
import threading
import time
from dataclasses import dataclass
from typing import Callable

import zenoh

from bus.base import BusBase, RawQuery, RawReply, RawSample
from bus.codec import ENCODING_JSON
from bus.errors import BusError
from schemas.topics import Delivery

log = logging.getLogger("pushlab.bus.zenoh")
CLOSE_WAIT_S = 5.0  # how long closing waits for puts in progress

_log_initialised = False
_log_lock = threading.Lock()
_sessions_opened = 0  # in this process, closed or not: Zenoh's runtime threads outlive every session


def _init_zenoh_logging() -> None:
    global _log_initialised
    with _log_lock:
        if not _log_initialised:
            zenoh.init_log_from_env_or("error")
            _log_initialised = True


# How long a BLOCK publication may wait for room before Zenoh gives up on the link (Zenoh's default is 5 s). A
# recorder whose disk stalls for a few seconds under writeback must slow its publishers, not lose its link.
BLOCK_TIMEOUT_S = 60.0


ZENOH_DEFAULT_POOL_BYTES = 16 * 2**20


def shared_memory_pool_bytes(requested_mb: float | None) -> int | None:
    """The shared-memory pool a session gets for ``requested_mb`` MiB: at most a quarter of ``/dev/shm``'s free space
    (a pool larger than the file system under it fails when its pages are touched, not when it is made: a
    container's 64 MB ``/dev/shm``). None, for Zenoh's own default: none requested, no ``/dev/shm``, or a quarter
    of its free space is under Zenoh's default.
    """
    if requested_mb is None:
        return None
    try:
        stats = os.statvfs("/dev/shm")
    except OSError:
        return None
    quarter = stats.f_bavail * stats.f_frsize // 4
    if quarter < ZENOH_DEFAULT_POOL_BYTES:
        return None
    return int(min(requested_mb * 2**20, quarter))


def zenoh_config(mode: str, connect: list[str], listen: list[str], shared_memory: bool = True,
                 block_timeout_s: float = BLOCK_TIMEOUT_S, shared_memory_pool_mb: float | None = None) -> zenoh.Config:
    """A Zenoh config with explicit endpoints, multicast scouting off and shared memory as asked.

    Args:
        mode: ``client``, ``peer`` or ``router``.
        connect: Endpoints to connect to (``tcp/127.0.0.1:7447``).
        listen: Endpoints to listen on. An empty list means "listen nowhere" for peers and clients (Zenoh's own
            default would listen on every interface).
        shared_memory: Use shared memory for large payloads between processes on one host.
        block_timeout_s: How long a blocked RELIABLE publication waits before Zenoh closes the link.
        shared_memory_pool_mb: The session's shared-memory pool, within what ``/dev/shm`` holds
            (`shared_memory_pool_bytes`); None for Zenoh's 16 MiB.
    """
    if mode not in ("client", "peer", "router"):
        raise BusError(f"unknown zenoh mode {mode!r}: use client, peer or router")
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("transport/shared_memory/enabled", json.dumps(bool(shared_memory)))
    pool_bytes = shared_memory_pool_bytes(shared_memory_pool_mb) if shared_memory else None
    if pool_bytes is not None:
        config.insert_json5("transport/shared_memory/transport_optimization/pool_size", str(pool_bytes))
    config.insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close",
                        str(int(block_timeout_s * 1e6)))
    if mode == "client":
        # Fail fast with a clear error when no router answers instead of retrying forever.
        config.insert_json5("connect/timeout_ms", "5000")
        config.insert_json5("connect/exit_on_failure", "true")
    return config


def open_session(mode: str, connect: list[str], listen: list[str], shared_memory: bool = True,
                 shared_memory_pool_mb: float | None = None) -> zenoh.Session:
    """Opens a Zenoh session (see `zenoh_config`); raises `BusError` naming the endpoints when it cannot."""
    global _sessions_opened
    _init_zenoh_logging()
    try:
        session = zenoh.open(zenoh_config(mode, connect, listen, shared_memory,
                                          shared_memory_pool_mb=shared_memory_pool_mb))
    except zenoh.ZError as error:
        raise BusError(f"cannot open a zenoh {mode} session (connect={connect}, listen={listen}): {error}") from None
    _sessions_opened += 1
    return session


def sessions_opened() -> int:
    """How many Zenoh sessions this process has opened. Once one has, Zenoh's native runtime threads live until the
    process ends, and the interpreter's finalization races them (see `workers.cli.console_main`)."""
    return _sessions_opened


def routers_reachable(session: zenoh.Session) -> int:
    """How many routers the session is connected to."""
    return len(session.info.routers_zid())


class _QueryThreads:
    """Runs every query's handler on a thread of its own, as many at once as queries are in flight (a behaviour's
    handler runs for a minute and holds no other query back), reusing the threads that are idle: starting a thread
    cost 0.7 ms of a 2-core machine's score query (measured), handing work to a waiting one a fraction of that.

    One per process, shared by its buses. Its daemon threads stay, idle, for the process's life: as many as queries
    were ever in flight at once.
    """

    def __init__(self) -> None:
        self._tasks: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._idle = 0  # threads waiting for a task (or about to), no task promised to them yet

    def submit(self, task: Callable[[], None]) -> None:
        with self._lock:
            start = self._idle == 0
            if not start:
                self._idle -= 1
        self._tasks.put(task)
        if start:
            threading.Thread(target=self._serve, name="zenoh query handler", daemon=True).start()

    def _serve(self) -> None:
        while True:
            task = self._tasks.get()
            try:
                task()
            except Exception:  # noqa: BLE001 - a handler's error is the bus's to report; the thread serves on
                log.exception("a query's handler raised")
            with self._lock:
                self._idle += 1


_query_threads = _QueryThreads()


@dataclass
class _ZenohQuery:
    key: str
    payload: bytes
    attachment: bytes | None
    query: zenoh.Query

    def reply(self, payload: bytes, attachment: bytes | None) -> None:
        self.query.reply(self.key, payload, encoding=ENCODING_JSON, attachment=attachment)

    def reply_error(self, payload: bytes) -> None:
        self.query.reply_err(payload, encoding=ENCODING_JSON)

    def finish(self) -> None:
        """Drops the query, which sends Zenoh's final reply (dropping it again is a no-op)."""
        self.query.drop()


class _Undeclarable:
    def __init__(self, entity) -> None:
        self._entity = entity

    def close(self) -> None:
        entity, self._entity = self._entity, None
        if entity is not None:
            entity.undeclare()


class ZenohBus(BusBase):
    """A `Bus` on a Zenoh session.

    Args:
        cell: The cell this bus publishes in.
        source: Name written into every header this bus publishes.
        mode: ``client`` (to a router, the default), ``peer`` or ``router``.
        connect: Endpoints to connect to.
        listen: Endpoints to listen on (none by default).
        shared_memory: Use shared memory for large payloads on one host.
        shared_memory_pool_mb: The session's shared-memory pool (None: Zenoh's 16 MiB); a publisher of camera
            frames asks for `bus.config.FRAME_PUBLISHER_POOL_MB`.
    """

    def __init__(self, cell: str, source: str, *, mode: str = "client", connect: list[str] | None = None,
                 listen: list[str] | None = None, shared_memory: bool = True,
                 shared_memory_pool_mb: float | None = None) -> None:
        super().__init__(cell, source)
        self.mode = mode
        self.session = open_session(mode, connect or [], listen or [], shared_memory, shared_memory_pool_mb)
        self._publishers: dict[tuple[str, Delivery], zenoh.Publisher] = {}
        self._publishers_lock = threading.Lock()
        # Puts in progress: closing waits for them, since undeclaring a publisher another thread is putting on
        # fails ("Already borrowed") and took a worker's exit status with it.
        self._puts = threading.Condition()
        self._puts_in_flight = 0
        self._start()

    def _publisher(self, key: str, delivery: Delivery) -> zenoh.Publisher:
        publisher = self._publishers.get((key, delivery))
        if publisher is None:
            with self._publishers_lock:
                publisher = self._publishers.get((key, delivery))
                if publisher is None:
                    reliable = delivery is Delivery.RELIABLE
                    publisher = self.session.declare_publisher(
                        key,
                        congestion_control=zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP,
                        reliability=zenoh.Reliability.RELIABLE if reliable else zenoh.Reliability.BEST_EFFORT,
                        express=not reliable,
                    )
                    self._publishers[(key, delivery)] = publisher
        return publisher

    def _put(self, key: str, payload: bytes, encoding: str, attachment: bytes | None, delivery: Delivery) -> None:
        with self._puts:
            self._check_open()
            self._puts_in_flight += 1
        try:
            self._publisher(key, delivery).put(payload, encoding=encoding, attachment=attachment)
        finally:
            with self._puts:
                self._puts_in_flight -= 1
                self._puts.notify_all()

    def _subscribe_raw(self, key_expr: str, callback: Callable[[RawSample], None]) -> _Undeclarable:
        def on_sample(sample: zenoh.Sample) -> None:
            attachment = sample.attachment
            callback(RawSample(str(sample.key_expr), sample.payload.to_bytes(), str(sample.encoding),
                               attachment.to_bytes() if attachment is not None else None, time.time_ns()))

        return _Undeclarable(self.session.declare_subscriber(key_expr, on_sample))

    def _serve_raw(self, key: str, callback: Callable[[RawQuery], None]) -> _Undeclarable:
        def answer(query: zenoh.Query) -> None:
            with query:  # the final reply is sent when the query is dropped: by `finish`, or here if the bus did not
                payload = query.payload
                attachment = query.attachment
                callback(_ZenohQuery(key, payload.to_bytes() if payload is not None else b"",
                                     attachment.to_bytes() if attachment is not None else None, query))

        def on_query(query: zenoh.Query) -> None:
            # Each query is answered on a thread of its own: a long handler (a behaviour runs for a minute) must
            # not hold Zenoh's callback thread, which also delivers the samples that handler waits for.
            _query_threads.submit(lambda: answer(query))

        return _Undeclarable(self.session.declare_queryable(key, on_query, complete=True))

    def _get_raw(self, key: str, payload: bytes, attachment: bytes | None, timeout_s: float) -> list[RawReply]:
        replies = self.session.get(key, payload=payload, encoding=ENCODING_JSON, attachment=attachment,
                                   timeout=timeout_s)
        for reply in replies:
            if reply.ok is not None:
                att = reply.ok.attachment
                return [RawReply(reply.ok.payload.to_bytes(), False, att.to_bytes() if att is not None else None)]
            error = reply.err
            if str(error.encoding) != ENCODING_JSON and error.payload.to_bytes() == b"Timeout":
                continue  # Zenoh's own timeout marker (encoding zenoh/string), not a server's error reply
            return [RawReply(error.payload.to_bytes(), True)]
        return []

    def _has_subscribers(self, key: str) -> bool:
        return self._publisher(key, Delivery.RELIABLE).matching_status

    def _declare_alive(self, key: str) -> _Undeclarable:
        return _Undeclarable(self.session.liveliness().declare_token(key))

    def _alive(self, key_expr: str, timeout_s: float) -> list[str]:
        return [str(reply.ok.key_expr) for reply in self.session.liveliness().get(key_expr, timeout=timeout_s)
                if reply.ok is not None]

    def _close(self) -> None:
        with self._puts:  # `close` has marked the bus closed: no put starts after this
            if not self._puts.wait_for(lambda: self._puts_in_flight == 0, timeout=CLOSE_WAIT_S):
                log.warning("closing with %d puts still in progress after %g s", self._puts_in_flight, CLOSE_WAIT_S)
        with self._publishers_lock:
            publishers, self._publishers = list(self._publishers.values()), {}
        for publisher in publishers:
            try:
                publisher.undeclare()
            except RuntimeError as error:  # still in use by a put that outlived the wait: the session's close frees it
                log.warning("undeclaring a publisher failed: %s", error)
        self.session.close()


class Router:
    """The embedded default router: a Zenoh session in router mode.

    Relays pub/sub, queries and liveliness between client sessions. A standard ``zenohd`` listening on the same
    endpoint can take its place; workers only need an endpoint to connect to.

    Args:
        listen: Endpoints to listen on (``tcp/127.0.0.1:7447`` by default: loopback only).
        connect: Other routers to connect to (scaling out across machines).
    """

    def __init__(self, listen: list[str] | None = None, connect: list[str] | None = None) -> None:
        self.listen = listen or ["tcp/127.0.0.1:7447"]
        self.session = open_session("router", connect or [], self.listen)
        self._token = self.session.liveliness().declare_token("pushlab/_router/alive")

    def close(self) -> None:
        """Closes the router session; idempotent."""
        token, self._token = self._token, None
        if token is not None:
            token.undeclare()
            self.session.close()


def probe_router(connect: list[str], timeout_s: float = 3.0) -> bool:
    """True when a router answers on ``connect`` (the router's health check)."""
    try:
        session = open_session("client", connect, [])
    except BusError:
        return False
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if routers_reachable(session):
                return True
            time.sleep(0.05)
        return False
    finally:
        session.close()
