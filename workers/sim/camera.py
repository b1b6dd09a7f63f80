"""The head-mounted Kinect: registered colour and depth, the camera pose, and the robot self-mask.

The camera rides on ``head_mount_kinect_rgb_link`` (x forward, as SAPIEN cameras expect; the optical frame is z
forward). Intrinsics are the Kinect's ROS defaults (fx = fy = 525, cx = 319.5, cy = 239.5 at 640 x 480), scaled
for other resolutions. Depth is registered to colour (one camera renders both), in metres along the optical axis;
pixels without a return (background, nearer than ``min_range_m``, farther than ``max_range_m``) are NaN.

Optional axial noise follows Nguyen, Izadi and Lovell (2012): sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 m, drawn from
the camera's own seeded generator, so the same seed gives the same noise.

The self-mask marks the pixels that show a robot link, from the renderer's per-entity segmentation: the thesis
removed arm points by projecting the robot model; rendering the model gives that projection exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sapien

from workers.sim.kinect import kinect_intrinsics
from workers.sim.scene import SimScene

MOUNT_LINK = "head_mount_kinect_rgb_link"
OPTICAL_FRAME = "head_mount_kinect_rgb_optical_frame"


@dataclass(frozen=True)
class CameraConfig:
    """The Kinect model.

    Attributes:
        width: Columns, pixels.
        height: Rows, pixels.
        rate_hz: Frames per second of sim time.
        min_range_m: Nearest valid depth.
        max_range_m: Farthest valid depth.
        depth_noise: Add the Kinect's axial noise.
        seed: Seed of the noise.
    """

    width: int = 640
    height: int = 480
    rate_hz: float = 30.0
    min_range_m: float = 0.4
    max_range_m: float = 4.0
    depth_noise: bool = False
    seed: int = 0

    @property
    def fx(self) -> float:
        """Focal length, pixels (525 at 640 wide)."""
        return kinect_intrinsics(self.width, self.height)[0]

    @property
    def fy(self) -> float:
        return kinect_intrinsics(self.width, self.height)[1]

    @property
    def cx(self) -> float:
        return kinect_intrinsics(self.width, self.height)[2]

    @property
    def cy(self) -> float:
        return kinect_intrinsics(self.width, self.height)[3]


@dataclass
class Frame:
    """One capture.

    Attributes:
        rgb: (H, W, 3) uint8 colour.
        depth_m: (H, W) float32 depth along the optical axis, NaN without a return.
        self_mask: (H, W) bool, True where a robot link is seen.
        segmentation: (H, W) int32 per-entity ids (SAPIEN's ``per_scene_id``; 0 is background).
        optical_pose: 4 x 4 pose of the optical frame (z forward, x right, y down) in the world.
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    self_mask: np.ndarray
    segmentation: np.ndarray
    optical_pose: np.ndarray

    def points_world(self, rows: np.ndarray, cols: np.ndarray, config: CameraConfig) -> np.ndarray:
        """The world points (N x 3) of pixels (rows, cols), back-projected with the intrinsics and the pose."""
        z = self.depth_m[rows, cols].astype(float)
        x = (cols - config.cx) / config.fx * z
        y = (rows - config.cy) / config.fy * z
        optical = np.stack([x, y, z, np.ones_like(z)], axis=1)
        return (optical @ self.optical_pose.T)[:, :3]


class KinectCamera:
    """The Kinect on the PR2's head in a rendering `SimScene`.

    Args:
        world: The scene (created with ``render=True``).
        config: Resolution, range, noise.
    """

    def __init__(self, world: SimScene, config: CameraConfig = CameraConfig()) -> None:
        if not world.config.render:
            raise ValueError("a camera needs a scene created with render=True")
        self.world, self.config = world, config
        mount = world.robot.links[MOUNT_LINK].entity
        fovy = 2.0 * np.arctan(config.height / 2.0 / config.fy)
        self.camera = world.scene.add_mounted_camera("kinect", mount, sapien.Pose(), config.width, config.height,
                                                     fovy, 0.05, config.max_range_m + 1.0)
        self.camera.set_perspective_parameters(0.05, config.max_range_m + 1.0, config.fx, config.fy, config.cx,
                                               config.cy, 0.0)
        self.robot_ids = np.array(sorted(link.entity.per_scene_id for link in world.robot.links.values()))
        self._rng = np.random.default_rng(config.seed)

    def capture(self) -> Frame:
        """Renders the scene as it is now."""
        self.world.scene.update_render()
        self.camera.take_picture()
        rgba = self.camera.get_picture("Color")
        position = self.camera.get_picture("Position")  # OpenGL camera frame: x right, y up, z backward
        segmentation = self.camera.get_picture("Segmentation")[..., 1].astype(np.int32)
        depth = (-position[..., 2]).astype(np.float32)
        valid = (position[..., 3] < 1.0) & (depth >= self.config.min_range_m) & (depth <= self.config.max_range_m)
        if self.config.depth_noise:
            sigma = 0.0012 + 0.0019 * (depth - 0.4) ** 2
            depth = depth + (self._rng.standard_normal(depth.shape) * sigma).astype(np.float32)
        depth[~valid] = np.nan
        rgb = np.clip(rgba[..., :3] * 255.0 + 0.5, 0, 255).astype(np.uint8)
        self_mask = np.isin(segmentation, self.robot_ids)
        optical = self.world.robot.link_pose(OPTICAL_FRAME).to_transformation_matrix()
        return Frame(rgb, depth, self_mask, segmentation, optical)
