"""The segmenter and tracker workers on bad frames: a status with the reason, never a crash, the next frame fine."""

from __future__ import annotations

import numpy as np

from bus import InMemoryBus, InMemoryNetwork
from schemas.base import Header
from schemas.sensors import DepthImage, RawImage
from schemas.topics import CAMERA_DEPTH, PERCEPTION_CLUSTERS, PERCEPTION_TRACK
from tests.unit.workers.test_conformance import _camera_frame
from workers.segmenter.worker import Segmenter
from workers.tracker.worker import Tracker, TrackerWorkerConfig


def test_bad_frames_get_a_status_and_good_frames_after_them_are_segmented():
    network = InMemoryNetwork()
    segmenter = Segmenter()
    segmenter.attach(InMemoryBus("c", "segmenter", network))
    Tracker(TrackerWorkerConfig(proxies=["centroid"])).attach(InMemoryBus("c", "tracker", network))
    observer = InMemoryBus("c", "observer", network)
    clusters, tracks = [], []
    observer.subscribe(PERCEPTION_CLUSTERS, clusters.append)
    observer.subscribe(PERCEPTION_TRACK, tracks.append)
    feeder = InMemoryBus("c", "feeder", network)

    _camera_frame(feeder, stamp_ns=1_000)  # a good frame first: the tracker takes the object
    nan = np.full((480, 640), np.nan, np.float32)
    feeder.publish(CAMERA_DEPTH, DepthImage.from_array(nan, "32FC1", header=Header(stamp_ns=2_000)))
    _camera_frame(feeder, stamp_ns=2_000, depth=False)
    _camera_frame(feeder, stamp_ns=3_000)
    small_mask = RawImage.from_array(np.zeros((10, 10), np.uint8), "mono8", header=Header(stamp_ns=4_000))
    _camera_frame(feeder, stamp_ns=4_000, mask=small_mask)  # a mask that does not fit the depth image
    _camera_frame(feeder, stamp_ns=5_000)

    by_stamp = {c.header.stamp_ns: c for c in clusters}
    assert by_stamp[1_000].status == "ok" and len(by_stamp[1_000].clusters) == 1
    assert by_stamp[2_000].status == "no_depth" and by_stamp[2_000].clusters == []
    assert by_stamp[3_000].status == "ok"
    assert by_stamp[4_000].status == "bad_input" and "self-mask" in by_stamp[4_000].reason
    assert by_stamp[5_000].status == "ok" and segmenter.frames_failed == 1
    track = {t.header.stamp_ns: t for t in tracks}
    assert track[1_000].detected and not track[2_000].detected and "no_depth" in track[2_000].reason
    assert track[3_000].detected and not track[4_000].detected and track[5_000].detected
    assert abs(track[5_000].object.x_m - track[1_000].object.x_m) < 1e-6  # the same object, no jump



def test_the_worker_keeps_a_found_table_for_its_kept_frames_then_searches_again_and_after_a_reset():
    from schemas.topics import PERCEPTION_TABLE
    from workers.segmenter.worker import SegmenterWorkerConfig

    network = InMemoryNetwork()
    Segmenter(SegmenterWorkerConfig(table_kept_frames=3)).attach(InMemoryBus("c", "segmenter", network))
    tables = []
    InMemoryBus("c", "observer", network).subscribe(PERCEPTION_TABLE, tables.append)
    feeder = InMemoryBus("c", "feeder", network)
    for stamp_ns in (1_000, 2_000, 3_000, 4_000, 5_000, 6_000, 500):  # the last: sim time went back (a reset)
        _camera_frame(feeder, stamp_ns=stamp_ns)
    assert [t.kept for t in tables] == [False, True, True, True, False, True, False]
    assert all(t.status == "ok" and abs(t.height_m - tables[0].height_m) < 1e-9 for t in tables)
