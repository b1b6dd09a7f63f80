"""Proxies on rendered round objects (CPU Vulkan), against the true footprint centre. The bounds are the
evaluation's (`pushlab eval perception`, depth noise on) rounded up: bounding box 1 cm, sphere 1.5 cm, centroid
and ellipse 2.5 cm (the visible points lean toward the camera)."""

from __future__ import annotations

import numpy as np
import pytest

from workers.segmenter.cloud import Intrinsics
from workers.segmenter.segmentation import segment
from workers.sim.camera import CameraConfig, KinectCamera
from workers.sim.scene import SceneConfig, SimScene
from workers.tracker.proxies import ProxyInput, make_proxy

BOUNDS_M = {"bounding_box": 0.01, "sphere": 0.015, "centroid": 0.025, "ellipse": 0.025}


@pytest.fixture(scope="module")
def rendered():
    world = SimScene(SceneConfig(render=True))
    world.arms_to_ready()
    camera = KinectCamera(world, CameraConfig())
    config = camera.config
    return world, camera, Intrinsics(config.fx, config.fy, config.cx, config.cy)


@pytest.mark.parametrize("name", ["bowl", "mug", "salt"])
def test_round_objects_are_located_by_each_proxy_within_its_bound(rendered, name):
    world, camera, intrinsics = rendered
    for object_id in list(world.objects):
        world.remove(object_id)
    object_id = world.spawn(name, 0.75, 0.1, 0.4)
    world.step(60)
    frame = camera.capture()
    result = segment(frame.depth_m, intrinsics, frame.optical_pose, frame.self_mask)
    assert result.status == "ok" and len(result.clusters) == 1
    truth = np.asarray(world.object_pose(object_id).p)[:2]
    for proxy, bound in BOUNDS_M.items():
        estimate = make_proxy(proxy).estimate(ProxyInput(result.clusters[0], frame.rgb))
        error = float(np.hypot(estimate.x_m - truth[0], estimate.y_m - truth[1]))
        assert error < bound, (name, proxy, error)
