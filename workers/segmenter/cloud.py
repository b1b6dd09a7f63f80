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


def valid_pixels(depth_m: np.ndarray, stride: int = 1) -> np.ndarray:
    """(ceil(H / stride), ceil(W / stride)) bool: the pixels of every ``stride``-th row and column with depth
    (finite and positive)."""
    sampled = depth_m[::stride, ::stride]
    return np.isfinite(sampled) & (sampled > 0)


def backproject(depth_m: np.ndarray, intrinsics: Intrinsics, stride: int = 1,
                exclude: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The 3D points of the valid (finite, positive) depth pixels in the optical frame, and their pixels.

    Args:
        depth_m: (H, W) depth along the optical axis, metres; NaN where there is no return.
        intrinsics: The camera's pinhole model.
        stride: Take every ``stride``-th row and column (2 at 640 x 480 is a 4 mm grid at 1 m, finer than the
            5 mm voxels the segmentation keeps anyway).
        exclude: (H, W) bool, True on pixels to leave out (the robot's, under its grown self-mask).

    Returns:
        points (n, 3) float32 metres, and pixels (n, 2) uint16 (column, row) in the full image, in row-major
        pixel order.
    """
    depth = np.asarray(depth_m, dtype=np.float32)
    if depth.ndim != 2:
        raise ValueError(f"a depth image is (H, W), got shape {depth.shape}")
    valid = valid_pixels(depth, stride)
    if exclude is not None:
        valid &= ~np.asarray(exclude, dtype=bool)[::stride, ::stride]
    # the depths by the mask, in np.nonzero's row-major order: several times quicker than indexing by its two arrays
    z = depth[::stride, ::stride][valid]
    rows, cols = np.nonzero(valid)
    rows = rows * stride
    cols = cols * stride
    points = np.empty((len(z), 3), dtype=np.float32)  # each column computed in float64, stored as float32
    points[:, 0] = (cols - intrinsics.cx) * z / intrinsics.fx
    points[:, 1] = (rows - intrinsics.cy) * z / intrinsics.fy
    points[:, 2] = z
    pixels = np.empty((len(z), 2), dtype=np.uint16)
    pixels[:, 0], pixels[:, 1] = cols, rows
    return points, pixels


def transform(points: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """``points`` (n, 3) mapped by the 4 x 4 rigid transform ``matrix``."""
    matrix = np.asarray(matrix, dtype=np.float32)
    return points @ matrix[:3, :3].T + matrix[:3, 3]
