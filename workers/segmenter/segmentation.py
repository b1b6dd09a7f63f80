"""The segmentation pipeline of one RGB-D frame (ch. 2.2.1, 3.3, 5.5.2), pure: arrays in, clusters out.

1. Back-project the valid depth pixels (every ``stride``-th row and column) and move them into the robot frame.
2. Remove the robot: pixels under the self-mask, grown by ``mask_dilation_px`` (the thesis projected the robot model
   into the image; a grown mask absorbs small calibration error at the arm's silhouette).
3. Find the table (`table.find_table`); keep the points between ``min_height_m`` and ``max_height_m`` above it
   and inside its outline (points below the table and beyond its edges go). The lower bound grows with range to
   ``noise_sigmas`` times the Kinect's axial noise, sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 m (Nguyen, Izadi and
   Lovell 2012), so far table pixels lifted by noise do not become objects.
4. Downsample to ``voxel_m`` voxels, one representative point (and its pixel) per voxel.
5. Euclidean clustering with tolerance ``cluster_tolerance_m`` (connected components of the neighbour graph;
   scipy's k-d tree and csgraph) on a coarser ``cluster_voxel_m`` grid, each fine voxel taking its coarse voxel's
   cluster: a gap wider than the tolerance still separates (representatives are real points on either side of
   it), a surface stays connected, and the neighbour graph is a sixteenth of the size. Heights count
   ``cluster_vertical_scale`` of their difference: objects stand apart across the table, while a part of one
   object can sit below another part with only a vertical gap in view (a mug's handle 2 cm under its rim, the
   handle's side of the body hidden, split off at full scale in 2 of 12 headings). Clusters of
   ``min_cluster_points`` to ``max_cluster_points`` fine voxels are kept, and smaller ones down to
   ``min_occluded_cluster_points`` when some of their pixels lie in the ring around the self-mask (step 6): an
   object the arm covers shows only a sliver (a 4 cm bottle under the overhead hand: 14-16 voxels of its 196),
   while noise speckles away from the arm still need the full size.
6. Drop arm remnants the mask missed: a cluster whose pixels lie mostly (``robot_remnant_fraction``) in a ring of
   ``robot_ring_px`` around the self-mask is a piece of arm, not an object. An object being pushed touches the
   ring only along its contact side.
7. Per cluster: centroid, point count, the concave footprint boundary and minimum-area rectangle, height, and
   which of its points lie on an occlusion edge: within ``robot_ring_px`` of a robot pixel more than
   ``occlusion_margin_m`` nearer the camera (the robot hides what lies beyond them, so the object may go on there;
   where the robot is behind the object, the object's edge is its own).

Defaults follow the original implementation (table 0.015 m / 5 degrees, voxel 0.005 m, cluster sizes) except the
cluster tolerance: 0.02 m instead of 0.03, so objects 2 cm apart are told apart (ch. 2 reasons about separations).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from workers.segmenter.cloud import Intrinsics, backproject, transform, valid_pixels
from workers.segmenter.cluster import SegmentedCluster
from workers.segmenter.footprint import concave_boundary, min_area_rectangle
from workers.segmenter.table import NO_DEPTH, OK, TableConfig, TableFit, find_table


@dataclass(frozen=True)
class SegmenterConfig:
    """The pipeline's parameters (see the module docstring for each step)."""

    stride: int = 2
    table: TableConfig = field(default_factory=TableConfig)
    min_height_m: float = 0.006
    max_height_m: float = 0.5
    table_margin_m: float = 0.0
    mask_dilation_px: int = 3
    robot_ring_px: int = 6
    robot_remnant_fraction: float = 0.8
    occlusion_margin_m: float = 0.01
    voxel_m: float = 0.005
    cluster_tolerance_m: float = 0.02
    cluster_vertical_scale: float = 0.5
    cluster_voxel_m: float = 0.01
    min_cluster_points: int = 30
    min_occluded_cluster_points: int = 10
    max_cluster_points: int = 25000
    footprint_cell_m: float = 0.005
    noise_sigmas: float = 3.0
    seed: int = 0


@dataclass
class Segmentation:
    """The result for one frame: the table and the clusters (largest first), or the reason there are none."""

    status: str
    reason: str
    table: TableFit
    clusters: list[SegmentedCluster]
    robot_clusters_dropped: int = 0


