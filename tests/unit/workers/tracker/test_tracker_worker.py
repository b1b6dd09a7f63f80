"""The tracker worker's reset: it tracks the proxies the request names (a behaviour's own), only those, until the
next reset; an unknown name is refused and changes nothing. And the hands it follows: each at the frame's stamp; and
the frames it cannot track."""

from __future__ import annotations

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork, QueryFailed
from schemas.base import Header
from schemas.geometry import Pose, Vector3
from schemas.perception import Cluster, Clusters, Point2, Rectangle2, TrackerResetRequest
from schemas.sim import ArmState
from schemas.topics import ARM_STATE, PERCEPTION_CLUSTERS, PERCEPTION_TRACK, PERCEPTION_TRACK_RESET
from tests.unit.workers.test_conformance import _camera_frame
from workers.segmenter.worker import Segmenter
from workers.tracker.worker import Tracker, TrackerWorkerConfig


@pytest.fixture
def rig():
    network = InMemoryNetwork()
    Segmenter().attach(InMemoryBus("c", "segmenter", network))
    tracker = Tracker(TrackerWorkerConfig(proxies=["centroid", "ellipse", "bounding_box"]))
    tracker.attach(InMemoryBus("c", "tracker", network))
    feeder = InMemoryBus("c", "feeder", network)
    tracks = []
    feeder.subscribe(PERCEPTION_TRACK, tracks.append)

    def proxies_of_a_frame(stamp_ns: int) -> list[str]:
        del tracks[:]
        _camera_frame(feeder, stamp_ns=stamp_ns)
        return sorted(track.proxy for track in tracks)

    return feeder, proxies_of_a_frame


def test_a_reset_naming_a_proxy_tracks_only_that_one_until_the_next_reset(rig):
    feeder, proxies_of_a_frame = rig
    assert proxies_of_a_frame(1_000) == ["bounding_box", "centroid", "ellipse"]
    reply = feeder.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(proxies=["ellipse"]), timeout_s=10)
    assert reply.proxies == ["ellipse"]
    assert proxies_of_a_frame(2_000) == ["ellipse"]
    assert proxies_of_a_frame(3_000) == ["ellipse"]
    # a proxy the worker was not configured with is made on demand
    feeder.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(proxies=["sphere"]), timeout_s=10)
    assert proxies_of_a_frame(4_000) == ["sphere"]
    feeder.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(), timeout_s=10)  # none named: the configured ones
    assert proxies_of_a_frame(5_000) == ["bounding_box", "centroid", "ellipse"]


def test_a_reset_naming_an_unknown_proxy_is_refused_and_changes_nothing(rig):
    feeder, proxies_of_a_frame = rig
    feeder.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(proxies=["centroid"]), timeout_s=10)
    with pytest.raises(QueryFailed, match="wobble") as refused:
        feeder.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(proxies=["centroid", "wobble"]), timeout_s=10)
    assert refused.value.code == "bad_request"
    assert proxies_of_a_frame(1_000) == ["centroid"]


def test_the_worker_carries_the_registered_model_with_the_hand_that_hides_it(rig):
    feeder, _ = rig
    tracks = []
    feeder.subscribe(PERCEPTION_TRACK, tracks.append)
    feeder.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(proxies=["registered_model"]), timeout_s=10)

    def hand_at(x_m: float, stamp_ns: int) -> None:
        feeder.publish(ARM_STATE["r"], ArmState(tick=0, joint_names=[], positions_rad=[], velocities_radps=[],
                                                hand=Pose(Vector3(x_m, 0.0, 0.8)),
                                                header=Header(stamp_ns=stamp_ns)))

    hand_at(0.62, 1_000)
    _camera_frame(feeder, stamp_ns=1_000)
    hand_at(0.64, 2_000)
    hand_at(0.70, 3_000)  # after the frame: not where the hand was when it was taken
    _camera_frame(feeder, stamp_ns=2_000, boxes=[])  # the hand hides the whole box
    seen, hidden = tracks[-2:]
    assert seen.detected and not hidden.detected and hidden.hidden_by_hand
    assert hidden.object.x_m == pytest.approx(seen.object.x_m + 0.02)


def test_a_frame_not_segmented_or_with_malformed_clusters_is_tracked_as_not_detected_with_the_reason():
    """The worker goes on after a frame it cannot track: the segmenter's own failure, or clusters whose points and
    pixels do not match, each give a not-detected track that says why (`clusters_of`, which the offline replay of
    `pushlab eval perception --contact --from-logs` shares)."""
    network = InMemoryNetwork()
    Tracker(TrackerWorkerConfig(proxies=["centroid"])).attach(InMemoryBus("c", "tracker", network))
    feeder = InMemoryBus("c", "feeder", network)
    tracks = []
    feeder.subscribe(PERCEPTION_TRACK, tracks.append)
    feeder.publish(PERCEPTION_CLUSTERS, Clusters(header=Header(stamp_ns=1), status="no_table", reason="no plane"))
    broken = Cluster(cluster_id=3, centroid=Vector3(0.6, 0.0, 0.75), point_count=1, height_m=0.05,
                     points_xyz=np.array([[0.6, 0.0, 0.75]], "<f4").tobytes(),
                     pixels_uv=np.array([[1, 2], [3, 4]], "<u2").tobytes(),  # one point, two pixels
                     footprint=[], rectangle=Rectangle2(centre=Point2(0.6, 0.0), length_m=0.1, width_m=0.05,
                                                        angle_rad=0.0))
    feeder.publish(PERCEPTION_CLUSTERS, Clusters(header=Header(stamp_ns=2), clusters=[broken]))
    assert [(t.header.stamp_ns, t.detected) for t in tracks] == [(1, False), (2, False)]
    assert tracks[0].reason.endswith("no_table: no plane")
    assert "malformed clusters: cluster 3: 1 points but 2 pixels" in tracks[1].reason
