"""Segmentation and proxies on rendered scenes (CPU Vulkan, one renderer for the module): 0 to 6 objects apart
and touching (the ch. 2.3.2 protocol), and round objects located by each proxy against the true footprint centre.
The proxies' bounds are the evaluation's (`pushlab eval perception`, depth noise on) rounded up: bounding box
1 cm, sphere 1.5 cm, centroid and ellipse 2.5 cm (the visible points lean toward the camera)."""

from __future__ import annotations

import numpy as np
import pytest
import sapien

from workers.segmenter.cloud import Intrinsics
from workers.segmenter.segmentation import segment
from workers.sim.camera import CameraConfig, KinectCamera
from workers.sim.robot import ik_seeds
from workers.sim.scenarios import place_touching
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


def _clear(world) -> None:
    for object_id in list(world.objects):
        world.remove(object_id)


def _segment(camera, intrinsics):
    frame = camera.capture()
    return segment(frame.depth_m, intrinsics, frame.optical_pose, frame.self_mask), frame


SPREAD = [("food_box", 0.6, -0.3), ("mug", 0.6, 0.05), ("soap_box", 0.6, 0.35), ("tv_remote", 0.9, -0.3),
          ("salt", 0.9, 0.05), ("glad_box", 0.95, 0.35)]


@pytest.mark.parametrize("count", range(7))
def test_the_table_is_found_with_0_to_6_objects_each_its_own_cluster(rendered, count):
    world, camera, intrinsics = rendered
    _clear(world)
    for name, x, y in SPREAD[:count]:
        world.spawn(name, x, y, 0.2)
    world.step(60)
    result, _ = _segment(camera, intrinsics)
    assert result.status == "ok" and abs(-result.table.offset_m - world.config.table_height_m) < 0.003
    assert len(result.clusters) == count


@pytest.mark.parametrize("seed", [1, 2])
def test_objects_pushed_together_form_one_cluster(rendered, seed):
    world, camera, intrinsics = rendered
    _clear(world)
    place_touching(world, ["wooden_block", "wooden_block_line", "soap_box"], seed)
    world.step(30)
    result, _ = _segment(camera, intrinsics)
    assert len(result.clusters) == 1


@pytest.mark.parametrize("name", ["bowl", "mug", "salt"])
def test_round_objects_are_located_by_each_proxy_within_its_bound(rendered, name):
    world, camera, intrinsics = rendered
    _clear(world)
    object_id = world.spawn(name, 0.75, 0.1, 0.4)
    world.step(60)
    result, frame = _segment(camera, intrinsics)
    assert result.status == "ok" and len(result.clusters) == 1
    truth = np.asarray(world.object_pose(object_id).p)[:2]
    for proxy, bound in BOUNDS_M.items():
        estimate = make_proxy(proxy).estimate(ProxyInput(result.clusters[0], frame.rgb))
        error = float(np.hypot(estimate.x_m - truth[0], estimate.y_m - truth[1]))
        assert error < bound, (name, proxy, error)


@pytest.mark.parametrize("x, y", [(0.62, 0.0), (0.58, -0.2)])
def test_a_mug_is_one_cluster_whichever_way_its_handle_points(rendered, x, y):
    world, camera, intrinsics = rendered
    counts = []
    for yaw in np.linspace(-np.pi, np.pi, 12, endpoint=False):
        _clear(world)
        world.spawn("mug", x, y, yaw)
        world.step(30)
        result, _ = _segment(camera, intrinsics)
        counts.append(len(result.clusters))
    assert counts == [1] * 12, counts


def test_half_resolution_at_stride_1_segments_as_full_resolution_at_stride_2(rendered):
    """The experiments' cells render 320 x 240 and segment every pixel (`HALF_RESOLUTION`): the same rays as the
    main job's 640 x 480 at stride 2, so the same clusters, with an arm reaching over the table in view."""
    from workers.experiments.cell import FULL_RESOLUTION, HALF_RESOLUTION
    from workers.segmenter.segmentation import SegmenterConfig

    world, full_camera, _ = rendered
    _clear(world)
    for name, x, y in SPREAD[:4]:
        world.spawn(name, x, y, 0.2)
    world.step(60)
    robot, q = world.robot, world.robot.articulation.get_qpos().astype(float)
    arm = robot.arm_ik("l", sapien.Pose([0.75, 0.2, world.config.table_height_m + 0.1]), ik_seeds("l"))
    assert arm is not None
    q[robot.arm_joint_indices("l")] = arm
    robot.set_qpos(q)  # the left hand over the table, between the mug and the soap box
    half_camera = KinectCamera(world, CameraConfig(width=HALF_RESOLUTION.width, height=HALF_RESOLUTION.height))
    results = []
    for camera, setup in ((full_camera, FULL_RESOLUTION), (half_camera, HALF_RESOLUTION)):
        config = camera.config
        frame = camera.capture()
        assert frame.self_mask.mean() > 0.01  # the arm is in view
        pipeline = SegmenterConfig(stride=setup.stride, mask_dilation_px=setup.mask_dilation_px,
                                   robot_ring_px=setup.robot_ring_px)
        results.append(segment(frame.depth_m, Intrinsics(config.fx, config.fy, config.cx, config.cy),
                               frame.optical_pose, frame.self_mask, pipeline))
    world.arms_to_ready()
    full, half = results
    assert len(full.clusters) == len(half.clusters) == 4
    for a, b in zip(sorted(full.clusters, key=lambda c: tuple(c.centroid)),
                    sorted(half.clusters, key=lambda c: tuple(c.centroid))):
        assert np.linalg.norm(a.centroid - b.centroid) < 0.003
        assert abs(a.height_m - b.height_m) < 0.005
        assert abs(a.rectangle.width_m * a.rectangle.length_m - b.rectangle.width_m * b.rectangle.length_m) < 2e-3
