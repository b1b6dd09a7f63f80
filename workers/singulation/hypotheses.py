"""Object hypotheses from image edges (ch. 2.2.1): each edge on a cluster, lifted to 3D, splits it in two.

An edge (`edges.edge_components`) belongs to the cluster whose points' pixels it covers (within ``pixel_radius``,
the clusters' points being downsampled); those points are the edge's 3D points. An edge with fewer than
``min_edge_points`` of them gives no hypothesis (too few to fit a line). 3D lines are fitted to them by RANSAC
(`fit_line_ransac`, inlier threshold ``line_threshold_m``, 0.005 m as in the original), one after another on the
points the earlier lines left (up to ``lines_per_edge``): an edge image joins a painted line to the object's outline
where they meet, and each straight part is its own boundary candidate. A line's direction in the table plane, v,
and the normal n = v x z define the vertical splitting plane through the line's point (a vertical line, a box's
corner, defines none). The cluster's
points on either side are the hypothesised objects A and B; a split that leaves fewer than ``min_side_points`` or
``min_side_fraction`` of the points more than ``side_margin_m`` beyond the plane on one side lies on the cluster's
outline against free space, not between two objects, and is dropped (the margin keeps a face seen edge-on, split
down its middle by a line along its foot, from counting as a side).

Each boundary's orientation is the splitting plane's angle in the cluster's own frame (its tracked rotation since
it was first seen), in (-pi/2, pi/2].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HypothesisParams:
    """See the module docstring."""

    pixel_radius: int = 2
    min_edge_points: int = 8
    line_threshold_m: float = 0.005
    ransac_iterations: int = 200
    lines_per_edge: int = 8
    min_side_points: int = 10
    min_side_fraction: float = 0.08
    side_margin_m: float = 0.01


@dataclass(frozen=True)
class Boundary:
    """One boundary hypothesis of a cluster.

    Attributes:
        edge: Index of the edge it came from.
        point: (3,) a point of the fitted 3D line.
        direction: (2,) unit direction of the line in the table plane.
        angle_rad: The splitting plane's orientation in the cluster's frame, (-pi/2, pi/2].
        side_a: (n,) which of the cluster's points lie on side A (the others on B).
        ratio: R_AB = min(|A|, |B|) / max(|A|, |B|).
        inliers: Edge points within the line threshold.
    """

    edge: int
    point: np.ndarray
    direction: np.ndarray
    angle_rad: float
    side_a: np.ndarray
    ratio: float
    inliers: int

    @property
    def normal(self) -> np.ndarray:
        """(2,) the splitting plane's normal in the table plane, v x z."""
        return np.array([self.direction[1], -self.direction[0]])


def half_turn_angle(angle_rad: float) -> float:
    """An undirected line's angle folded into (-pi/2, pi/2]."""
    folded = math.fmod(angle_rad, math.pi)
    if folded <= -math.pi / 2:
        folded += math.pi
    elif folded > math.pi / 2:
        folded -= math.pi
    return folded


