"""Every registered worker honours the contract: constructs, attaches to a bus, handles a sample of its input (or
runs to its end), publishes only declared types under its own name, and closes twice."""

from __future__ import annotations

import numpy as np
import pytest

from bus import InMemoryBus, InMemoryNetwork, QueryFailed, codec
from schemas.base import Header
from schemas.control import BehaviourRequest, BehaviourResult
from schemas.geometry import FrameTransform, FrameTransforms, Pose, Quaternion, Vector3
from schemas.sensors import CameraCalibration, DepthImage, RawImage
from schemas.sim import ObjectPose, SimReply
from schemas.topics import (CAMERA_DEPTH, CAMERA_INFO, CAMERA_SELF_MASK, CLOCK, CONTROL_BEHAVIOUR, PERCEPTION_CLUSTERS,
                            PERCEPTION_TRACK, SIM_LIST, SIM_RESET, SIM_SPAWN, TF, TOPICS, Topic)
from tests.support.processes import wait_until
from tests.support.synthetic_depth import Box, SyntheticCamera
from workers.segmenter.worker import Segmenter
from workers.worker_registry import make_worker, worker_names


def _camera_frame(feeder: InMemoryBus, stamp_ns: int = 1_000_000, depth: bool = True,
                  mask: RawImage | None = None, boxes: list[Box] | None = None) -> None:
    """One synthetic camera frame (depth, calibration, an empty self-mask, the camera pose) at ``stamp_ns``;
    without the depth when ``depth`` is False, with ``mask`` in place of the empty one, of ``boxes`` (default one
    box at (0.75, 0))."""
    camera = SyntheticCamera(boxes=[Box(0.75, 0.0, (0.2, 0.1, 0.06))] if boxes is None else boxes)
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


def _behaviour_request(feeder: InMemoryBus) -> None:
    """A request the executor must refuse (it answers on the bus, so it publishes the reply's mirror)."""
    with pytest.raises(QueryFailed, match="unknown controller"):
        feeder.query(CONTROL_BEHAVIOUR, BehaviourRequest(goal_x_m=0.7, goal_y_m=0.0, controller="pid"), timeout_s=10)


def _singulate_request(feeder: InMemoryBus) -> None:
    """A request the singulation planner must refuse (it answers on the bus, so it publishes the reply's mirror)."""
    from schemas.planning import SingulateRequest
    from schemas.topics import PLANNING_SINGULATE

    with pytest.raises(QueryFailed, match="unknown singulation method"):
        feeder.query(PLANNING_SINGULATE, SingulateRequest(method="greedy"), timeout_s=10)


def _robot_stack(feeder: InMemoryBus) -> None:
    """The services the episode client calls, answered by stand-ins, and the executor announced alive."""
    placed = SimReply(placed=[ObjectPose(object_id="food_box#1", name="food_box", pose=Pose())],
                      object_ids=["food_box#1"])
    feeder.serve(SIM_LIST, lambda request: placed)
    feeder.serve(SIM_RESET, lambda request: SimReply())
    feeder.serve(SIM_SPAWN, lambda request: placed)
    feeder.serve(CONTROL_BEHAVIOUR, lambda request: BehaviourResult(success=True, outcome="success", arm="l",
                                                                    position_error_m=0.01))
    feeder.declare_alive("executor")


def _contact_model(tmp) -> str:
    """A contact model file fitted to synthetic pushes (`workers.learners.contact.synthetic`)."""
    from workers.learners.contact.synthetic import publish_pushes
    from workers.learners.contact.learner import train

    network = InMemoryNetwork()
    learner = make_worker("learner", learn=True)
    learner.attach(InMemoryBus("c", "learner", network))
    publish_pushes(InMemoryBus("c", "pushes", network), 4, kinds=("straight",))
    path = train(list(learner.examples.values()), "straight").save(tmp / "straight.npz")
    return str(path)


def _score_query(feeder: InMemoryBus) -> None:
    """A score query the learner answers (it publishes the reply's mirror)."""
    from schemas.learning import ContactScoreRequest
    from schemas.perception import Point2
    from schemas.topics import LEARN_CONTACT_SCORE

    square = [Point2(0.55, -0.05), Point2(0.65, -0.05), Point2(0.65, 0.05), Point2(0.55, 0.05)]
    reply = feeder.query(LEARN_CONTACT_SCORE, ContactScoreRequest(kind="straight", boundary=square), timeout_s=10)
    assert len(reply.scores) == 4


# name -> (the worker with a quick config, a function that feeds it one sample of its input or None for self-driven
# workers). Every registered worker must be here: a new worker without a sample fails the suite.
WORKERS = {
    "recorder": (lambda tmp: make_worker("recorder", out=str(tmp / "run"), status_interval_s=0.05), None),
    "demo": (lambda tmp: make_worker("demo", duration_s=0.2, rate_hz=20), None),
    "segmenter": (lambda tmp: make_worker("segmenter"), _camera_frame),
    "tracker": (lambda tmp: make_worker("tracker", proxies=["centroid", "ellipse"]), _clusters_of_a_frame),
    "sim": (lambda tmp: make_worker("sim", lockstep_timeout_s=0.05, max_ticks=3), None),
    "executor": (lambda tmp: make_worker("executor"), _behaviour_request),
    "episode": (lambda tmp: make_worker("episode", wait_s=10.0), _robot_stack),
    "learner": (lambda tmp: make_worker("learner", models=[_contact_model(tmp)]), _score_query),
    "singulation": (lambda tmp: make_worker("singulation"), _singulate_request),
}
FINITE = {"demo", "episode", "sim"}  # these finish by themselves (the sim after max_ticks), with exit code 0


def test_every_registered_worker_is_checked():
    assert sorted(WORKERS) == worker_names()


@pytest.mark.parametrize("name", sorted(WORKERS))
def test_worker_contract(name, tmp_path):
    network = InMemoryNetwork()
    bus = InMemoryBus("c", name, network)
    published = []
    bus.subscribe_raw("pushlab/c/**", lambda s: published.append(s) if s.meta and s.meta.source == name else None)
    make, feed = WORKERS[name]
    worker = make(tmp_path)
    assert worker.name == name and not worker.done.is_set()
    if feed is not None and name == "episode":  # a client: what it calls is up before it starts
        feed(InMemoryBus("c", "feeder", network))
        feed = None
    worker.attach(bus)
    if feed is not None:
        feed(InMemoryBus("c", "feeder", network))
    if name in FINITE:
        wait_until(worker.done.is_set, 30, what=f"{name} to finish")
        assert worker.exit_code == 0
    else:
        wait_until(lambda: published, 30, what=f"{name} to publish")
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
    if name == "tracker":
        tracks = [codec.decode(s.payload, PERCEPTION_TRACK.type, s.key) for s in published
                  if s.key == PERCEPTION_TRACK.key("c")]
        assert {t.proxy for t in tracks} == {"centroid", "ellipse"} and all(t.footprint for t in tracks)
    if name == "sim":
        clocks = [codec.decode(s.payload, CLOCK.type, s.key) for s in published if s.key == CLOCK.key("c")]
        assert [c.tick for c in clocks] == [1, 2, 3]
    if name == "episode":
        assert worker.result is not None and worker.result.success
