"""Depth images to point clouds: pinhole back-projection and rigid transforms (pure numpy)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics, pixels: focal lengths and principal point (the optical frame: x right, y down, z ahead)."""

    fx: float
    fy: float
    cx: float
    cy: float


def backproject(depth_m: np.ndarray, intrinsics: Intrinsics, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The 3D points of the valid (finite, positive) depth pixels in the optical frame, and their pixels.

    Args:
        depth_m: (H, W) depth along the optical axis, metres; NaN where there is no return.
        intrinsics: The camera's pinhole model.
        stride: Take every ``stride``-th row and column (2 at 640 x 480 is a 4 mm grid at 1 m, finer than the
            5 mm voxels the segmentation keeps anyway).

    Returns:
        points (n, 3) float32 metres, and pixels (n, 2) uint16 (column, row) in the full image.
    """
    depth = np.asarray(depth_m, dtype=np.float32)
    if depth.ndim != 2:
        raise ValueError(f"a depth image is (H, W), got shape {depth.shape}")
    sampled = depth[::stride, ::stride]
    rows, cols = np.nonzero(np.isfinite(sampled) & (sampled > 0))
    z = sampled[rows, cols]
    rows = rows * stride
    cols = cols * stride
    x = (cols - intrinsics.cx) * z / intrinsics.fx
    y = (rows - intrinsics.cy) * z / intrinsics.fy
    points = np.stack([x, y, z], axis=1).astype(np.float32)
    return points, np.stack([cols, rows], axis=1).astype(np.uint16)


def transform(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``points`` (n, 3) mapped by the 4 x 4 rigid transform ``matrix``."""
    matrix = np.asarray(matrix, dtype=np.float32)
    return points @ matrix[:3, :3].T + matrix[:3, 3]
