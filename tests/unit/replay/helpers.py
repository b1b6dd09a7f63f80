"""Building recorded logs for the replay tests from an in-memory bus (no sockets)."""

from __future__ import annotations

import numpy as np

from bus import InMemoryBus
from bus.base import RawSample
from replay.writer import McapLogWriter
from schemas.base import Header
from schemas.demo import EchoReply
from schemas.meta import Clock, EpisodeEvent
from schemas.sensors import RawImage
from schemas.topics import CAMERA_COLOR, CLOCK, DEMO_ECHO, EPISODE


def record_session(writer: McapLogWriter, ticks: int = 20, cell: str = "c") -> list[RawSample]:
    """Publishes clock, images, episodes, an untyped key and queries on an in-memory bus into ``writer``."""
    bus = InMemoryBus(cell, "sim")
    samples: list[RawSample] = []

    def keep(sample: RawSample) -> None:
        samples.append(sample)
        writer.write(sample)

    bus.subscribe_raw("pushlab/**", keep)
    bus.serve(DEMO_ECHO, lambda request: EchoReply(text=request.text))
    for tick in range(ticks):
        stamp = tick * 33_000_000
        bus.publish(CLOCK, Clock(header=Header(stamp_ns=stamp), tick=tick))
        if tick % 10 == 0:
            bus.publish(EPISODE, EpisodeEvent(episode_id=f"e{tick // 10}", event="start", seed=tick))
        bus.publish(CAMERA_COLOR, RawImage.from_array(np.full((4, 4, 3), tick, np.uint8), "rgb8"))
        bus.publish_raw(f"pushlab/{cell}/raw/blob", f"blob {tick}".encode(), encoding="text/plain")
        if tick % 5 == 0:
            from schemas.demo import EchoRequest

            bus.query(DEMO_ECHO, EchoRequest(text=f"q{tick}"))
        if tick % 10 == 9:
            bus.publish(EPISODE, EpisodeEvent(episode_id=f"e{tick // 10}", event="end"))
    return samples
