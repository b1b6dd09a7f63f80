"""The segmenter worker: segments every camera frame and publishes the table and the clusters.

Subscribes: ``sensors/camera/depth``, ``sensors/camera/info``, ``sensors/camera/self_mask`` and ``sim/tf`` (the
camera's pose in the robot frame). The parts of one frame share a header stamp; a frame is segmented once its
depth, calibration and camera pose have arrived (the self-mask too, unless ``use_self_mask`` is off). Parts of
older frames still incomplete are dropped (counted in ``frames_incomplete``).

Publishes per frame: ``perception/table``, ``perception/clusters`` (both stamped with the frame's time) and, for
Foxglove, ``perception/cluster_points`` (every cluster's points, coloured by cluster). A frame that cannot be
segmented (no valid depth, no table, NaN everywhere, a malformed image) still gets a `Clusters` message with the
status and the reason, and the worker goes on.
"""

from __future__ import annotations

import logging
import threading

import msgspec
import numpy as np

from bus.base import Bus
from schemas.base import Header
from schemas.perception import Clusters
from schemas.sensors import PointCloud
from schemas.topics import (CAMERA_DEPTH, CAMERA_INFO, CAMERA_SELF_MASK, PERCEPTION_CLUSTER_POINTS,
                            PERCEPTION_CLUSTERS, PERCEPTION_TABLE, TF)
from workers.geometry import pose_matrix
from workers.segmenter.cloud import Intrinsics
from workers.segmenter.messages import cluster_message, table_message
from workers.segmenter.segmentation import SegmenterConfig, segment
from workers.segmenter.table import TableConfig, TableMemory

log = logging.getLogger("pushlab.segmenter")

ROBOT_FRAME = "base_footprint"
_PALETTE = np.array([[230, 25, 75], [60, 180, 75], [255, 225, 25], [0, 130, 200], [245, 130, 48], [145, 30, 180],
                     [70, 240, 240], [240, 50, 230]], dtype=np.uint8)


class SegmenterWorkerConfig(msgspec.Struct, kw_only=True):
    """The segmenter worker (the pipeline's parameters: `workers.segmenter.segmentation`).

    Attributes:
        camera_frame: The optical frame whose pose ``sim/tf`` gives.
        use_self_mask: Wait for and apply the robot self-mask.
        stride: Pixel stride of the back-projection.
        voxel_m: Voxel size.
        cluster_tolerance_m: Euclidean clustering distance.
        min_cluster_points: Smallest cluster kept, voxels.
        min_occluded_cluster_points: Smallest cluster kept next to the robot (an object the arm covers), voxels.
        max_cluster_points: Largest cluster kept, voxels.
        table_distance_m: Table RANSAC inlier distance.
        table_max_tilt_deg: Largest table tilt.
        mask_dilation_px: Growth of the self-mask.
        robot_ring_px: Width of the ring around the self-mask in which a cluster counts as an arm remnant.
        seed: RANSAC seed.
        max_pending_frames: Incomplete frames kept while their parts arrive.
        table_kept_frames: Frames after one whose table was searched for that keep that table while it still holds
            (`workers.segmenter.table.find_table`); then it is searched for again. 0: searched in every frame.
    """

    camera_frame: str = "head_mount_kinect_rgb_optical_frame"
    use_self_mask: bool = True
    stride: int = 2
    voxel_m: float = 0.005
    cluster_tolerance_m: float = 0.02
    min_cluster_points: int = 30
    min_occluded_cluster_points: int = 10
    max_cluster_points: int = 25000
    table_distance_m: float = 0.015
    table_max_tilt_deg: float = 5.0
    mask_dilation_px: int = 3
    robot_ring_px: int = 6
    seed: int = 0
    max_pending_frames: int = 4
    table_kept_frames: int = 30

    def pipeline(self) -> SegmenterConfig:
        """The pure pipeline's config."""
        return SegmenterConfig(stride=self.stride, voxel_m=self.voxel_m, cluster_tolerance_m=self.cluster_tolerance_m,
                               min_cluster_points=self.min_cluster_points,
                               min_occluded_cluster_points=self.min_occluded_cluster_points,
                               max_cluster_points=self.max_cluster_points,
                               mask_dilation_px=self.mask_dilation_px, robot_ring_px=self.robot_ring_px,
                               seed=self.seed,
                               table=TableConfig(distance_m=self.table_distance_m,
                                                 max_tilt_deg=self.table_max_tilt_deg))