def _voxel_representatives(points: np.ndarray, voxel_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices of one point per occupied voxel, each point's voxel (an index into those), and each voxel's count."""
    keys = np.floor(points / voxel_m).astype(np.int64)
    keys -= keys.min(axis=0)
    span = keys.max(axis=0) + 1
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, first, inverse, counts = np.unique(flat, return_index=True, return_inverse=True, return_counts=True)
    return first, inverse, counts


def euclidean_clusters(points: np.ndarray, tolerance_m: float) -> np.ndarray:
    """A label per point: points closer than ``tolerance_m`` share a cluster, transitively."""
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(points).query_pairs(tolerance_m, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(points), len(points)))
    _, labels = connected_components(graph, directed=False)
    return labels


def segment(depth_m: np.ndarray, intrinsics: Intrinsics, camera_to_robot: np.ndarray,
            self_mask: np.ndarray | None = None, config: SegmenterConfig = SegmenterConfig(),
            known_table: TableFit | None = None) -> Segmentation:
    """Segments one frame (see the module docstring).

    Args:
        depth_m: (H, W) depth, metres, NaN where there is none.
        intrinsics: The depth camera's pinhole model.
        camera_to_robot: 4 x 4 pose of the optical frame in the robot frame.
        self_mask: (H, W) bool, True on robot pixels; None when no robot is in view.
        config: Parameters.
        known_table: A table found before, kept while it still holds (`table.find_table`).
    """
    depth_m = np.asarray(depth_m, dtype=np.float32)
    grown = ring = nearest_robot_m = None
    if self_mask is not None and np.any(self_mask):
        mask = np.asarray(self_mask, dtype=np.uint8)
        grown = cv2.dilate(mask, np.ones((2 * config.mask_dilation_px + 1,) * 2, np.uint8)).astype(bool)
        ring_kernel = np.ones((2 * config.robot_ring_px + 1,) * 2, np.uint8)
        ring = cv2.dilate(mask, ring_kernel).astype(bool)
        # the nearest robot depth within the ring of each pixel (a minimum filter: erosion), for occlusion edges
        robot_depth_m = np.where(np.asarray(self_mask, dtype=bool) & np.isfinite(depth_m), depth_m, np.float32(np.inf))
        nearest_robot_m = cv2.erode(robot_depth_m, ring_kernel, borderType=cv2.BORDER_CONSTANT,
                                    borderValue=float(np.inf))
    # the robot's pixels are left out as they are back-projected (selecting rows of the cloud afterwards cost
    # several times what the whole back-projection costs)
    points_cam, pixels = backproject(depth_m, intrinsics, config.stride, exclude=grown)
    if len(points_cam) == 0 and (grown is None or not valid_pixels(depth_m, config.stride).any()):
        fit = TableFit(NO_DEPTH, "the depth image has no valid pixel")
        return Segmentation(fit.status, fit.reason, fit, [])
    points = transform(points_cam, camera_to_robot)
    table = find_table(points, config.table, config.seed, known_table)
    if not table.ok:
        return Segmentation(table.status, table.reason, table, [])
    heights = table.heights(points)
    sigma_z = 0.0012 + 0.0019 * (points_cam[:, 2] - 0.4) ** 2
    floor = np.maximum(config.min_height_m, config.noise_sigmas * sigma_z)
    above = (heights > floor) & (heights < config.max_height_m)
    above[above] = table.contains_xy(np.compress(above, points[:, :2], axis=0), config.table_margin_m)
    # np.compress: several times quicker than a boolean index on the rows of a narrow (n, k) array
    points, pixels, heights = (np.compress(above, a, axis=0) for a in (points, pixels, heights))
    if len(points) == 0:
        return Segmentation(OK, "", table, [])
    first, _, counts = _voxel_representatives(points, config.voxel_m)
    points, pixels, heights = points[first], pixels[first], heights[first]
    coarse, coarse_of, _ = _voxel_representatives(points, config.cluster_voxel_m)
    scale = np.array([1.0, 1.0, config.cluster_vertical_scale], dtype=points.dtype)
    labels = euclidean_clusters(points[coarse] * scale, config.cluster_tolerance_m)[coarse_of]
    clusters, dropped = [], 0
    # each cluster's members, ascending, from one stable sort (not a pass over every point for each of ~16 labels)
    sizes = np.bincount(labels)
    by_label, ends = np.argsort(labels, kind="stable"), np.cumsum(sizes)
    for label in np.flatnonzero((sizes >= config.min_occluded_cluster_points) & (sizes <= config.max_cluster_points)):
        members = by_label[ends[label] - sizes[label]:ends[label]]
        near_robot, occlusion_edge = 0.0, None
        if ring is not None:
            uv = pixels[members]
            near_robot = float(ring[uv[:, 1], uv[:, 0]].mean())
            if near_robot >= config.robot_remnant_fraction:
                dropped += 1
                continue
            occlusion_edge = (nearest_robot_m[uv[:, 1], uv[:, 0]]
                              < depth_m[uv[:, 1], uv[:, 0]] - config.occlusion_margin_m)
        if len(members) < config.min_cluster_points and near_robot == 0.0:
            continue
        cluster_points = points[members]
        xy = cluster_points[:, :2].astype(float)
        clusters.append(SegmentedCluster(
            points=cluster_points, pixels=pixels[members], point_count=int(counts[members].sum()),
            centroid=cluster_points.mean(axis=0, dtype=np.float64), boundary=concave_boundary(xy, config.footprint_cell_m),
            rectangle=min_area_rectangle(xy), height_m=float(heights[members].max()),
            robot_adjacent_fraction=near_robot, occlusion_edge=occlusion_edge))
    clusters.sort(key=lambda c: -c.point_count)
    return Segmentation(OK, "", table, clusters, dropped)
