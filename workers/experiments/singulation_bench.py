"""`pushlab bench singulation`: ms per 640 x 480 frame for one planning step of Guided(4), on one core.

Frames: the simulator renders a touching scene of each of the experiment's five scene sets (the random scene
generator of ch. 2.3.2, Kinect depth noise on), segmented as the segmenter does. A planning step is what the
planner does with a frame: the Scharr edges of the colour and depth images, every cluster's boundary hypotheses,
histograms and push vectors (`SingulationPlanner.observe`), and the method's ranked candidates. Two figures: the
first step of a run, and a step after a push (the same scene with one object moved 2 cm and turned 0.1 rad, so
the outcome's matching and ICP run too). The budget is 50 ms per step (issue 16); the breakdown shows where the
time goes.
"""

from __future__ import annotations

import os
import time

import cv2
import numpy as np

from bus.measurement import stats_ms
from workers.experiments.scenes import SCENE_REGION
from workers.experiments.singulation import SCENE_SETS
from workers.segmenter.cloud import Intrinsics
from workers.segmenter.segmentation import segment
from workers.singulation.edges import edge_components, edge_image
from workers.singulation.hypotheses import boundary_hypotheses
from workers.singulation.methods import make_method
from workers.singulation.planner import Frame, FrameCluster, SingulationPlanner
from workers.singulation.push_vectors import Region, push_vectors, rank

TARGET_MS = 50.0


def _frames(scenes_per_set: int) -> list[tuple[Frame, Frame]]:
    """(frame, the frame after one object moved) per scene."""
    from workers.sim.camera import CameraConfig, KinectCamera
    from workers.sim.scenarios import Workspace, place_touching
    from workers.sim.scene import SceneConfig, SimScene

    world = SimScene(SceneConfig(render=True))
    world.arms_to_ready()
    camera = KinectCamera(world, CameraConfig(width=640, height=480, depth_noise=True, seed=1))
    intrinsics = Intrinsics(camera.config.fx, camera.config.fy, camera.config.cx, camera.config.cy)
    table = Region(0.45, 1.15, -0.6, 0.6)

    def frame() -> Frame:
        world.step(2)
        capture = camera.capture()
        clusters = segment(capture.depth_m, intrinsics, capture.optical_pose, capture.self_mask).clusters
        return Frame([FrameCluster(c.points, c.pixels, c.boundary, c.height_m) for c in clusters], capture.rgb,
                     capture.depth_m, table)

    pairs = []
    for seed in range(scenes_per_set):
        for _, names in SCENE_SETS.values():
            ids = place_touching(world, list(names), 1000 + seed, Workspace(*SCENE_REGION))
            before = frame()
            pose = world.object_pose(ids[0])
            x, y = pose.p[:2]
            yaw = float(np.arctan2(*pose.to_transformation_matrix()[[1, 0], 0]))
            world.set_pose(ids[0], x + 0.02, y, yaw + 0.1)
            pairs.append((before, frame()))
            for object_id in ids:
                world.remove(object_id)
    return pairs


def _breakdown(frame: Frame) -> dict[str, float]:
    """Seconds of each part of a first step, measured apart."""
    started = time.perf_counter()
    edges = edge_components(edge_image(frame.colour, frame.depth_m))
    edged = time.perf_counter()
    boundaries = [boundary_hypotheses(c.points, c.pixels, frame.image_shape, edges) for c in frame.clusters]
    hypothesised = time.perf_counter()
    for index, (cluster, found) in enumerate(zip(frame.clusters, boundaries)):
        others = [c.points[:, :2] for j, c in enumerate(frame.clusters) if j != index]
        rank(push_vectors(index, cluster.points, found, others, frame.table, Region(0.45, 0.75, -0.3, 0.3)))
    ranked = time.perf_counter()
    return {"edges": edged - started, "hypotheses": hypothesised - edged, "push_vectors_and_ranking": ranked - hypothesised}


def run(quick: bool = False) -> list[dict]:
    pairs = _frames(1 if quick else 4)
    pinned = None
    if hasattr(os, "sched_setaffinity"):
        previous = os.sched_getaffinity(0)
        pinned = min(previous)
        os.sched_setaffinity(0, {pinned})
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        first_s, after_s, parts = [], [], {}
        SingulationPlanner(make_method("guided", bins=4), 4).observe(pairs[0][0])  # warm-up
        for before, after in pairs:
            planner = SingulationPlanner(make_method("guided", bins=4), 4)
            started = time.perf_counter()
            planner.observe(before)
            candidates = planner.candidates(set())
            first_s.append(time.perf_counter() - started)
            if candidates:
                planner.pushed(candidates[0], "overhead_push", "l")
            started = time.perf_counter()
            planner.observe(after)
            planner.candidates(set())
            after_s.append(time.perf_counter() - started)
            for name, seconds in _breakdown(before).items():
                parts.setdefault(name, []).append(seconds)
        clusters = [len(before.clusters) for before, _ in pairs]
        first_median, after_median = 1e3 * float(np.median(first_s)), 1e3 * float(np.median(after_s))
        return [{"bench": "singulation.planning_step", "image": "640x480", "frames": len(pairs), "cpu_core": pinned,
                 "clusters_per_frame": round(float(np.mean(clusters)), 2),
                 "first_step_ms": stats_ms(first_s, digits=2), "step_after_a_push_ms": stats_ms(after_s, digits=2),
                 "breakdown_median_ms": {k: round(1e3 * float(np.median(v)), 2) for k, v in parts.items()},
                 "target_ms": TARGET_MS, "meets_target": max(first_median, after_median) <= TARGET_MS}]
    finally:
        cv2.setNumThreads(threads)
        if pinned is not None:
            os.sched_setaffinity(0, previous)


__all__ = ["run"]
