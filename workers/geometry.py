"""Rotations and poses, the one place every worker turns angles into quaternions and back (scipy's `Rotation`).

Conventions, everywhere in pushlab:

* quaternions are **(x, y, z, w)**: scipy's order and that of the messages (`schemas.geometry.Quaternion`);
  SAPIEN's (w, x, y, z) appears only at the simulator's boundary, through `to_wxyz` and `from_wxyz`;
* roll, pitch, yaw are **fixed-axis** (extrinsic x, then y, then z: ``Rotation.from_euler("xyz", rpy)``), as in
  URDF; the yaw of a pose is its heading about the vertical z axis of the robot frame ``base_footprint``;
* angles are radians, positions metres.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from schemas.geometry import Pose, Quaternion, Vector3


def quaternion_from_rpy(rpy) -> np.ndarray:
    """The (x, y, z, w) unit quaternion of fixed-axis roll, pitch, yaw."""
    return Rotation.from_euler("xyz", [float(v) for v in rpy]).as_quat()


def matrix_from_rpy(rpy) -> np.ndarray:
    """The 3 x 3 rotation matrix of fixed-axis roll, pitch, yaw."""
    return Rotation.from_euler("xyz", [float(v) for v in rpy]).as_matrix()


def to_wxyz(quaternion_xyzw) -> np.ndarray:
    """(w, x, y, z) of an (x, y, z, w) quaternion: what SAPIEN's ``Pose(q=...)`` takes."""
    x, y, z, w = quaternion_xyzw
    return np.array([w, x, y, z], dtype=float)


def wxyz_from_rpy(rpy) -> np.ndarray:
    """SAPIEN's (w, x, y, z) quaternion of fixed-axis roll, pitch, yaw."""
    return to_wxyz(quaternion_from_rpy(rpy))


def from_wxyz(quaternion_wxyz) -> np.ndarray:
    """(x, y, z, w) of a (w, x, y, z) quaternion: what SAPIEN's ``Pose.q`` holds."""
    w, x, y, z = quaternion_wxyz
    return np.array([x, y, z, w], dtype=float)


def rotation_of(quaternion: Quaternion) -> Rotation:
    """The rotation of a `Quaternion` message.

    Raises:
        ValueError: the quaternion is not finite or is zero.
    """
    return _rotation([quaternion.x, quaternion.y, quaternion.z, quaternion.w])


def _rotation(quaternion_xyzw) -> Rotation:
    values = np.asarray(quaternion_xyzw, dtype=float)
    if not np.all(np.isfinite(values)) or np.linalg.norm(values) < 1e-9:
        raise ValueError("a quaternion must be finite and non-zero")
    return Rotation.from_quat(values)


def quaternion_message(quaternion_xyzw) -> Quaternion:
    """The `Quaternion` message of an (x, y, z, w) array."""
    x, y, z, w = (float(v) for v in quaternion_xyzw)
    return Quaternion(x, y, z, w)


def pose_message(position, quaternion_xyzw) -> Pose:
    """The `Pose` message of a position (m) and an (x, y, z, w) quaternion."""
    return Pose(position=Vector3(*(float(v) for v in position)), orientation=quaternion_message(quaternion_xyzw))


def pose_from_rpy(position, rpy) -> Pose:
    """The `Pose` message of a position (m) and fixed-axis roll, pitch, yaw (rad)."""
    return pose_message(position, quaternion_from_rpy(rpy))


def pose_matrix(position, quaternion_xyzw) -> np.ndarray:
    """The 4 x 4 rigid transform of a position and an (x, y, z, w) quaternion.

    Raises:
        ValueError: the quaternion is not finite or is zero.
    """
    matrix = np.eye(4)
    matrix[:3, :3] = _rotation(quaternion_xyzw).as_matrix()
    matrix[:3, 3] = [float(v) for v in position]
    return matrix


def yaw_of(quaternion: Quaternion) -> float:
    """The heading (rad, about z) of a `Quaternion` message: the yaw of its z-y-x Euler angles, in (-pi, pi]."""
    x, y, z, w = quaternion.x, quaternion.y, quaternion.z, quaternion.w
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def tilt_of(quaternion: Quaternion) -> float:
    """The angle (rad) between the rotated z axis and the vertical: 0 for a frame standing upright."""
    x, y = quaternion.x, quaternion.y
    return math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y))))


def heading_of_axis(quaternion: Quaternion, axis) -> float:
    """The heading (rad, about the vertical) of the frame-fixed ``axis`` (3-vector) rotated by ``quaternion``."""
    direction = rotation_of(quaternion).apply(axis)
    return math.atan2(direction[1], direction[0])


def wrap_angle(angle_rad: float) -> float:
    """``angle_rad`` wrapped into [-pi, pi)."""
    return (angle_rad + math.pi) % (2 * math.pi) - math.pi


def rigid_2d(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares rotation (2 x 2) and translation mapping ``source`` (n, 2) onto ``target`` (Kabsch)."""
    source_centre, target_centre = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - source_centre).T @ (target - target_centre))
    rotation = (u @ vt).T
    if np.linalg.det(rotation) < 0:
        vt[-1] *= -1
        rotation = (u @ vt).T
    return rotation, target_centre - rotation @ source_centre


__all__ = ["from_wxyz", "heading_of_axis", "matrix_from_rpy", "pose_from_rpy", "pose_matrix", "pose_message",
           "quaternion_from_rpy", "quaternion_message", "rigid_2d", "rotation_of", "tilt_of", "to_wxyz", "wrap_angle",
           "wxyz_from_rpy", "yaw_of"]



def resample_closed_polyline(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points every ``spacing_m`` (at most; the closed outline's length split evenly) along the closed polygon
    ``points`` ((n, 2), in order), starting at its first vertex: (m, 2). A concave hull's vertices lie unevenly;
    these sample the outline by length, so a draw among them is uniform along it.

    Raises:
        ValueError: fewer than 3 points, a non-positive spacing, or an outline of no length.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) < 3 or not spacing_m > 0:
        raise ValueError("an outline needs at least 3 points and a positive spacing")
    edges = np.roll(points, -1, axis=0) - points
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    total = float(lengths.sum())
    if not total > 0:
        raise ValueError("the outline has no length")
    count = max(3, int(np.ceil(total / spacing_m)))
    along = np.arange(count) * (total / count)
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    edge = np.clip(np.searchsorted(cumulative, along, side="right") - 1, 0, len(points) - 1)
    fraction = (along - cumulative[edge]) / np.where(lengths[edge] > 0, lengths[edge], 1.0)
    return points[edge] + fraction[:, None] * edges[edge]
