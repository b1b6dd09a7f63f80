"""One segmented object cluster as arrays: what the segmentation produces and the tracker's proxies consume.

Kept apart from `segmentation` (which needs Open3D for the table) so that the proxies, and whoever reads their
registry, import no point-cloud library.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workers.segmenter.footprint import Rectangle


@dataclass
class SegmentedCluster:
    """One cluster (see `schemas.perception.Cluster` for the fields' meaning)."""

    points: np.ndarray  # (n, 3) float32, robot frame
    pixels: np.ndarray  # (n, 2) uint16, column and row
    point_count: int
    centroid: np.ndarray
    boundary: np.ndarray  # (m, 2), counter-clockwise
    rectangle: Rectangle
    height_m: float
    robot_adjacent_fraction: float
    # (n,) bool: the point borders a robot pixel nearer the camera (an occlusion edge); None: not known
    occlusion_edge: np.ndarray | None = None
