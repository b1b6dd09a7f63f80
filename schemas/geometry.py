"""Geometry messages: vectors, quaternions, poses and coordinate-frame transforms (Foxglove shapes).

Units: metres for positions and translations; quaternions are unit, (x, y, z, w) order.
"""

from __future__ import annotations

import msgspec

from schemas.base import FoxgloveStamped, Message, Time


class Vector3(msgspec.Struct):
    """A 3-vector; metres unless the containing field says otherwise."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


class Quaternion(msgspec.Struct):
    """A unit quaternion in (x, y, z, w) order; the default is the identity rotation."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


class Pose(msgspec.Struct):
    """A position (m) and orientation, as Foxglove's ``Pose``."""

    position: Vector3 = msgspec.field(default_factory=Vector3)
    orientation: Quaternion = msgspec.field(default_factory=Quaternion)


class FrameTransform(Message, kw_only=True):
    """The pose of ``child_frame_id`` in ``parent_frame_id`` (Foxglove ``FrameTransform``).

    Attributes:
        timestamp: Foxglove's stamp; the bus sets it from ``header.stamp_ns`` on publish.
        parent_frame_id: The frame the translation and rotation are expressed in.
        child_frame_id: The frame being placed.
        translation: Origin of the child frame in the parent frame, metres.
        rotation: Orientation of the child frame in the parent frame.
    """

    schema_name = "pushlab.geometry.FrameTransform"
    foxglove_name = "foxglove.FrameTransform"

    timestamp: Time = msgspec.field(default_factory=Time)
    parent_frame_id: str = ""
    child_frame_id: str = ""
    translation: Vector3 = msgspec.field(default_factory=Vector3)
    rotation: Quaternion = msgspec.field(default_factory=Quaternion)


class FrameTransforms(Message, kw_only=True):
    """Several transforms stamped together (Foxglove ``FrameTransforms``): one message per tick for a whole tree."""

    schema_name = "pushlab.geometry.FrameTransforms"
    foxglove_name = "foxglove.FrameTransforms"

    transforms: list[FrameTransform] = []


class PoseInFrame(FoxgloveStamped, kw_only=True):
    """A single pose in ``frame_id`` (Foxglove ``PoseInFrame``)."""

    schema_name = "pushlab.geometry.PoseInFrame"
    foxglove_name = "foxglove.PoseInFrame"

    pose: Pose = msgspec.field(default_factory=Pose)
