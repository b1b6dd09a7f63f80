"""Publishing a recorded log back into a bus: replay is a bus like any other for the workers that listen.

Messages are published in log-time order with their exact payload bytes and a rebuilt attachment (schema, publish
time, sequence number, source), so a recorder on the other side writes the same messages with the same publish
times. Pacing follows the recorded log times: at original speed (``rate=1``), scaled (``rate=4`` is four times
faster), or as fast as possible (``rate=None``).

The sim clock is part of the log when a simulator recorded it (``sim/clock``) and is republished with everything
else. For logs without one, replay publishes a `Clock` for each cell whenever the publish time advances, so workers
that read ``bus.now_ns()`` see the recorded sim time.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

from bus import codec
from bus.base import Bus
from bus.codec import ENCODING_JSON
from bus.keys import key_matches
from replay.reader import LogReader
from schemas.meta import Clock
from schemas.topics import CLOCK, split_key

log = logging.getLogger("pushlab.replay")


@dataclass
class ReplayResult:
    """What a replay published."""

    messages: int = 0
    bytes: int = 0
    clock_messages: int = 0
    wall_s: float = 0.0


def _replays_clock(reader: LogReader) -> bool:
    """Whether what ``reader`` selects includes recorded clock messages."""
    first = next(LogReader(reader.files, keys=[f"pushlab/*/{CLOCK.path}"]).iter_raw(), None)
    return first is not None and (reader.keys is None or any(key_matches(e, first.key) for e in reader.keys))


def replay(reader: LogReader, bus: Bus, *, rate: float | None = 1.0, synthesize_clock: bool | None = None,
           stop: threading.Event | None = None, wait_for_subscribers_s: float = 0.0) -> ReplayResult:
    """Publishes every message ``reader`` yields into ``bus``; returns the counts.

    Args:
        reader: The log, with its filters.
        bus: Where to publish (any `Bus`).
        rate: Speed factor over the recorded log times; None publishes as fast as possible.
        synthesize_clock: Publish `Clock` messages from publish times; by default only when the replayed selection
            holds no clock.
        stop: Set it to end the replay early.
        wait_for_subscribers_s: Before the first message, wait up to this long for a subscriber of its key (a
            recorder or a learner that was started just before), so nothing is published into the void.
    """
    if rate is not None and rate <= 0:
        raise ValueError(f"replay rate must be positive or None (as fast as possible), got {rate}")
    if synthesize_clock is None:
        synthesize_clock = not _replays_clock(reader)
    stop = stop or threading.Event()
    result = ReplayResult()
    started: float | None = None  # set at the first message, after any wait for subscribers
    first_log_ns = 0
    last_clock: dict[str, int] = {}
    clock_seq: dict[str, int] = {}
    waited = wait_for_subscribers_s <= 0
    for logged in reader.iter_raw():
        if stop.is_set():
            break
        if not waited:
            waited = True
            if not bus.wait_for_subscribers(logged.key, wait_for_subscribers_s):
                log.warning("nobody subscribes to %s after %.1f s; replaying anyway", logged.key,
                            wait_for_subscribers_s)
        if started is None:
            started, first_log_ns = time.monotonic(), logged.log_time_ns
        if rate is not None:
            delay = started + (logged.log_time_ns - first_log_ns) / 1e9 / rate - time.monotonic()
            if delay > 0 and stop.wait(delay):
                break
        if synthesize_clock:
            parts = split_key(logged.key)
            if parts is not None and logged.publish_time_ns > last_clock.get(parts[0], -1):
                last_clock[parts[0]] = logged.publish_time_ns
                clock_seq[parts[0]] = clock_seq.get(parts[0], 0) + 1
                _publish_clock(bus, parts[0], logged.publish_time_ns, clock_seq[parts[0]])
                result.clock_messages += 1
        encoding = ENCODING_JSON if logged.schema_name else (logged.transport_encoding or "application/octet-stream")
        bus.publish_raw(logged.key, logged.data, encoding=encoding, attachment=logged.attachment())
        result.messages += 1
        result.bytes += len(logged.data)
    result.wall_s = time.monotonic() - started if started is not None else 0.0
    return result


def _publish_clock(bus: Bus, cell: str, stamp_ns: int, seq: int) -> None:
    clock = Clock(tick=seq)
    clock.header.stamp_ns, clock.header.seq, clock.header.source = stamp_ns, seq, "replay"
    bus.publish_raw(CLOCK.key(cell), codec.encode(clock), attachment=codec.encode_attachment(codec.attachment_for(clock)))
