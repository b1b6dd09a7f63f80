"""The executor's perception port over the bus: which track is current for a tick, told by the sim clock."""

from __future__ import annotations

import threading
import time

from bus import InMemoryBus, InMemoryNetwork
from schemas.base import Header
from schemas.meta import Clock
from schemas.perception import TrackedObject, TrackerResetReply
from schemas.topics import CLOCK, PERCEPTION_TRACK, PERCEPTION_TRACK_RESET
from workers.executor.worker import BusPerception


def _stack():
    network = InMemoryNetwork()
    sim, perception = InMemoryBus("p", "sim", network), BusPerception(InMemoryBus("p", "executor", network), 5.0)
    sim.serve(PERCEPTION_TRACK_RESET, lambda request: TrackerResetReply(proxies=["centroid"]))
    return sim, perception


def _tick(sim: InMemoryBus, stamp_ns: int, frame_ns: int | None) -> None:
    sim.publish(CLOCK, Clock(header=Header(stamp_ns=stamp_ns), tick=stamp_ns, camera_stamp_ns=frame_ns))


def _track(sim: InMemoryBus, frame_ns: int) -> None:
    sim.publish(PERCEPTION_TRACK, TrackedObject(header=Header(stamp_ns=frame_ns), proxy="centroid", detected=True))


def test_a_tick_waits_for_the_track_of_its_newest_frame():
    sim, perception = _stack()
    _tick(sim, 10, 10)
    threading.Timer(0.2, _track, (sim, 10)).start()  # the tracker is still at work on frame 10
    assert perception.track("centroid", 10).header.stamp_ns == 10  # without waiting for it, there was none
    _tick(sim, 20, 10)  # no new frame on this tick: frame 10's track is current
    assert perception.track("centroid", 20).header.stamp_ns == 10


def test_before_any_frame_and_after_the_trackers_reset_nothing_is_waited_for():
    sim, perception = _stack()
    _tick(sim, 10, None)
    started = time.monotonic()
    assert perception.track("centroid", 10) is None and time.monotonic() - started < 2.0
    _tick(sim, 20, 20)
    _track(sim, 20)
    perception.reset()
    _tick(sim, 30, 20)  # frame 20 came before the reset: it will get no track now
    started = time.monotonic()
    assert perception.track("centroid", 30) is None and time.monotonic() - started < 2.0
    _tick(sim, 40, 40)
    _track(sim, 40)
    assert perception.track("centroid", 40).header.stamp_ns == 40


def test_a_simulator_restarted_forgets_what_was_seen():
    sim, perception = _stack()
    _tick(sim, 500, 500)
    _track(sim, 500)
    _tick(sim, 10, None)  # sim time went back: a reset simulator
    started = time.monotonic()
    assert perception.track("centroid", 10) is None and time.monotonic() - started < 2.0
