"""Extraction for learners and replay into a bus."""

from __future__ import annotations

import time

import numpy as np
import pytest

from bus import InMemoryBus
from replay.extract import ExtractionError, extract_episodes, list_episodes
from replay.player import replay
from replay.reader import LogReader
from replay.writer import McapLogWriter
from schemas.base import Header
from schemas.meta import Clock, EpisodeEvent
from schemas.topics import CAMERA_COLOR, CLOCK, EPISODE
from tests.unit.replay.helpers import record_session


@pytest.fixture
def log(tmp_path):
    writer = McapLogWriter(tmp_path / "log.mcap")
    samples = record_session(writer, ticks=30)
    writer.close()
    return tmp_path / "log.mcap", samples


def test_per_episode_arrays(log):
    path, _ = log
    episodes = extract_episodes(path, {"sim/clock": ["tick", "header.stamp_ns"], "sensors/camera/color": ["width"]})
    assert [e.episode_id for e in episodes] == ["e0", "e1", "e2"]
    assert [e.seed for e in episodes] == [0, 10, 20]
    second = episodes[1]
    assert np.array_equal(second.arrays["sim/clock"]["tick"], np.arange(10, 20))
    assert second.arrays["sim/clock"]["publish_time_ns"].dtype == np.int64
    assert np.array_equal(second.arrays["sensors/camera/color"]["width"], np.full(10, 4.0))
    assert second.end_ns == 19 * 33_000_000
    with pytest.raises(ExtractionError, match="no field 'speed'"):
        extract_episodes(path, {"sim/clock": ["speed"]})


def test_episode_labels_from_both_markers_filter_what_is_extracted(tmp_path):
    writer = McapLogWriter(tmp_path / "log.mcap")
    bus = InMemoryBus("c", "executor")
    bus.subscribe_raw("pushlab/**", writer.write)
    for number, (thing, outcome) in enumerate([("mug", "success"), ("bowl", "timeout"), ("mug", "not_moving")]):
        start = number * 1_000_000_000
        labels = {"object": thing, "trial": str(number)}
        bus.publish(EPISODE, EpisodeEvent(header=Header(stamp_ns=start), episode_id=f"b{number}", event="start",
                                          labels=labels))
        bus.publish(CLOCK, Clock(header=Header(stamp_ns=start + 1), tick=number))
        bus.publish(EPISODE, EpisodeEvent(header=Header(stamp_ns=start + 2), episode_id=f"b{number}", event="end",
                                          labels={**labels, "outcome": outcome}))
    bus.publish(EPISODE, EpisodeEvent(header=Header(stamp_ns=9_000_000_000), episode_id="cut", event="start"))
    writer.close()
    listed = list_episodes(tmp_path / "log.mcap")
    assert [e.episode_id for e in listed] == ["b0", "b1", "b2", "cut"]
    assert listed[1].labels == {"object": "bowl", "trial": "1", "outcome": "timeout"}
    assert [e.complete for e in listed] == [True, True, True, False]
    mugs = extract_episodes(tmp_path / "log.mcap", {"sim/clock": ["tick"]}, where={"object": "mug"})
    assert [e.episode_id for e in mugs] == ["b0", "b2"] and list(mugs[1].arrays["sim/clock"]["tick"]) == [2.0]


def test_replay_publishes_the_same_bytes_in_order(log):
    path, samples = log
    bus = InMemoryBus("c", "replay")
    seen = []
    bus.subscribe_raw("pushlab/**", seen.append)
    images = []
    bus.subscribe(CAMERA_COLOR, images.append)
    result = replay(LogReader(path), bus, rate=None)
    assert result.messages == len(samples) and result.clock_messages == 0  # the log has its own clock
    assert [(s.key, s.payload) for s in seen] == [(s.key, s.payload) for s in samples]
    assert [s.meta for s in seen if s.meta] == [s.meta for s in samples if s.meta]
    assert len(images) == 30 and bus.now_ns() == 29 * 33_000_000


def test_replay_paces_by_log_time_and_rate(tmp_path):
    from bus.base import RawSample
    from bus import codec
    from schemas.meta import Clock

    writer = McapLogWriter(tmp_path / "log.mcap")
    start = time.time_ns()
    for i in range(5):  # 0.1 s apart in log time
        writer.write(RawSample("pushlab/c/sim/clock", codec.encode(Clock(tick=i)), "application/json", None,
                               start + i * 100_000_000))
    writer.close()
    started = time.monotonic()
    replay(LogReader(tmp_path / "log.mcap"), InMemoryBus("c"), rate=2.0)
    assert 0.18 <= time.monotonic() - started < 1.0  # 0.4 s of log at twice the speed
    with pytest.raises(ValueError):
        replay(LogReader(tmp_path / "log.mcap"), InMemoryBus("c"), rate=0)


def test_replay_synthesises_a_clock_for_logs_without_one(tmp_path):
    path = tmp_path / "log.mcap"
    writer = McapLogWriter(path)
    record_session(writer, ticks=10)
    writer.close()
    bus = InMemoryBus("c", "replay")
    result = replay(LogReader(path, keys=["pushlab/c/sensors/**"]), bus, rate=None)
    assert result.clock_messages == 10 and bus.now_ns() == 9 * 33_000_000
    assert CLOCK.key("c")
