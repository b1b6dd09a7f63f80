"""Perception messages: the table model, the object clusters of each frame, and the tracked object's state.

Frames: everything is in the robot frame ``base_footprint`` (x forward, y left, z up, metres) unless a field says
otherwise. Status strings are part of the contract: ``ok`` or a short code (``no_depth``, ``no_table``, ...) with a
human-readable ``reason``.
"""

from __future__ import annotations

import msgspec
import numpy as np

from schemas.base import Message
from schemas.geometry import Vector3


class Point2(msgspec.Struct, array_like=True):
    """A point in the table plane: (x, y), metres, robot frame."""

    x: float
    y: float


class Rectangle2(msgspec.Struct, kw_only=True):
    """A rotated rectangle in the table plane (the minimum-area rectangle of a footprint).

    Attributes:
        centre: Its centre.
        length_m: The longer side.
        width_m: The shorter side.
        angle_rad: Direction of the longer side from the x axis, in [-pi/2, pi/2).
    """

    centre: Point2
    length_m: float
    width_m: float
    angle_rad: float


class TableModel(Message, kw_only=True):
    """The supporting table found in one frame (topic ``perception/table``).

    Attributes:
        status: ``ok``, ``no_depth`` (no valid depth pixel), or ``no_table`` (no horizontal plane in view).
        reason: Why, when not ok.
        normal: Unit normal of the plane, pointing up.
        offset_m: d of the plane n . p + d = 0.
        height_m: The plane's height at the robot's origin.
        tilt_rad: Angle between the normal and the vertical.
        polygon: Convex outline of the table's inlier points, counter-clockwise.
        inliers: Points on the plane.
        planes_seen: Planes RANSAC found before choosing (several when, say, the floor is in view too).
        kept: The table of an earlier frame, kept because it still holds (nothing was searched for in this one).
    """

    schema_name = "pushlab.perception.TableModel"

    status: str = "ok"
    reason: str = ""
    normal: Vector3 = msgspec.field(default_factory=lambda: Vector3(0.0, 0.0, 1.0))
    offset_m: float = 0.0
    height_m: float = 0.0
    tilt_rad: float = 0.0
    polygon: list[Point2] = []
    inliers: int = 0
    planes_seen: int = 0
    kept: bool = False


class Cluster(msgspec.Struct, kw_only=True):
    """One object hypothesis: a Euclidean cluster of the points above the table.

    Attributes:
        cluster_id: Index in this frame (ids are not kept across frames; the tracker and ICP keep identity).
        centroid: 3D centroid of its points.
        point_count: Points before voxel downsampling.
        points_xyz: Downsampled points, float32 little-endian, shape (n, 3), metres.
        pixels_uv: Image column and row of each downsampled point, uint16 little-endian, shape (n, 2).
        footprint: Ordered boundary (concave hull) of the points projected on the table, counter-clockwise.
        rectangle: Minimum-area rectangle of the footprint.
        height_m: Top of the cluster above the table.
        robot_adjacent_fraction: Share of its pixels next to the robot's self-mask (arm remnants are near 1).
        occlusion_edge: Per downsampled point, uint8 1 where it lies within the segmenter's ring of a robot pixel
            nearer the camera (the robot hides what lies beyond it: the object may go on under the robot there);
            empty when not known (no robot in view, or a log from before the field).
    """

    cluster_id: int
    centroid: Vector3
    point_count: int
    points_xyz: bytes
    pixels_uv: bytes
    footprint: list[Point2]
    rectangle: Rectangle2
    height_m: float
    robot_adjacent_fraction: float = 0.0
    occlusion_edge: bytes = b""

    @property
    def points(self) -> np.ndarray:
        """``points_xyz`` as an (n, 3) float32 array."""
        return np.frombuffer(self.points_xyz, dtype="<f4").reshape(-1, 3)

    @property
    def pixels(self) -> np.ndarray:
        """``pixels_uv`` as an (n, 2) uint16 array (column, row)."""
        return np.frombuffer(self.pixels_uv, dtype="<u2").reshape(-1, 2)

    @property
    def occlusion_edge_mask(self) -> np.ndarray | None:
        """``occlusion_edge`` as an (n,) bool array; None when not known."""
        return np.frombuffer(self.occlusion_edge, dtype=np.uint8).astype(bool) if self.occlusion_edge else None

    @property
    def footprint_array(self) -> np.ndarray:
        """``footprint`` as an (m, 2) float array."""
        return np.array([(p.x, p.y) for p in self.footprint], dtype=float).reshape(-1, 2)


