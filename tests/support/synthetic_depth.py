"""Analytic depth images for pure perception tests: a pinhole camera ray-cast against horizontal rectangles
(tables, a floor) and yawed boxes, with no renderer."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workers.segmenter.cloud import Intrinsics


@dataclass
class Box:
    """A box standing on z = ``base_z``: footprint centre (x, y), size (length along its yaw, width, height)."""

    x: float
    y: float
    size: tuple[float, float, float]
    yaw: float = 0.0
    base_z: float = 0.72
    colour: tuple[int, int, int] = (190, 150, 90)
    stripe: tuple[float, float] | None = None  # (centre, width) along the box's length of a line painted across it


@dataclass
class Rect:
    """A horizontal rectangle at height z spanning [x0, x1] x [y0, y1] (a table top, a floor)."""

    z: float
    x0: float
    x1: float
    y0: float
    y1: float


@dataclass
class SyntheticCamera:
    """A 640 x 480 Kinect-like camera at the PR2's head, looking down at the table."""

    width: int = 640
    height: int = 480
    position: tuple[float, float, float] = (0.0, 0.0, 1.55)
    pitch_rad: float = 0.95
    rects: list[Rect] = field(default_factory=lambda: [Rect(0.72, 0.42, 1.17, -0.65, 0.65)])
    boxes: list[Box] = field(default_factory=list)

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics(525.0 * self.width / 640, 525.0 * self.height / 480, (self.width - 1) / 2,
                          (self.height - 1) / 2)

    @property
    def pose(self) -> np.ndarray:
        """Optical frame (z ahead, x right, y down) in the robot frame: looking along +x, pitched down."""
        c, s = np.cos(self.pitch_rad), np.sin(self.pitch_rad)
        forward = np.array([c, 0.0, -s])
        right = np.array([0.0, -1.0, 0.0])
        down = np.cross(forward, right)
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([right, down, forward])
        pose[:3, 3] = self.position
        return pose

    def depth(self) -> np.ndarray:
        """(H, W) depth along the optical axis, NaN where no surface is hit."""
        return self.render()[0]

    def render(self) -> tuple[np.ndarray, np.ndarray]:
        """(depth (H, W) as `depth` gives it, colour (H, W, 3) uint8): grey table, each box its colour, a painted
        stripe dark, nothing black."""
        k = self.intrinsics
        rows, cols = np.mgrid[0:self.height, 0:self.width]
        rays = np.stack([(cols - k.cx) / k.fx, (rows - k.cy) / k.fy, np.ones(rows.shape)], -1).reshape(-1, 3)
        pose = self.pose
        directions = rays @ pose[:3, :3].T
        origin = pose[:3, 3]
        best = np.full(len(rays), np.inf)
        colour = np.zeros((len(rays), 3), dtype=np.uint8)
        for rect in self.rects:
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (rect.z - origin[2]) / directions[:, 2]
            hit = origin + directions * t[:, None]
            inside = (t > 0) & (hit[:, 0] >= rect.x0) & (hit[:, 0] <= rect.x1) & (hit[:, 1] >= rect.y0) & (
                hit[:, 1] <= rect.y1)
            nearer = inside & (t < best)
            colour[nearer] = (128, 128, 128)
            best = np.where(nearer, t, best)
        for box in self.boxes:
            c, s = np.cos(box.yaw), np.sin(box.yaw)
            to_box = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
            o = to_box @ (origin - np.array([box.x, box.y, box.base_z + box.size[2] / 2]))
            d = directions @ to_box.T
            half = np.array(box.size) / 2
            with np.errstate(divide="ignore", invalid="ignore"):
                t1, t2 = (-half - o) / d, (half - o) / d
            near = np.nanmax(np.minimum(t1, t2), axis=1)
            far = np.nanmin(np.maximum(t1, t2), axis=1)
            hit = (near <= far) & (near > 0)
            nearer = hit & (near < best)
            colour[nearer] = box.colour
            if box.stripe is not None:
                along = o[0] + d[:, 0] * near
                colour[nearer & (np.abs(along - box.stripe[0]) <= box.stripe[1] / 2)] = (20, 20, 20)
            best = np.where(nearer, near, best)
        # Depth along the optical axis is the ray parameter: the rays have unit z in the optical frame.
        depth = np.where(np.isfinite(best), best, np.nan).reshape(self.height, self.width)
        return depth.astype(np.float32), colour.reshape(self.height, self.width, 3)
