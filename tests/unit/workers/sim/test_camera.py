"""The Kinect in a rendering scene (CPU Vulkan, lavapipe): depth geometry, object pixels, self-mask, noise.

One rendering scene serves the whole module: creating a renderer and compiling its shaders costs seconds.
"""

from __future__ import annotations

import numpy as np
import pytest

from workers.sim.camera import CameraConfig, KinectCamera
from workers.sim.scene import SceneConfig, SimScene

@pytest.fixture(scope="module")
def world():
    world = SimScene(SceneConfig(render=True))
    return world, KinectCamera(world, CameraConfig())


def _tuck(world, sides="lr"):
    world.robot.tuck_arms(sides)


def _rays_hit_table_top(frame, config, world):
    """Pixels whose viewing ray meets the table top inside its rectangle (the top is the nearest surface there)."""
    rows, cols = np.mgrid[0:config.height, 0:config.width]
    directions = np.stack([(cols - config.cx) / config.fx, (rows - config.cy) / config.fy, np.ones(rows.shape)], -1)
    rotation, origin = frame.optical_pose[:3, :3], frame.optical_pose[:3, 3]
    world_dirs = directions @ rotation.T
    distance = (world.config.table_height_m - origin[2]) / world_dirs[..., 2]
    hits = origin + world_dirs * distance[..., None]
    inside = np.array([[world.on_table(x, y, margin_m=0.01) for x, y in zip(rx, ry)]
                       for rx, ry in zip(hits[..., 0], hits[..., 1])])
    return inside & (distance > 0)


def test_depth_on_the_table_lies_on_its_plane_within_2_mm(world):
    scene, camera = world
    _tuck(scene)
    frame = camera.capture()
    top = _rays_hit_table_top(frame, camera.config, scene) & (frame.segmentation == scene.table.per_scene_id)
    assert top.mean() > 0.3  # the table workspace fills much of the image
    points = frame.points_world(*np.nonzero(top), camera.config)
    assert np.abs(points[:, 2] - scene.config.table_height_m).max() < 0.002


def test_an_objects_pixels_land_inside_its_true_extent(world):
    scene, camera = world
    _tuck(scene)
    object_id = scene.spawn("food_box", 0.72, 0.05, 0.0)
    try:
        frame = camera.capture()
        rows, cols = np.nonzero(frame.segmentation == scene.objects[object_id].entity.per_scene_id)
        assert len(rows) > 500
        points = frame.points_world(rows, cols, camera.config)
        low, high = scene.objects[object_id].spec.extent_m
        centre = np.asarray(scene.object_pose(object_id).p)
        assert np.all(points >= centre + low - 0.002) and np.all(points <= centre + high + 0.002)
    finally:
        scene.remove(object_id)


def test_the_self_mask_covers_the_arm_and_nothing_else(world):
    scene, camera = world
    _tuck(scene, "l")
    robot = scene.robot
    q = robot.articulation.get_qpos().copy()
    q[robot.arm_joint_indices("r")] = (-0.3, 0.4, 0.0, -1.6, 0.0, -0.9, 0.0)  # the right hand over the table
    robot.set_qpos(q)
    frame = camera.capture()
    assert frame.self_mask.mean() > 0.02
    arm_ids = {robot.links[name].entity.per_scene_id for name in robot.links if name.startswith("r_")}
    arm_pixels = np.isin(frame.segmentation, list(arm_ids))
    assert arm_pixels.any() and frame.self_mask[arm_pixels].all()
    assert not frame.self_mask[frame.segmentation == scene.table.per_scene_id].any()
    masked = frame.points_world(*np.nonzero(frame.self_mask & np.isfinite(frame.depth_m)), camera.config)
    assert masked[:, 2].min() > scene.config.table_height_m - 0.005  # arm points are above the table, none below


def test_noise_follows_its_model_and_its_seed(world):
    scene, _ = world
    _tuck(scene)
    clean = KinectCamera(scene, CameraConfig(width=320, height=240)).capture()
    first = KinectCamera(scene, CameraConfig(width=320, height=240, depth_noise=True, seed=3)).capture()
    again = KinectCamera(scene, CameraConfig(width=320, height=240, depth_noise=True, seed=3)).capture()
    valid = np.isfinite(clean.depth_m) & np.isfinite(first.depth_m)
    assert np.array_equal(first.depth_m[valid], again.depth_m[valid])
    error = (first.depth_m - clean.depth_m)[valid]
    z = clean.depth_m[valid]
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    assert 0.8 < np.std(error / sigma) < 1.2
    assert first.rgb.shape == (240, 320, 3) and first.depth_m.dtype == np.float32