class Segmenter:
    """The segmenter worker (see the module docstring)."""

    name = "segmenter"

    def __init__(self, config: SegmenterWorkerConfig | None = None) -> None:
        self.config = config or SegmenterWorkerConfig()
        self._pipeline = self.config.pipeline()
        self._pending: dict[int, dict] = {}
        self._intrinsics: Intrinsics | None = None
        self._bus: Bus | None = None
        self.done = threading.Event()  # never set: the worker serves until stopped
        self.exit_code = 0
        self.frames_segmented = 0
        self.frames_incomplete = 0
        self.frames_failed = 0
        self._tables = TableMemory(self.config.table_kept_frames)

    def attach(self, bus: Bus) -> None:
        """Subscribes to the camera topics and the frame tree."""
        self._bus = bus
        bus.subscribe(CAMERA_DEPTH, lambda m: self._part(m.header.stamp_ns, "depth", m))
        bus.subscribe(CAMERA_INFO, self._on_info)
        if self.config.use_self_mask:
            bus.subscribe(CAMERA_SELF_MASK, lambda m: self._part(m.header.stamp_ns, "mask", m))
        bus.subscribe(TF, self._on_tf)

    def _on_info(self, info) -> None:
        if len(info.K) == 9 and info.K[0] > 0 and info.K[4] > 0:
            self._intrinsics = Intrinsics(info.K[0], info.K[4], info.K[2], info.K[5])
            self._part(info.header.stamp_ns, "info", info)
        else:
            log.warning("segmenter: ignoring a calibration without focal lengths: K=%s", info.K)

    def _on_tf(self, transforms) -> None:
        for transform in transforms.transforms:
            if transform.child_frame_id == self.config.camera_frame and transform.parent_frame_id == ROBOT_FRAME:
                self._part(transforms.header.stamp_ns, "pose", transform)

    def _part(self, stamp_ns: int, kind: str, message) -> None:
        parts = self._pending.setdefault(stamp_ns, {})
        parts[kind] = message
        needed = {"depth", "pose"} | ({"mask"} if self.config.use_self_mask else set())
        if needed <= set(parts) and self._intrinsics is not None:
            del self._pending[stamp_ns]
            for older in [s for s in self._pending if s < stamp_ns]:
                del self._pending[older]
                self.frames_incomplete += 1
            self._segment(stamp_ns, parts)
        while len(self._pending) > self.config.max_pending_frames:
            del self._pending[min(self._pending)]
            self.frames_incomplete += 1

    def _segment(self, stamp_ns: int, parts: dict) -> None:
        header = lambda: Header(stamp_ns=stamp_ns, frame_id=ROBOT_FRAME)  # noqa: E731
        try:
            depth = parts["depth"].metres()
            mask = parts["mask"].to_array() > 0 if "mask" in parts else None
            if mask is not None and mask.shape != depth.shape:
                raise ValueError(f"the self-mask is {mask.shape}, the depth {depth.shape}")
            t = parts["pose"]
            pose = pose_matrix((t.translation.x, t.translation.y, t.translation.z),
                               (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))
            result = segment(depth, self._intrinsics, pose, mask, self._pipeline, self._tables.known(stamp_ns))
        except ValueError as error:
            self.frames_failed += 1
            log.warning("segmenter: frame at %d ns not segmented: %s", stamp_ns, error)
            self._bus.publish(PERCEPTION_CLUSTERS, Clusters(header=header(), status="bad_input", reason=str(error)))
            return
        self.frames_segmented += 1
        self._tables.remember(result.table)
        table = table_message(result.table, header=header())
        self._bus.publish(PERCEPTION_TABLE, table)
        clusters = [cluster_message(i, c) for i, c in enumerate(result.clusters)]
        self._bus.publish(PERCEPTION_CLUSTERS, Clusters(
            header=header(), status=result.status, reason=result.reason, table=table, clusters=clusters,
            robot_clusters_dropped=result.robot_clusters_dropped, image_width=depth.shape[1],
            image_height=depth.shape[0]))
        if result.clusters:
            points = np.concatenate([c.points for c in result.clusters])
            colours = np.concatenate([np.repeat(_PALETTE[i % len(_PALETTE)][None], len(c.points), axis=0)
                                      for i, c in enumerate(result.clusters)])
            self._bus.publish(PERCEPTION_CLUSTER_POINTS, PointCloud.from_arrays(
                x=points[:, 0].copy(), y=points[:, 1].copy(), z=points[:, 2].copy(), red=colours[:, 0].copy(),
                green=colours[:, 1].copy(), blue=colours[:, 2].copy(), header=header()))

    def close(self) -> None:
        """Nothing to release: the bus owns the subscriptions."""
