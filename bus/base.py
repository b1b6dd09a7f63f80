"""The `Bus` protocol every worker is written against, and `BusBase`, the logic both transports share.

A worker never knows which transport it runs on: it is handed a `Bus` (an `InMemoryBus` in unit tests, a `ZenohBus`
between processes, a replayed log) and uses only the methods below.

Semantics shared by every implementation:

* `publish` stamps the header (sequence number per key, source, and the sim clock when the stamp is left at
  ``STAMP_AT_PUBLISH``), checks the message against the type its key is bound to, encodes it with the one codec and
  sends payload and `Attachment`.
* `subscribe` decodes each sample as the topic's type. A sample that does not decode is logged (one line), counted in
  `BusStats.decode_errors` under its key and dropped; the subscription keeps running. An exception in the callback is
  logged and counted the same way; it never reaches the transport.
* `serve` answers queries on a service key; a handler returns the reply or raises `ServiceError` for an error reply.
  Every served request and its reply is also published on the service's ``_request`` / ``_reply`` mirror keys as a
  `ServiceEvent`, so the recorder keeps query traffic.
* `query` sends a request and returns the first reply; it raises `QueryTimeout` when none arrives in time and
  `QueryFailed` (with the server's code and reason) on an error reply.
* `now_ns` is the sim clock: the stamp of the newest `Clock` message seen on the bus's cell (0 before any).
"""

from __future__ import annotations

import abc
import itertools
import logging
import threading
import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, TypeVar, runtime_checkable

import msgspec

from bus import codec
from bus.errors import BusClosedError, DecodeError, QueryFailed, QueryTimeout, ServiceError, TopicError
from schemas.base import STAMP_AT_PUBLISH, Message, sync_foxglove_fields
from schemas.meta import Clock, ErrorReply, ServiceEvent
from schemas.topics import CLOCK, REPLY_MIRROR, REQUEST_MIRROR, TOPICS, Delivery, Service, Topic, validate_chunk

log = logging.getLogger("pushlab.bus")

M = TypeVar("M", bound=Message)
R = TypeVar("R", bound=Message)

DEFAULT_QUERY_TIMEOUT_S = 2.0
# How many decode errors per key are logged in full before only every 1000th is.
_LOGGED_ERRORS_PER_KEY = 5


@dataclass(frozen=True)
class RawSample:
    """A sample as it arrived, before decoding (what the recorder and `pushlab echo` consume).

    Attributes:
        key: The concrete key it was published on.
        payload: The payload bytes, exactly as sent.
        encoding: The transport's encoding string (``application/json`` for pushlab publishers).
        attachment: The raw attachment bytes, or None.
        received_ns: Wall-clock receive time, ns since the Unix epoch (the recorder's ``log_time``).
    """

    key: str
    payload: bytes
    encoding: str
    attachment: bytes | None
    received_ns: int

    @property
    def meta(self) -> codec.Attachment | None:
        """The decoded pushlab `Attachment`, or None for foreign or attachment-less samples."""
        return codec.decode_attachment(self.attachment)


@dataclass(frozen=True)
class RawReply:
    """One reply to a raw query: the payload and whether it is an error reply."""

    payload: bytes
    is_error: bool
    attachment: bytes | None = None


class RawQuery(Protocol):
    """A received query as the transport hands it to `BusBase`."""

    key: str
    payload: bytes
    attachment: bytes | None

    def reply(self, payload: bytes, attachment: bytes | None) -> None: ...

    def reply_error(self, payload: bytes) -> None: ...

    def finish(self) -> None:
        """Sends the final reply: the client's query returns now. Called once, after `reply` or `reply_error`, and
        before the bus's own bookkeeping (the reply's mirror), which the client must not wait for."""


class Subscription(Protocol):
    """A handle on a subscription or a served service; `close` is idempotent."""

    def close(self) -> None: ...


@dataclass
class BusStats:
    """Counters a bus keeps about what went wrong; workers put them in their `WorkerStatus`.

    Attributes:
        decode_errors: Samples that did not decode as their key's type, per key.
        callback_errors: Exceptions raised by subscriber callbacks or service handlers, per key.
        last_error: The most recent problem, in words.
    """

    decode_errors: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    callback_errors: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    last_error: str = ""


