"""A synthetic top-down view of a box sliding across a table: colour, depth and points from a seed.

Pure numpy, no bus: the demo worker publishes what this draws. The camera looks straight down from ``height_m``
above the table; the box is ``box_m`` wide and tall and moves on a circle, so images, depth and the point cloud
change every frame and agree with each other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workers.sim.kinect import kinect_intrinsics


@dataclass
class DemoCamera:
    """A pinhole camera looking down at the table (Kinect-like intrinsics scaled to the image size)."""

    width: int = 320
    height: int = 240
    height_m: float = 1.0

    @property
    def fx(self) -> float:
        return kinect_intrinsics(self.width, self.height)[0]

    @property
    def cx(self) -> float:
        return kinect_intrinsics(self.width, self.height)[2]

    @property
    def cy(self) -> float:
        return kinect_intrinsics(self.width, self.height)[3]


def box_centre(t_s: float, radius_m: float = 0.12, period_s: float = 4.0) -> tuple[float, float]:
    """Where the box is at sim time ``t_s`` (metres, camera x right / y down in the table plane)."""
    angle = 2.0 * np.pi * t_s / period_s
    return radius_m * np.cos(angle), radius_m * np.sin(angle)


def render(camera: DemoCamera, t_s: float, rng: np.random.Generator, box_m: float = 0.08,
           noise_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(rgb8 image (H, W, 3), depth in metres (H, W) float32) of the scene at ``t_s``."""
    v, u = np.mgrid[0:camera.height, 0:camera.width].astype(np.float32)
    depth = np.full((camera.height, camera.width), camera.height_m, dtype=np.float32)
    x_m = (u - camera.cx) / camera.fx * camera.height_m
    y_m = (v - camera.cy) / camera.fx * camera.height_m
    bx, by = box_centre(t_s)
    on_box = (np.abs(x_m - bx) <= box_m / 2) & (np.abs(y_m - by) <= box_m / 2)
    depth[on_box] = camera.height_m - box_m
    if noise_m > 0:
        depth += rng.normal(0.0, noise_m, depth.shape).astype(np.float32)
    rgb = np.empty((camera.height, camera.width, 3), dtype=np.uint8)
    rgb[..., 0] = 150 + (40 * (u / camera.width)).astype(np.uint8)  # a light wooden table with a gentle gradient
    rgb[..., 1] = 120 + (30 * (v / camera.height)).astype(np.uint8)
    rgb[..., 2] = 90
    rgb[on_box] = (200, 40, 40)
    return rgb, depth


def back_project(camera: DemoCamera, depth: np.ndarray, stride: int = 4) -> dict[str, np.ndarray]:
    """Points (x, y, z in the optical frame, metres) of every ``stride``-th pixel with a finite depth."""
    z = depth[::stride, ::stride]
    v, u = np.mgrid[0:camera.height:stride, 0:camera.width:stride].astype(np.float32)
    valid = np.isfinite(z)
    x = (u - camera.cx) / camera.fx * z
    y = (v - camera.cy) / camera.fx * z
    return {"x": x[valid].astype(np.float32), "y": y[valid].astype(np.float32), "z": z[valid].astype(np.float32)}
