"""Conversions between the segmentation's arrays and the perception messages (both ways, lossless for what the
messages carry)."""

from __future__ import annotations

import numpy as np

from schemas.geometry import Vector3
from schemas.perception import Cluster, Footprint, Point2, Rectangle2, TableModel
from workers.segmenter.footprint import Rectangle
from workers.segmenter.cluster import SegmentedCluster
from workers.segmenter.table import TableFit


def table_message(table: TableFit, **fields) -> TableModel:
    """The `TableModel` of a table fit."""
    n = table.normal
    return TableModel(status=table.status, reason=table.reason, normal=Vector3(*map(float, n)),
                      offset_m=float(table.offset_m), height_m=float(-table.offset_m / n[2]) if n[2] else 0.0,
                      tilt_rad=float(table.tilt_rad), polygon=[Point2(float(x), float(y)) for x, y in table.polygon],
                      inliers=int(table.inliers), planes_seen=int(table.planes_seen), kept=table.kept, **fields)


def footprint_message(cluster: SegmentedCluster) -> Footprint:
    """The `Footprint` of a segmented cluster: its boundary, minimum-area rectangle and height."""
    r = cluster.rectangle
    return Footprint(boundary=[Point2(float(x), float(y)) for x, y in cluster.boundary],
                     rectangle=Rectangle2(centre=Point2(*r.centre), length_m=r.length_m, width_m=r.width_m,
                                          angle_rad=r.angle_rad),
                     height_m=cluster.height_m)


def cluster_message(index: int, cluster: SegmentedCluster) -> Cluster:
    """The `Cluster` message of a segmented cluster."""
    footprint = footprint_message(cluster)
    return Cluster(cluster_id=index, centroid=Vector3(*map(float, cluster.centroid)), point_count=cluster.point_count,
                   points_xyz=np.ascontiguousarray(cluster.points, dtype="<f4").tobytes(),
                   pixels_uv=np.ascontiguousarray(cluster.pixels, dtype="<u2").tobytes(),
                   footprint=footprint.boundary, rectangle=footprint.rectangle, height_m=footprint.height_m,
                   robot_adjacent_fraction=cluster.robot_adjacent_fraction,
                   occlusion_edge=b"" if cluster.occlusion_edge is None
                   else np.ascontiguousarray(cluster.occlusion_edge, dtype=np.uint8).tobytes())


def cluster_from_message(message: Cluster) -> SegmentedCluster:
    """The segmented cluster a `Cluster` message carries.

    Raises:
        ValueError: the point and pixel arrays differ in length, or are not whole points.
    """
    if len(message.points_xyz) % 12 or len(message.pixels_uv) % 4:
        raise ValueError(f"cluster {message.cluster_id}: points or pixels are not whole records")
    points, pixels = message.points, message.pixels
    if len(points) != len(pixels):
        raise ValueError(f"cluster {message.cluster_id}: {len(points)} points but {len(pixels)} pixels")
    occlusion_edge = message.occlusion_edge_mask
    if occlusion_edge is not None and len(occlusion_edge) != len(points):
        raise ValueError(f"cluster {message.cluster_id}: {len(points)} points but {len(occlusion_edge)} "
                         "occlusion-edge flags")
    r = message.rectangle
    c = message.centroid
    return SegmentedCluster(points=points, pixels=pixels, point_count=message.point_count,
                            centroid=np.array([c.x, c.y, c.z]), boundary=message.footprint_array,
                            rectangle=Rectangle((r.centre.x, r.centre.y), r.length_m, r.width_m, r.angle_rad),
                            height_m=message.height_m, robot_adjacent_fraction=message.robot_adjacent_fraction,
                            occlusion_edge=occlusion_edge)