@runtime_checkable
class Bus(Protocol):
    """What a worker may do with its transport.

    Attributes:
        cell: The cell (robot stack) this bus publishes in; keys are ``pushlab/<cell>/...``.
        source: The name written into ``header.source`` of everything published.
        stats: Decode and callback error counters.
    """

    cell: str
    source: str
    stats: BusStats

    def publish(self, topic: Topic[M], message: M) -> None:
        """Stamps and sends ``message`` on ``topic`` in this bus's cell.

        Raises:
            TopicError: ``message`` is not an instance of ``topic.type``.
            BusClosedError: the bus is closed.
        """

    def publish_raw(self, key: str, payload: bytes, *, encoding: str = codec.ENCODING_JSON,
                    attachment: bytes | None = None) -> None:
        """Sends bytes unchanged on a concrete key (replay, bridges). Reliable and blocking."""

    def subscribe(self, topic: Topic[M], callback: Callable[[M], None], *, cell: str | None = None) -> Subscription:
        """Calls ``callback`` with each decoded message of ``topic`` (in ``cell``, default this bus's; ``*`` for all)."""

    def subscribe_raw(self, key_expr: str, callback: Callable[[RawSample], None]) -> Subscription:
        """Calls ``callback`` with every sample under ``key_expr`` (wildcards allowed), undecoded."""

    def serve(self, service: Service[M, R], handler: Callable[[M], R]) -> Subscription:
        """Answers queries on ``service`` with ``handler``; a `ServiceError` from it becomes an error reply."""

    def query(self, service: Service[M, R], request: M, *, timeout_s: float = DEFAULT_QUERY_TIMEOUT_S,
              cell: str | None = None) -> R:
        """Sends ``request`` and returns the reply.

        Raises:
            QueryTimeout: no reply within ``timeout_s``.
            QueryFailed: the server sent an error reply (its code and reason are on the exception).
        """

    def now_ns(self) -> int:
        """The sim clock: stamp of the newest `Clock` seen in this cell, ns (0 before the first)."""

    def wait_for_subscribers(self, target: Topic | str, timeout_s: float) -> bool:
        """True once some subscriber matches ``target`` (a topic in this cell, or a concrete key); False after
        ``timeout_s``."""

    def declare_alive(self, name: str) -> Subscription:
        """Announces ``name`` as alive until the handle is closed (used by health checks)."""

    def alive(self, timeout_s: float = 1.0) -> list[str]:
        """Names announced alive in this cell."""

    def close(self) -> None:
        """Releases everything the bus declared; idempotent. Later calls raise `BusClosedError`."""

    def __enter__(self) -> "Bus": ...

    def __exit__(self, *exc: object) -> None: ...


