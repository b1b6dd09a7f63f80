"""Every worker honours the contract: constructs, attaches to a bus, handles a sample of its input, publishes only
declared types under its own name, and closes twice."""

from __future__ import annotations

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork, codec
from schemas.base import Header
from schemas.geometry import FrameTransform, FrameTransforms, Quaternion, Vector3
from schemas.sensors import CameraCalibration, DepthImage, RawImage
from schemas.topics import (CAMERA_DEPTH, CAMERA_INFO, CAMERA_SELF_MASK, PERCEPTION_CLUSTERS, TF, TOPICS, Topic)
from tests.support.processes import wait_until
from tests.support.synthetic_depth import Box, SyntheticCamera
from workers.demo.worker import Demo, DemoConfig
from workers.recorder.worker import Recorder, RecorderConfig
from workers.segmenter.worker import Segmenter
from workers.tracker.worker import Tracker, TrackerWorkerConfig


def _camera_frame(feeder: InMemoryBus, stamp_ns: int = 1_000_000, depth: bool = True,
                  mask: RawImage | None = None) -> None:
    """One synthetic camera frame (depth, calibration, an empty self-mask, the camera pose) at ``stamp_ns``;
    without the depth when ``depth`` is False, with ``mask`` in place of the empty one."""
    camera = SyntheticCamera(boxes=[Box(0.75, 0.0, (0.2, 0.1, 0.06))])
    image, k, pose = camera.depth(), camera.intrinsics, camera.pose
    header = lambda: Header(stamp_ns=stamp_ns, frame_id="head_mount_kinect_rgb_optical_frame")  # noqa: E731
    if depth:
        feeder.publish(CAMERA_DEPTH, DepthImage.from_array(image, "32FC1", header=header()))
    feeder.publish(CAMERA_INFO, CameraCalibration.pinhole(camera.width, camera.height, k.fx, k.fy, k.cx, k.cy,
                                                          header=header()))
    feeder.publish(CAMERA_SELF_MASK, mask or RawImage.from_array(np.zeros(image.shape, np.uint8), "mono8",
                                                                 header=header()))
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
    feeder.publish(TF, FrameTransforms(header=Header(stamp_ns=stamp_ns), transforms=[FrameTransform(
        parent_frame_id="base_footprint", child_frame_id="head_mount_kinect_rgb_optical_frame",
        translation=Vector3(*pose[:3, 3]), rotation=Quaternion(x, y, z, w))]))


def _clusters_of_a_frame(feeder: InMemoryBus) -> None:
    """The segmenter's output for a synthetic frame, as the tracker's input."""
    network_bus = InMemoryBus("c", "segmenter", feeder.network)
    Segmenter().attach(network_bus)
    _camera_frame(feeder)


# name -> (the worker, a function that feeds it one sample of its input, or None for self-driven workers)
WORKERS = {
    "recorder": (lambda tmp: Recorder(RecorderConfig(out=str(tmp / "run"), status_interval_s=0.05)), None),
    "demo": (lambda tmp: Demo(DemoConfig(duration_s=0.2, rate_hz=20)), None),
    "segmenter": (lambda tmp: Segmenter(), _camera_frame),
    "tracker": (lambda tmp: Tracker(TrackerWorkerConfig(proxies=["centroid", "ellipse"])), _clusters_of_a_frame),
}


@pytest.mark.parametrize("name", sorted(WORKERS))
def test_worker_contract(name, tmp_path):
    network = InMemoryNetwork()
    bus = InMemoryBus("c", name, network)
    published = []
    bus.subscribe_raw("pushlab/c/**", lambda s: published.append(s) if s.meta and s.meta.source == name else None)
    make, feed = WORKERS[name]
    worker = make(tmp_path)
    assert worker.name == name and not worker.done.is_set()
    worker.attach(bus)
    if feed is not None:
        feed(InMemoryBus("c", "feeder", network))
    wait_until(lambda: published, 10, what=f"{name} to publish")
    if name == "demo":
        wait_until(worker.done.is_set, 10, what="the demo to finish")
        assert worker.exit_code == 0
    worker.close()
    worker.close()
    for sample in published:
        entry = TOPICS.resolve(sample.key) or (TOPICS.resolve_mirror(sample.key) or (None,))[0]
        assert entry is not None, f"{name} published on undeclared key {sample.key}"
        meta = sample.meta
        assert meta is not None and meta.source == name
        if isinstance(entry, Topic):
            assert meta.schema == entry.type.schema_name
            codec.decode(sample.payload, entry.type, sample.key)
    if name == "segmenter":
        clusters = [codec.decode(s.payload, PERCEPTION_CLUSTERS.type, s.key) for s in published
                    if s.key == PERCEPTION_CLUSTERS.key("c")]
        assert len(clusters) == 1 and clusters[0].status == "ok" and len(clusters[0].clusters) == 1
