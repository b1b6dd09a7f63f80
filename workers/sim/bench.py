"""Simulator benchmarks (``pushlab bench sim``): physics real-time factor, render time per frame, saved frames.

* physics: the PR2 (gravity compensation every step) and 5 library objects on the table, physics only (no
  renderer), 240 Hz steps; real-time factor = simulated seconds / wall seconds.
* render: the Kinect on lavapipe (or any Vulkan device) at 640x480 and 320x240, colour + position + segmentation
  per frame, after the first (shader-compiling) frame; the 30 Hz camera needs <= 33 ms per frame.
* frames: one colour frame, one depth frame and the self-mask as PNGs under ``out_dir``, to look at.

The full lockstep tick (physics + render + publish over Zenoh) needs the simulator worker, which does not exist yet:
it is reported as not measured rather than estimated.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from workers.sim.scene import SceneConfig, SimScene

BENCH_OBJECTS = ("food_box", "soap_box", "mug", "salt", "tv_remote")


def _spawn_five(world: SimScene) -> None:
    for i, name in enumerate(BENCH_OBJECTS):
        world.spawn(name, 0.58 + 0.07 * i, -0.25 + 0.12 * i, 0.4 * i)


def bench_physics(seconds: float) -> dict:
    world = SimScene(SceneConfig())
    _spawn_five(world)
    steps = int(round(seconds / world.config.timestep_s))
    started = time.perf_counter()
    world.step(steps)
    wall = time.perf_counter() - started
    return {"bench": "sim.physics", "objects": len(BENCH_OBJECTS), "rate_hz": round(1 / world.config.timestep_s),
            "sim_s": seconds, "real_time_factor": round(seconds / wall, 2), "target_real_time_factor": 10.0}


def bench_render(frames: int, out_dir: Path | None) -> list[dict]:
    from workers.sim.camera import CameraConfig, KinectCamera

    world = SimScene(SceneConfig(render=True))
    _spawn_five(world)
    world.robot.tuck_arms()
    results = []
    for width, height in ((640, 480), (320, 240)):
        camera = KinectCamera(world, CameraConfig(width=width, height=height))
        started = time.perf_counter()
        frame = camera.capture()
        first_s = time.perf_counter() - started
        times = []
        for _ in range(frames):
            started = time.perf_counter()
            frame = camera.capture()
            times.append(time.perf_counter() - started)
        ms = np.asarray(times) * 1e3
        results.append({"bench": "sim.render", "width": width, "height": height, "first_frame_s": round(first_s, 2),
                        "ms_per_frame": {"median": round(float(np.median(ms)), 1),
                                         "p99": round(float(np.percentile(ms, 99)), 1)},
                        "camera_real_time_factor_at_30Hz": round(1000 / 30 / float(np.median(ms)), 2)})
        if out_dir is not None and width == 640:
            results[-1]["saved"] = _save_frames(frame, out_dir)
    return results


def _save_frames(frame, out_dir: Path) -> list[str]:
    import cv2

    out_dir.mkdir(parents=True, exist_ok=True)
    depth = frame.depth_m
    finite = np.isfinite(depth)
    scaled = np.zeros(depth.shape, np.uint8)
    low, high = np.percentile(depth[finite], [1, 99])
    scaled[finite] = np.clip(255 * (high - depth[finite]) / (high - low), 0, 255).astype(np.uint8)  # near is bright
    paths = {"color.png": cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR), "depth.png": scaled,
             "self_mask.png": frame.self_mask.astype(np.uint8) * 255}
    for name, image in paths.items():
        cv2.imwrite(str(out_dir / name), image)
    return [str(out_dir / name) for name in paths]


def run(quick: bool = False, out_dir: Path | None = Path("datasets/bench/sim")) -> list[dict]:
    """Every simulator benchmark."""
    results = [bench_physics(2.0 if quick else 10.0)]
    results += bench_render(5 if quick else 30, out_dir)
    results.append({"bench": "sim.lockstep", "measured": False,
                    "reason": "needs the simulator worker on the bus (issue 3, not built yet)"})
    return results
