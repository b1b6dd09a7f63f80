"""The recorder process against real Zenoh traffic: completeness, SIGKILL recovery, record-replay-record."""

from __future__ import annotations

import json
import signal
import time
from collections import defaultdict

import msgspec
import numpy as np
import pytest

from bus import codec
from bus.zenoh_bus import ZenohBus
from replay.reader import LogReader, summarize
from schemas.base import Header
from schemas.demo import EchoReply, EchoRequest
from schemas.meta import Clock, EpisodeEvent, ServiceEvent
from schemas.sensors import RawImage
from schemas.topics import CAMERA_COLOR, CLOCK, DEMO_ECHO, EPISODE, SCENE_MARKERS
from schemas.visualization import SceneUpdate
from tests.integration.recording import WARMUP_KEY_SUFFIX, RecorderWatch, start_recorder
from tests.support.processes import Pacer, pushlab, run_pushlab, stop, wait_until

pytestmark = pytest.mark.integration
CELL = "itest"
UNTYPED_KEY = f"pushlab/{CELL}/raw/blob"


def _frame(i: int) -> RawImage:
    """A 1.5 MiB colour frame (1024 x 512 rgb8) whose pixels differ per frame."""
    pixels = np.empty((512, 1024, 3), dtype=np.uint8)
    pixels[...] = np.arange(1024, dtype=np.uint8)[None, :, None] + np.uint8(i % 256)
    return RawImage.from_array(pixels, "rgb8", header=Header(frame_id="camera"))


def test_recorder_keeps_every_message_byte_for_byte(router, tmp_path):
    recorder = start_recorder(router.endpoint, CELL, tmp_path / "run")
    publisher = ZenohBus(CELL, "itest-publisher", connect=[router.endpoint])
    server = ZenohBus(CELL, "itest-server", connect=[router.endpoint])
    server.serve(DEMO_ECHO, lambda request: EchoReply(text=request.text, served_by="itest-server"))
    watch = RecorderWatch(publisher)
    try:
        watch.handshake(publisher, server)
        sent: dict[str, list[bytes]] = defaultdict(list)
        queries: list[tuple[bytes, EchoReply]] = []
        pacer = Pacer(30.0)
        for frame in range(90):  # 3 s of 1.5 MiB frames at 30 Hz, with everything else interleaved
            for i in range(112):
                clock = Clock(header=Header(stamp_ns=(frame * 112 + i) * 297_619), tick=frame * 112 + i)
                publisher.publish(CLOCK, clock)
                sent[CLOCK.key(CELL)].append(codec.encode(clock))
            image = _frame(frame)
            publisher.publish(CAMERA_COLOR, image)
            sent[CAMERA_COLOR.key(CELL)].append(codec.encode(image))
            marker = SceneUpdate()
            publisher.publish(SCENE_MARKERS, marker)
            sent[SCENE_MARKERS.key(CELL)].append(codec.encode(marker))
            for j in range(5):
                blob = f"untyped {frame}.{j}".encode() + bytes([frame, j, 255])
                publisher.publish_raw(UNTYPED_KEY, blob, encoding="zenoh/bytes")
                sent[UNTYPED_KEY].append(blob)
            if frame % 30 == 0:
                event = EpisodeEvent(episode_id=f"ep{frame // 30}", event="start")
                publisher.publish(EPISODE, event)
                sent[EPISODE.key(CELL)].append(codec.encode(event))
            for q in range(2):
                request = EchoRequest(text=f"query {frame}.{q}")
                reply = publisher.query(DEMO_ECHO, request, timeout_s=5)
                queries.append((codec.encode(request), reply))
            pacer.wait()
        total = sum(len(v) for v in sent.values()) + 2 * len(queries)
        assert total >= 10_000 and len(sent) >= 4
        expected = {key: len(payloads) for key, payloads in sent.items()}
        expected[f"{DEMO_ECHO.key(CELL)}/_request"] = expected[f"{DEMO_ECHO.key(CELL)}/_reply"] = len(queries)
        wait_until(lambda: all(watch.counts().get(k, 0) >= n for k, n in expected.items()), 60,
                   what="the recorder to count everything")
        status = watch.latest
    finally:
        publisher.close()
        server.close()
    code, output = stop(recorder)
    assert code == 0, output
    assert all(k.lost == 0 and k.received == k.written for k in status.keys), status.keys

    recorded: dict[str, list] = defaultdict(list)
    for message in LogReader(tmp_path / "run").iter_raw():
        recorded[message.key].append(message)
    for key, payloads in sent.items():
        assert [m.data for m in recorded[key]] == payloads, f"{key}: recorded payloads differ"
    assert [m.publish_time_ns for m in recorded[CLOCK.key(CELL)]] == [
        msgspec.json.decode(p, type=Clock).header.stamp_ns for p in sent[CLOCK.key(CELL)]]
    assert [m.sequence for m in recorded[CAMERA_COLOR.key(CELL)]] == list(range(1, 91))
    assert recorded[UNTYPED_KEY][0].schema_name == "" and recorded[UNTYPED_KEY][0].encoding == "zenoh/bytes"
    requests = [m.decode() for m in recorded[f"{DEMO_ECHO.key(CELL)}/_request"]]
    replies = [m.decode() for m in recorded[f"{DEMO_ECHO.key(CELL)}/_reply"]]
    assert [bytes(r.payload) for r in requests] == [request for request, _ in queries]
    assert [bytes(r.payload) for r in replies] == [codec.encode(reply) for _, reply in queries]
    assert all(isinstance(e, ServiceEvent) and e.kind == "reply" for e in replies)
    assert summarize(tmp_path / "run").files[0].complete


