"""Rigid registration of two clusters by ICP (Open3D), for keeping cluster identity across pushes (ch. 2.2.3).

Point-to-point or point-to-plane (normals estimated on the target), with the fitness (share of source points with
a correspondence within ``max_distance_m``) and the inlier RMSE that decide whether two clusters are one object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

METHODS = {
    "point_to_point": o3d.pipelines.registration.TransformationEstimationPointToPoint,
    "point_to_plane": o3d.pipelines.registration.TransformationEstimationPointToPlane,
}


@dataclass(frozen=True)
class IcpResult:
    """An ICP alignment: ``transform`` (4 x 4) maps source points onto the target.

    Attributes:
        transform: The rigid transform.
        fitness: Share of source points with a target point within the correspondence distance, 0..1.
        inlier_rmse_m: RMS distance of those correspondences.
        correspondences: Their number.
    """

    transform: np.ndarray
    fitness: float
    inlier_rmse_m: float
    correspondences: int

    @property
    def yaw_rad(self) -> float:
        """The transform's rotation about the vertical."""
        return float(np.arctan2(self.transform[1, 0], self.transform[0, 0]))


def _cloud(points: np.ndarray) -> o3d.geometry.PointCloud:
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"ICP needs a non-empty (n, 3) point array, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise ValueError("ICP points must be finite")
    return o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))


def register(source: np.ndarray, target: np.ndarray, method: str = "point_to_point", max_distance_m: float = 0.02,
             initial: np.ndarray | None = None, iterations: int = 100, centre_first: bool = True) -> IcpResult:
    """Aligns ``source`` (n, 3) to ``target`` (m, 3).

    Args:
        method: ``point_to_point`` or ``point_to_plane``.
        max_distance_m: Correspondence distance.
        initial: Starting transform; by default the translation between the centroids when ``centre_first``
            (a pushed object moves further than ICP's basin otherwise), else the identity.
        iterations: At most this many ICP iterations.

    Raises:
        ValueError: an unknown method, or empty or non-finite points.
    """
    try:
        estimation = METHODS[method]()
    except KeyError:
        raise ValueError(f"unknown ICP method {method!r}; known: {', '.join(METHODS)}") from None
    source_cloud, target_cloud = _cloud(source), _cloud(target)
    if initial is None:
        initial = np.eye(4)
        if centre_first:
            initial[:3, 3] = np.mean(target, axis=0) - np.mean(source, axis=0)
    if method == "point_to_plane":
        target_cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * max_distance_m, max_nn=30))
    result = o3d.pipelines.registration.registration_icp(
        source_cloud, target_cloud, max_distance_m, np.asarray(initial, dtype=np.float64), estimation,
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=iterations))
    return IcpResult(np.asarray(result.transformation).copy(), float(result.fitness), float(result.inlier_rmse),
                     len(result.correspondence_set))