class BusBase(abc.ABC):
    """Typed publish/subscribe/serve/query on top of a transport's raw primitives.

    Subclasses implement `_put`, `_subscribe_raw`, `_serve_raw`, `_get_raw`, `_has_subscribers`, `_declare_alive`,
    `_alive` and `_close`, and call `_start` once their transport is ready.
    """

    def __init__(self, cell: str, source: str) -> None:
        self.cell = validate_chunk(cell, "cell name")
        self.source = source
        self.stats = BusStats()
        self._seq: dict[str, itertools.count] = defaultdict(lambda: itertools.count(1))
        self._seq_lock = threading.Lock()
        self._clock_ns = 0
        self._closed = False
        self._handles: list[Subscription] = []
        # A served query's reply is sent, then mirrored: the client's next query may already be in another
        # thread's hands by then. Each reply and its mirror, and each request's mirror, go under this lock, so the
        # mirrors keep the order of the conversation (a request's after the reply that came before it).
        self._mirror_order = threading.RLock()

    # --- life cycle -------------------------------------------------------------------------------------------
    def _start(self) -> None:
        self._handles.append(self._subscribe_raw(CLOCK.key(self.cell), self._on_clock))

    def _on_clock(self, sample: RawSample) -> None:
        try:
            stamp = codec.decode(sample.payload, Clock, sample.key).header.stamp_ns
        except DecodeError as error:
            self._count_decode_error(sample.key, error)
            return
        self._clock_ns = max(self._clock_ns, stamp)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for handle in reversed(self._handles):
            try:
                handle.close()
            except Exception:  # a transport that is already gone must not stop the rest of the shutdown
                log.debug("closing %r failed", handle, exc_info=True)
        self._handles.clear()
        self._close()

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _check_open(self) -> None:
        if self._closed:
            raise BusClosedError(f"bus {self.source}@{self.cell} is closed")

    # --- time -------------------------------------------------------------------------------------------------
    def now_ns(self) -> int:
        return self._clock_ns

    # --- publish ----------------------------------------------------------------------------------------------
    def _stamp(self, key: str, message: Message) -> None:
        header = message.header
        with self._seq_lock:
            header.seq = next(self._seq[key])
        header.source = self.source
        if header.stamp_ns == STAMP_AT_PUBLISH:
            header.stamp_ns = self._clock_ns
        sync_foxglove_fields(message)

    def publish(self, topic: Topic[M], message: M) -> None:
        self._check_open()
        if not isinstance(topic, Topic):
            raise TopicError(f"publish needs a declared Topic, got {topic!r}")
        if not isinstance(message, topic.type):
            raise TopicError(f"{topic.path} carries {topic.type.schema_name}, not {type(message).__name__}")
        key = topic.key(self.cell)
        self._stamp(key, message)
        if topic is CLOCK:
            self._clock_ns = max(self._clock_ns, message.header.stamp_ns)
        payload = codec.encode(message)
        self._put(key, payload, codec.ENCODING_JSON, codec.encode_attachment(codec.attachment_for(message)),
                  topic.delivery)

    def publish_raw(self, key: str, payload: bytes, *, encoding: str = codec.ENCODING_JSON,
                    attachment: bytes | None = None) -> None:
        self._check_open()
        self._put(key, bytes(payload), encoding, attachment, Delivery.RELIABLE)

    # --- subscribe --------------------------------------------------------------------------------------------
    def subscribe(self, topic: Topic[M], callback: Callable[[M], None], *, cell: str | None = None) -> Subscription:
        self._check_open()
        if not isinstance(topic, Topic):
            raise TopicError(f"subscribe needs a declared Topic, got {topic!r}")
        key_expr = topic.key(self.cell) if cell is None else f"pushlab/{cell}/{topic.path}"
        message_type = topic.type

        def on_sample(sample: RawSample) -> None:
            try:
                message = codec.decode(sample.payload, message_type, sample.key)
            except DecodeError as error:
                self._count_decode_error(sample.key, error)
                return
            self._run_callback(sample.key, callback, message)

        return self._keep(self._subscribe_raw(key_expr, on_sample))

    def subscribe_raw(self, key_expr: str, callback: Callable[[RawSample], None]) -> Subscription:
        self._check_open()
        return self._keep(self._subscribe_raw(key_expr, lambda s: self._run_callback(s.key, callback, s)))

    def _run_callback(self, key: str, callback: Callable[[Any], None], value: Any) -> None:
        try:
            callback(value)
        except BusClosedError:
            # A callback still running while the bus closes (a worker shutting down mid-frame): its outputs have
            # nowhere to go, and that is not an error of the callback.
            log.debug("%s: callback on %s published after the bus closed", self.source, key)
        except Exception as error:
            self.stats.callback_errors[key] += 1
            self.stats.last_error = f"callback on {key} raised {error!r}"
            log.exception("%s: callback on %s raised; the subscription keeps running", self.source, key)

    def _count_decode_error(self, key: str, error: Exception) -> None:
        count = self.stats.decode_errors[key] = self.stats.decode_errors[key] + 1
        self.stats.last_error = str(error)
        if count <= _LOGGED_ERRORS_PER_KEY or count % 1000 == 0:
            log.warning("%s: dropped undecodable sample #%d on %s: %s", self.source, count, key, error)

    # --- services ---------------------------------------------------------------------------------------------
    def serve(self, service: Service[M, R], handler: Callable[[M], R]) -> Subscription:
        self._check_open()
        if not isinstance(service, Service):
            raise TopicError(f"serve needs a declared Service, got {service!r}")
        key = service.key(self.cell)

        def on_query(query: RawQuery) -> None:
            try:
                request = codec.decode(query.payload, service.request, key)
            except DecodeError as error:
                self._count_decode_error(key, error)
                self._reply_error(query, key, None, ErrorReply(code="bad_request", reason=str(error)))
                return
            with self._mirror_order:
                self._mirror(key, REQUEST_MIRROR, "request", request, query.payload)
            try:
                reply = handler(request)
                if not isinstance(reply, service.reply):
                    raise TypeError(f"handler returned {type(reply).__name__}, expected {service.reply.__name__}")
            except ServiceError as error:
                self._reply_error(query, key, request, ErrorReply(code=error.code, reason=error.reason))
                return
            except Exception as error:
                self.stats.callback_errors[key] += 1
                self.stats.last_error = f"handler of {key} raised {error!r}"
                log.exception("%s: handler of %s raised", self.source, key)
                self._reply_error(query, key, request, ErrorReply(code="handler_failed", reason=repr(error)))
                return
            self._stamp(key, reply)
            payload = codec.encode(reply)
            with self._mirror_order:
                query.reply(payload, codec.encode_attachment(codec.attachment_for(reply)))
                query.finish()
                self._mirror(key, REPLY_MIRROR, "reply", request, payload)

        return self._keep(self._serve_raw(key, on_query))

    def _reply_error(self, query: RawQuery, key: str, request: Message | None, error: ErrorReply) -> None:
        self._stamp(key, error)
        payload = codec.encode(error)
        with self._mirror_order:
            query.reply_error(payload)
            query.finish()
            self._mirror(key, REPLY_MIRROR, "error", request, payload)

    def _mirror(self, key: str, suffix: str, kind: str, request: Message | None, payload: bytes) -> None:
        """Publishes a `ServiceEvent` embedding ``payload`` verbatim on the service's mirror key.

        Skipped once the bus is closing: a reply that raced the shutdown was still sent to its client.
        """
        if self._closed:
            return
        try:
            self._publish_mirror(key, suffix, kind, request, payload)
        except Exception:  # the transport closed under us; the client already has its reply
            log.debug("%s: mirror of %s not published", self.source, key, exc_info=True)

    def _publish_mirror(self, key: str, suffix: str, kind: str, request: Message | None, payload: bytes) -> None:
        mirror_key = f"{key}/{suffix}"
        event = ServiceEvent(service=key, kind=kind, client=request.header.source if request else "",
                             request_seq=request.header.seq if request else 0, payload=msgspec.Raw(payload))
        self._stamp(mirror_key, event)
        self._put(mirror_key, codec.encode(event), codec.ENCODING_JSON,
                  codec.encode_attachment(codec.attachment_for(event)), Delivery.RELIABLE)

    def query(self, service: Service[M, R], request: M, *, timeout_s: float = DEFAULT_QUERY_TIMEOUT_S,
              cell: str | None = None) -> R:
        self._check_open()
        if not isinstance(service, Service):
            raise TopicError(f"query needs a declared Service, got {service!r}")
        if not isinstance(request, service.request):
            raise TopicError(f"{service.path} takes {service.request.schema_name}, not {type(request).__name__}")
        key = service.key(cell or self.cell)
        self._stamp(key, request)
        replies = self._get_raw(key, codec.encode(request), codec.encode_attachment(codec.attachment_for(request)),
                                timeout_s)
        if not replies:
            raise QueryTimeout(key, f"no reply within {timeout_s:g} s (is a server for {service.path} running?)")
        first = replies[0]
        if first.is_error:
            try:
                error = codec.decode(first.payload, ErrorReply, key)
            except DecodeError:
                raise QueryFailed(key, "error", first.payload.decode("utf-8", "replace")) from None
            raise QueryFailed(key, error.code, error.reason)
        return codec.decode(first.payload, service.reply, key)

    # --- liveliness and matching --------------------------------------------------------------------------------
    def wait_for_subscribers(self, target: Topic | str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        key = target.key(self.cell) if isinstance(target, Topic) else target
        while True:
            if self._has_subscribers(key):
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)

    def declare_alive(self, name: str) -> Subscription:
        self._check_open()
        return self._keep(self._declare_alive(f"pushlab/{self.cell}/alive/{name}"))

    def alive(self, timeout_s: float = 1.0) -> list[str]:
        self._check_open()
        prefix = f"pushlab/{self.cell}/alive/"
        return sorted(k[len(prefix):] for k in self._alive(prefix + "**", timeout_s))

    def _keep(self, handle: Subscription) -> Subscription:
        self._handles.append(handle)
        return handle

    # --- the transport's primitives -----------------------------------------------------------------------------
    @abc.abstractmethod
    def _put(self, key: str, payload: bytes, encoding: str, attachment: bytes | None, delivery: Delivery) -> None:
        """Sends one sample."""

    @abc.abstractmethod
    def _subscribe_raw(self, key_expr: str, callback: Callable[[RawSample], None]) -> Subscription:
        ...

    @abc.abstractmethod
    def _serve_raw(self, key: str, callback: Callable[[RawQuery], None]) -> Subscription:
        ...

    @abc.abstractmethod
    def _get_raw(self, key: str, payload: bytes, attachment: bytes | None, timeout_s: float) -> list[RawReply]:
        ...

    @abc.abstractmethod
    def _has_subscribers(self, key: str) -> bool:
        ...

    @abc.abstractmethod
    def _declare_alive(self, key: str) -> Subscription:
        ...

    @abc.abstractmethod
    def _alive(self, key_expr: str, timeout_s: float) -> list[str]:
        ...

    @abc.abstractmethod
    def _close(self) -> None:
        ...


def known_mirror_types(key: str) -> tuple[type[Message], ...] | None:
    """For a service mirror key, the payload types its `ServiceEvent` may embed; None for other keys."""
    found = TOPICS.resolve_mirror(key)
    if found is None:
        return None
    service, suffix = found
    return (service.request,) if suffix == REQUEST_MIRROR else (service.reply, ErrorReply)
