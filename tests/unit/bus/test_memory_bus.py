"""What is specific to the in-memory bus: synchronous, deterministic delivery through the real codec."""

from __future__ import annotations

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork, TopicError
from schemas.base import Header
from schemas.meta import Clock
from schemas.sensors import RawImage
from schemas.topics import CAMERA_COLOR, CLOCK


def test_delivery_is_synchronous_and_decoded_from_bytes():
    bus = InMemoryBus("c", "a")
    got = []
    bus.subscribe(CAMERA_COLOR, got.append)
    image = RawImage.from_array(np.ones((2, 2, 3), np.uint8), "rgb8")
    bus.publish(CAMERA_COLOR, image)
    assert len(got) == 1 and got[0] is not image  # a decoded copy, not the object itself
    assert got[0].data == image.data and got[0].header.seq == 1 and got[0].header.source == "a"


def test_cells_are_separate_unless_asked():
    network = InMemoryNetwork()
    a, b = InMemoryBus("c1", "a", network), InMemoryBus("c2", "b", network)
    mine, everyone = [], []
    b.subscribe(CLOCK, mine.append)
    b.subscribe(CLOCK, everyone.append, cell="*")
    a.publish(CLOCK, Clock(header=Header(stamp_ns=7)))
    assert mine == [] and len(everyone) == 1
    assert b.now_ns() == 0 and a.now_ns() == 7


def test_publishing_to_an_undeclared_topic_is_refused():
    with pytest.raises(TopicError):
        InMemoryBus().publish("pushlab/c/sim/clock", Clock())


def test_a_failing_callback_is_counted_and_does_not_stop_delivery():
    bus = InMemoryBus("c", "a")
    delivered = []

    def broken(message):
        raise RuntimeError("boom")

    bus.subscribe(CLOCK, broken)
    bus.subscribe(CLOCK, delivered.append)
    bus.publish(CLOCK, Clock())
    assert len(delivered) == 1
    assert bus.stats.callback_errors["pushlab/c/sim/clock"] == 1