def fit_line_ransac(points: np.ndarray, threshold_m: float, iterations: int, rng: np.random.Generator
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A 3D line through ``points`` ((k, 3)) by RANSAC: (point, unit direction, inlier mask), refitted to the inliers
    by their principal axis; None for fewer than 2 distinct points. Every hypothesis (a pair of points) is scored in
    one array pass; the first with the most inliers wins. (None of the project's libraries fits 3D lines by
    RANSAC: Open3D fits planes, scikit-learn regresses y on x.)"""
    points = np.asarray(points, dtype=float)
    if len(points) < 2:
        return None
    first = rng.integers(0, len(points), iterations)
    second = (first + rng.integers(1, len(points), iterations)) % len(points)  # never the same point twice
    direction = points[second] - points[first]
    length = np.linalg.norm(direction, axis=1)
    usable = length >= 1e-6
    if not usable.any():
        return None
    direction = direction[usable] / length[usable, None]
    centred = points - points.mean(axis=0)  # centimetre-sized values: the expansion below loses nothing
    a = centred[first[usable]]
    # |p - a|^2 - ((p - a) . d)^2 for every hypothesis (rows) and point (columns), expanded into matrix products
    along = direction @ centred.T - np.einsum("ij,ij->i", direction, a)[:, None]
    squared = (np.einsum("kj,kj->k", centred, centred)[None, :] - 2.0 * (a @ centred.T)
               + np.einsum("ij,ij->i", a, a)[:, None] - along ** 2)
    inliers = squared <= threshold_m ** 2
    best = inliers[int(np.argmax(inliers.sum(axis=1)))]
    if best.sum() < 2:
        return None
    chosen = points[best]
    centre = chosen.mean(axis=0)
    _, _, axes = np.linalg.svd(chosen - centre)
    return centre, axes[0], best


def _points_on_edges(pixels: np.ndarray, image_shape: tuple[int, int], edges: list[np.ndarray],
                     radius: int) -> dict[int, np.ndarray]:
    """Edge index -> the indices of ``pixels`` within ``radius`` pixels of it (a square window: the edge dilated
    by a (2r+1)-square), for the edges that have any."""
    labels = np.zeros(image_shape, dtype=np.int32)
    for index, edge in enumerate(edges):
        labels[edge[:, 1], edge[:, 0]] = index + 1
    rows = pixels[:, 1].clip(0, image_shape[0] - 1)
    columns = pixels[:, 0].clip(0, image_shape[1] - 1)
    near = np.zeros((len(pixels), (2 * radius + 1) ** 2), dtype=np.int32)
    k = 0
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            near[:, k] = labels[(rows + dy).clip(0, image_shape[0] - 1), (columns + dx).clip(0, image_shape[1] - 1)]
            k += 1
    found = {}
    for label in np.unique(near[near > 0]):
        found[int(label) - 1] = np.nonzero(np.any(near == label, axis=1))[0]
    return found


def boundary_hypotheses(points: np.ndarray, pixels: np.ndarray, image_shape: tuple[int, int],
                        edges: list[np.ndarray], frame_angle_rad: float = 0.0,
                        params: HypothesisParams = HypothesisParams(), seed: int = 0) -> list[Boundary]:
    """The boundary hypotheses of one cluster (see the module docstring).

    Args:
        points: (n, 3) the cluster's points, robot frame.
        pixels: (n, 2) their image (column, row).
        image_shape: (rows, columns) of the image the edges are in.
        edges: The frame's edges, (k, 2) (column, row) pixel arrays.
        frame_angle_rad: The cluster frame's rotation in the robot frame (its tracked turn).
        seed: Seeds RANSAC.
    """
    points, pixels = np.asarray(points, dtype=float), np.asarray(pixels, dtype=int)
    rng = np.random.default_rng(seed)
    boundaries = []
    on_edges = _points_on_edges(pixels, tuple(image_shape), edges, params.pixel_radius) if len(pixels) else {}
    for index, remaining in sorted(on_edges.items()):
        for _ in range(params.lines_per_edge):
            if len(remaining) < params.min_edge_points:
                break
            line = fit_line_ransac(points[remaining], params.line_threshold_m, params.ransac_iterations, rng)
            if line is None or line[2].sum() < params.min_edge_points:
                break
            point, direction, inliers = line
            remaining = remaining[~inliers]
            boundary = _split(points, point, direction, int(inliers.sum()), index, frame_angle_rad, params)
            if boundary is not None:
                boundaries.append(boundary)
    return boundaries


def _split(points: np.ndarray, point: np.ndarray, direction: np.ndarray, inliers: int, edge: int,
           frame_angle_rad: float, params: HypothesisParams) -> Boundary | None:
    """The hypothesis of a fitted line: the cluster split by its vertical plane (None: a vertical line, or a split
    with too few points on a side)."""
    planar = direction[:2]
    if np.linalg.norm(planar) < 0.3:  # within 17 degrees of vertical
        return None
    planar = planar / np.linalg.norm(planar)
    normal = np.array([planar[1], -planar[0]])
    signed = (points[:, :2] - point[:2]) @ normal
    side_a = signed > 0
    clear = int((signed > params.side_margin_m).sum()), int((signed < -params.side_margin_m).sum())
    if min(clear) < max(params.min_side_points, params.min_side_fraction * len(points)):
        return None
    a, b = int(side_a.sum()), int((~side_a).sum())
    angle = half_turn_angle(math.atan2(planar[1], planar[0]) - frame_angle_rad)
    return Boundary(edge, point, planar, angle, side_a, min(a, b) / max(a, b), inliers)


def orientation_bin(angle_rad: float, bins: int) -> int:
    """The bin of an orientation in (-pi/2, pi/2] among ``bins`` equal bins."""
    return int(min(bins - 1, max(0, math.floor((half_turn_angle(angle_rad) + math.pi / 2) / (math.pi / bins)))))


def boundary_histogram(boundaries: list[Boundary], bins: int) -> np.ndarray:
    """(bins,) how many boundaries lie in each orientation bin."""
    histogram = np.zeros(bins, dtype=int)
    for boundary in boundaries:
        histogram[orientation_bin(boundary.angle_rad, bins)] += 1
    return histogram


__all__ = ["Boundary", "HypothesisParams", "boundary_histogram", "boundary_hypotheses", "fit_line_ransac",
           "half_turn_angle", "orientation_bin"]