class Clusters(Message, kw_only=True):
    """The segmentation of one camera frame (topic ``perception/clusters``); the header stamp is the frame's.

    Attributes:
        status: ``ok`` or the table's failure code (then there are no clusters).
        reason: Why, when not ok.
        table: The table model of this frame.
        clusters: Object clusters, largest first.
        robot_clusters_dropped: Clusters discarded as arm remnants the self-mask missed.
        image_width: Columns of the source image (pixel coordinates refer to it).
        image_height: Rows of the source image.
    """

    schema_name = "pushlab.perception.Clusters"

    status: str = "ok"
    reason: str = ""
    table: TableModel = msgspec.field(default_factory=TableModel)
    clusters: list[Cluster] = []
    robot_clusters_dropped: int = 0
    image_width: int = 0
    image_height: int = 0


class ObjectState(msgspec.Struct, kw_only=True):
    """An object's planar state in the robot frame and how sure the estimate is: the one object-state contract.

    The tracker publishes it (`TrackedObject.object`), the control laws read it (``ControlState.object``) and the
    control record logs it (`schemas.control.ControlRecord.object`), the same struct throughout.

    Attributes:
        x_m: Position, robot frame.
        y_m: Position.
        theta_rad: Orientation about the vertical, unwrapped over time (None for proxies without one).
        x_dot_mps: Velocity, from the previous detection over sim time.
        y_dot_mps: Velocity.
        theta_dot_radps: Angular velocity (None without orientation).
        occluded_fraction: Share of the object not seen now, 0..1: of its model, for a proxy that registers one
            (``registered_model``), else of its first-seen footprint area.
        fit_quality: The proxy's own quality, 0 (poor) .. 1 (good).
        fit_residual_m: RMS distance of the seen points to the proxy's model (None for proxies without one).
        frames_since_good_fit: Frames since the proxy's fit was last good (0: this frame's is).
    """

    x_m: float = 0.0
    y_m: float = 0.0
    theta_rad: float | None = None
    x_dot_mps: float = 0.0
    y_dot_mps: float = 0.0
    theta_dot_radps: float | None = None
    occluded_fraction: float = 0.0
    fit_quality: float = 0.0
    fit_residual_m: float | None = None
    frames_since_good_fit: int = 0

    @property
    def xy(self) -> np.ndarray:
        """(x, y) as an array, metres."""
        return np.array([self.x_m, self.y_m])


class Footprint(msgspec.Struct, kw_only=True):
    """The outline of a tracked cluster on the table: what a behaviour plans its contact from.

    Attributes:
        boundary: Ordered boundary (concave hull) of the cluster's points on the table, counter-clockwise.
        rectangle: Its minimum-area rectangle.
        height_m: The cluster's top above the table.
    """

    boundary: list[Point2]
    rectangle: Rectangle2
    height_m: float

    @property
    def boundary_array(self) -> np.ndarray:
        """``boundary`` as an (m, 2) float array."""
        return np.array([(p.x, p.y) for p in self.boundary], dtype=float).reshape(-1, 2)


class TrackedObject(Message, kw_only=True):
    """The tracked object in one frame (topic ``perception/track``), as one perceptual proxy sees it.

    Version 2 nests the state in `ObjectState` and carries the tracked cluster's footprint (version 1 had the
    state's fields flat and no footprint).

    Attributes:
        proxy: The proxy's registered name.
        detected: False when the object was not found this frame (the state then repeats the last estimate with
            zero velocities, and there is no footprint).
        reason: Why not detected.
        object: The object's state.
        point_count: Points of the tracked cluster.
        cluster_id: The cluster chosen in this frame's `Clusters`, -1 when none.
        footprint: The tracked cluster's outline (None when not detected).
        hidden_by_hand: Not detected, but hidden by a hand that is at it: the state is the proxy's model carried
            with the hand (proxies that follow the hand only), not a repeat.
    """

    schema_name = "pushlab.perception.TrackedObject"
    schema_version = 2

    proxy: str
    detected: bool
    reason: str = ""
    object: ObjectState = msgspec.field(default_factory=ObjectState)
    point_count: int = 0
    cluster_id: int = -1
    footprint: Footprint | None = None
    hidden_by_hand: bool = False


class TrackerResetRequest(Message, kw_only=True):
    """Forget the tracked object: the next frame's largest cluster is taken (at the start of each episode).

    Attributes:
        proxies: The proxies to track until the next reset, by registered name (a behaviour reads one: the others
            cost a frame's work for nobody); empty: the tracker's configured ones.
    """

    schema_name = "pushlab.perception.TrackerResetRequest"

    proxies: list[str] = []


class TrackerResetReply(Message, kw_only=True):
    """The proxies the tracker now tracks, reset."""

    schema_name = "pushlab.perception.TrackerResetReply"

    proxies: list[str] = []

__all__ = ["Cluster", "Clusters", "Footprint", "ObjectState", "Point2", "Rectangle2", "TableModel", "TrackedObject",
           "TrackerResetReply", "TrackerResetRequest"]