def test_backpressure_from_a_full_queue_slows_publishers_and_loses_nothing(router, tmp_path):
    """A 2 MiB queue (one frame, no room for its own status) under a burst of 1.5 MiB frames: the recorder holds publishers back (BLOCK) while it keeps
    publishing its status, and must neither deadlock on itself nor drop anything."""
    recorder = start_recorder(router.endpoint, CELL, tmp_path / "run", env={"PUSHLAB_RECORD_QUEUE_MB": "2",
                                                                           "PUSHLAB_RECORD_STATUS_INTERVAL_S": "0.02"})
    publisher = ZenohBus(CELL, "itest-publisher", connect=[router.endpoint])
    watch = RecorderWatch(publisher)
    try:
        watch.handshake(publisher)
        frames = [_frame(i) for i in range(4)]
        for i in range(200):
            publisher.publish(CAMERA_COLOR, frames[i % 4])
        wait_until(lambda: watch.counts().get(CAMERA_COLOR.key(CELL), 0) >= 200, 60, what="all 200 frames counted")
    finally:
        publisher.close()
    code, output = stop(recorder, timeout_s=60)
    assert code == 0, output
    recorded = list(LogReader(tmp_path / "run", keys=[CAMERA_COLOR.key(CELL)]).iter_raw())
    assert [m.sequence for m in recorded] == list(range(1, 201))


def test_sigkill_loses_at_most_the_last_second(router, tmp_path):
    recorder = start_recorder(router.endpoint, CELL, tmp_path / "run")
    publisher = ZenohBus(CELL, "itest-publisher", connect=[router.endpoint])
    watch = RecorderWatch(publisher)
    sent: list[tuple[float, bytes]] = []
    try:
        watch.handshake(publisher)
        pacer = Pacer(200.0)
        started = time.monotonic()
        while time.monotonic() - started < 4.0:
            clock = Clock(tick=len(sent))
            publisher.publish(CLOCK, clock)
            sent.append((time.monotonic(), codec.encode(clock)))
            if len(sent) % 20 == 0:
                publisher.publish(CAMERA_COLOR, _frame(len(sent)))
            pacer.wait()
        killed_at = time.monotonic()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(10)
    finally:
        publisher.close()
    info = run_pushlab("info", str(tmp_path / "run"))
    assert info.returncode == 0, info.stdout
    assert "TRUNCATED" in info.stdout and "pushlab/itest/sim/clock" in info.stdout
    recovered = [m.data for m in LogReader(tmp_path / "run", keys=[CLOCK.key(CELL)]).iter_raw()]
    payloads = [p for _, p in sent]
    assert recovered == payloads[: len(recovered)], "recovered messages must be what was sent, in order"
    older = sum(1 for t, _ in sent if t < killed_at - 1.5)  # 1 s flush interval plus margin for a loaded machine
    assert len(recovered) >= older > 0, f"recovered {len(recovered)} of the {older} sent more than 1.5 s before the kill"
    assert any(m.key == CAMERA_COLOR.key(CELL) for m in LogReader(tmp_path / "run").iter_raw())


def test_record_replay_record_gives_the_same_messages(router, tmp_path):
    first = start_recorder(router.endpoint, CELL, tmp_path / "first")
    observer = ZenohBus(CELL, "itest-observer", connect=[router.endpoint])
    watch = RecorderWatch(observer)
    try:
        watch.handshake(observer)
        demo = pushlab("demo-publisher", "--duration-s", "1.5", "--rate-hz", "20", "--seed", "7",
                       "--connect", router.endpoint, "--cell", CELL)
        output, _ = demo.communicate(timeout=60)
        assert demo.returncode == 0, output
        ticks = 31  # 1.5 s at 20 Hz, both ends included
        wait_until(lambda: watch.counts().get(CAMERA_COLOR.key(CELL), 0) >= ticks, 30, what="all demo frames")
        code, output = stop(first)
        assert code == 0, output

        second_watch = RecorderWatch(observer, name="recorder2")
        second = start_recorder(router.endpoint, CELL, tmp_path / "second", "--name", "recorder2")
        second_watch.handshake(observer)
        replayed = run_pushlab("replay", str(tmp_path / "first"), "--fast", "--connect", router.endpoint,
                               "--cell", CELL, timeout_s=120)
        assert replayed.returncode == 0, replayed.stdout
        count = json.loads(replayed.stdout.strip().splitlines()[-1])["messages"]
        original = [m for m in LogReader(tmp_path / "first").iter_raw() if WARMUP_KEY_SUFFIX not in m.key]
        wait_until(lambda: sum(second_watch.counts().get(k, 0) for k in {m.key for m in original})
                   >= len(original), 60, what="the second recorder to count the replay")
        code, output = stop(second)
        assert code == 0, output
    finally:
        observer.close()
    assert count >= len(original)
    again = [m for m in LogReader(tmp_path / "second").iter_raw()
             if WARMUP_KEY_SUFFIX not in m.key and m.schema_name and _source(m) != "recorder2"]
    assert [(m.key, m.data, m.publish_time_ns, m.sequence) for m in again] == [
        (m.key, m.data, m.publish_time_ns, m.sequence) for m in original]
    assert {m.key.split("/", 2)[2] for m in original} >= {"sensors/camera/color", "sensors/camera/depth",
                                                          "sim/clock", "demo/echo/_request", "demo/echo/_reply"}


def _source(logged) -> str:
    return msgspec.json.decode(logged.data, type=_Sourced).header.source


class _Sourced(msgspec.Struct):
    header: Header
