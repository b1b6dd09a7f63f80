"""Simulator benchmarks (``pushlab bench sim``): physics real-time factor, render time per frame, saved frames.

* physics: the PR2 (gravity compensation every step) and 5 library objects on the table, physics only (no
  renderer), 240 Hz steps; real-time factor = simulated seconds / wall seconds.
* render: the Kinect on lavapipe (or any Vulkan device) at 640x480 and 320x240, colour + position + segmentation
  per frame, after the first (shader-compiling) frame; the 30 Hz camera needs <= 33 ms per frame.
* frames: one colour frame, one depth frame and the self-mask as PNGs under ``out_dir``, to look at.

* lockstep: ``pushlab sim`` as its own process behind a router, driven tick by tick over Zenoh by this process (each
  tick: both arms' commands out, the right arm's state back): physics only, and rendering at 320x240 and 640x480
  (colour, depth, self-mask, calibration and pose published every tick).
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


# The scene of the frame benchmarks (perception, recorder): five objects, nudged between frames so no two are alike.
FRAME_OBJECTS = (("food_box", 0.72, -0.2), ("mug", 0.65, 0.2), ("soap_box", 0.9, -0.05), ("tv_remote", 0.6, 0.0),
                 ("teddy_bear", 0.95, 0.25))


def rendered_frames(count: int, width: int = 640, height: int = 480, depth_noise: bool = True, seed: int = 1):
    """``count`` rendered Kinect frames of a table with `FRAME_OBJECTS` moved a little between frames, and the
    camera's config; the arms are in their ready pose, out of view."""
    from workers.sim.camera import CameraConfig, KinectCamera

    world = SimScene(SceneConfig(render=True))
    world.arms_to_ready()
    ids = [world.spawn(name, x, y, 0.3) for name, x, y in FRAME_OBJECTS]
    world.step(60)
    camera = KinectCamera(world, CameraConfig(width=width, height=height, depth_noise=depth_noise, seed=seed))
    frames = []
    for k in range(count):
        for i, (_, x, y) in zip(ids, FRAME_OBJECTS):
            world.set_pose(i, x + 0.002 * k, y, 0.3 + 0.01 * k)
        world.step(2)
        frames.append(camera.capture())
    return frames, camera.config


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
    world.arms_to_ready()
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


def bench_lockstep(ticks: int, render: bool, width: int = 320, height: int = 240) -> dict:
    import os
    import sys
    import threading

    from workers.bench.bus import BenchStack
    from schemas.sim import ArmCommand
    from schemas.topics import ARM_COMMAND, ARM_STATE

    env = {**os.environ, "PUSHLAB_SIM_RENDER": "true" if render else "false",
           "PUSHLAB_SIM_CAMERA_WIDTH": str(width), "PUSHLAB_SIM_CAMERA_HEIGHT": str(height),
           "PUSHLAB_SIM_LOCKSTEP_TIMEOUT_S": "30"}
    with BenchStack() as stack:
        stack.start([sys.executable, "-m", "workers.cli", "sim", "--connect", stack.endpoint, "--cell", "bench"], env=env)
        bus = stack.bus("bench-controller")
        latest = [0]
        arrived = threading.Condition()

        def on_state(state) -> None:
            with arrived:
                latest[0] = state.tick
                arrived.notify_all()

        bus.subscribe(ARM_STATE["r"], on_state)
        deadline = time.monotonic() + 120
        while "sim" not in bus.alive(0.5):
            if time.monotonic() > deadline:
                raise RuntimeError("the simulator did not come up")
        bus.wait_for_subscribers(ARM_COMMAND["r"], 30)

        def drive(count: int) -> None:
            for _ in range(count):
                with arrived:
                    tick = latest[0] + 1
                bus.publish(ARM_COMMAND["l"], ArmCommand(tick=tick))
                bus.publish(ARM_COMMAND["r"], ArmCommand(tick=tick, v_z_mps=0.01))
                with arrived:
                    if not arrived.wait_for(lambda tick=tick: latest[0] >= tick, timeout=60):
                        raise RuntimeError(f"tick {tick} did not come back")

        drive(5)  # warm-up: the first frame compiles shaders
        started = time.perf_counter()
        drive(ticks)
        wall = time.perf_counter() - started
        bus.close()
    rate = ticks / wall
    return {"bench": "sim.lockstep", "render": render, "camera": f"{width}x{height}" if render else None,
            "ticks": ticks, "ticks_per_s": round(rate, 1), "real_time_factor_at_30Hz": round(rate / 30.0, 2)}


def run(quick: bool = False, out_dir: Path | None = Path("datasets/bench/sim")) -> list[dict]:
    """Every simulator benchmark."""
    results = [bench_physics(2.0 if quick else 10.0)]
    results += bench_render(5 if quick else 30, out_dir)
    ticks = 30 if quick else 150
    results.append(bench_lockstep(ticks, render=False))
    results.append(bench_lockstep(ticks, render=True, width=320, height=240))
    results.append(bench_lockstep(ticks, render=True, width=640, height=480))
    return results
