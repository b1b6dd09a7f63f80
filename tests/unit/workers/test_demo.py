"""The demo publisher: every declared sensor type, consistent frames, the same bytes for the same seed."""

from __future__ import annotations

import numpy as np

from bus import InMemoryBus
from workers.demo.scene import DemoCamera, back_project, render
from workers.demo.worker import Demo, DemoConfig


def _run_ticks(seed: int, ticks: int = 4) -> list:
    bus = InMemoryBus("c", "demo")
    seen = []
    bus.subscribe_raw("pushlab/**", seen.append)
    demo = Demo(DemoConfig(seed=seed))
    demo.attach_services(bus)
    rng = np.random.default_rng(seed)
    for tick in range(ticks):
        demo.step(tick, rng)
    return seen


def test_one_tick_publishes_every_sensor_and_frame_type():
    keys = {s.key.split("/", 2)[2] for s in _run_ticks(0, 1)}
    assert {"sim/clock", "sensors/camera/color", "sensors/camera/depth", "sensors/camera/info",
            "sensors/camera/points", "sim/tf", "viz/scene", "meta/episode", "demo/echo/_request",
            "demo/echo/_reply"} <= keys


def test_same_seed_same_bytes_other_seed_other_noise():
    first, again, other = _run_ticks(3), _run_ticks(3), _run_ticks(4)
    assert [(s.key, s.payload) for s in first] == [(s.key, s.payload) for s in again]
    assert [s.payload for s in first] != [s.payload for s in other]


def test_depth_cloud_and_image_agree():
    camera = DemoCamera(64, 48)
    rgb, depth = render(camera, 0.0, np.random.default_rng(0))
    box = depth < camera.height_m - 0.01
    assert box.any() and (rgb[box] == (200, 40, 40)).all()
    points = back_project(camera, depth, stride=1)
    assert np.allclose(points["z"].min(), camera.height_m - 0.08)
    assert len(points["x"]) == 64 * 48
