"""Scene markers for Foxglove's 3D panel (Foxglove ``SceneUpdate`` and its primitives).

Used for what has no sensor form: cluster footprints, push vectors, goals, predicted trajectories. Units: metres,
colours as RGBA in [0, 1].
"""

from __future__ import annotations

import enum

import msgspec

from schemas.base import Message, Time
from schemas.geometry import Pose, Vector3


class Color(msgspec.Struct):
    """RGBA colour, each channel in [0, 1]."""

    r: float = 1.0
    g: float = 1.0
    b: float = 1.0
    a: float = 1.0


class Point3(msgspec.Struct):
    """A point, metres (Foxglove ``Point3``)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


class KeyValuePair(msgspec.Struct):
    """Free-form metadata attached to an entity."""

    key: str = ""
    value: str = ""


class ArrowPrimitive(msgspec.Struct, kw_only=True):
    """An arrow along the pose's +x axis; lengths and diameters in metres."""

    pose: Pose = msgspec.field(default_factory=Pose)
    shaft_length: float = 0.1
    shaft_diameter: float = 0.01
    head_length: float = 0.03
    head_diameter: float = 0.02
    color: Color = msgspec.field(default_factory=Color)


class CubePrimitive(msgspec.Struct, kw_only=True):
    """A box centred on ``pose`` with edge lengths ``size`` (m)."""

    pose: Pose = msgspec.field(default_factory=Pose)
    size: Vector3 = msgspec.field(default_factory=lambda: Vector3(0.1, 0.1, 0.1))
    color: Color = msgspec.field(default_factory=Color)


class SpherePrimitive(msgspec.Struct, kw_only=True):
    """An ellipsoid centred on ``pose`` with diameters ``size`` (m)."""

    pose: Pose = msgspec.field(default_factory=Pose)
    size: Vector3 = msgspec.field(default_factory=lambda: Vector3(0.1, 0.1, 0.1))
    color: Color = msgspec.field(default_factory=Color)


class CylinderPrimitive(msgspec.Struct, kw_only=True):
    """A cylinder or cone along the pose's z axis; ``size`` is the bounding box (m)."""

    pose: Pose = msgspec.field(default_factory=Pose)
    size: Vector3 = msgspec.field(default_factory=lambda: Vector3(0.1, 0.1, 0.1))
    bottom_scale: float = 1.0
    top_scale: float = 1.0
    color: Color = msgspec.field(default_factory=Color)


class LineType(enum.IntEnum):
    """How a line primitive joins its points."""

    LINE_STRIP = 0
    LINE_LOOP = 1
    LINE_LIST = 2


class LinePrimitive(msgspec.Struct, kw_only=True):
    """A polyline; ``thickness`` in metres unless ``scale_invariant`` (then pixels)."""

    type: LineType = LineType.LINE_STRIP
    pose: Pose = msgspec.field(default_factory=Pose)
    thickness: float = 0.005
    scale_invariant: bool = False
    points: list[Point3] = []
    color: Color = msgspec.field(default_factory=Color)
    colors: list[Color] = []
    indices: list[int] = []


class TriangleListPrimitive(msgspec.Struct, kw_only=True):
    """Triangles, three points each."""

    pose: Pose = msgspec.field(default_factory=Pose)
    points: list[Point3] = []
    color: Color = msgspec.field(default_factory=Color)
    colors: list[Color] = []
    indices: list[int] = []


class TextPrimitive(msgspec.Struct, kw_only=True):
    """A text label at ``pose``; ``font_size`` in metres unless ``scale_invariant`` (then pixels)."""

    pose: Pose = msgspec.field(default_factory=Pose)
    billboard: bool = True
    font_size: float = 0.02
    scale_invariant: bool = False
    color: Color = msgspec.field(default_factory=Color)
    text: str = ""


class ModelPrimitive(msgspec.Struct, kw_only=True):
    """A mesh by URL or embedded data (glTF binary, STL, ...)."""

    pose: Pose = msgspec.field(default_factory=Pose)
    scale: Vector3 = msgspec.field(default_factory=lambda: Vector3(1.0, 1.0, 1.0))
    color: Color = msgspec.field(default_factory=Color)
    override_color: bool = False
    url: str = ""
    media_type: str = ""
    data: bytes = b""


class SceneEntity(msgspec.Struct, kw_only=True):
    """A named group of primitives in one frame; ``lifetime`` zero means it lives until replaced or deleted."""

    timestamp: Time = msgspec.field(default_factory=Time)
    frame_id: str = ""
    id: str = ""
    lifetime: Time = msgspec.field(default_factory=Time)
    frame_locked: bool = False
    metadata: list[KeyValuePair] = []
    arrows: list[ArrowPrimitive] = []
    cubes: list[CubePrimitive] = []
    spheres: list[SpherePrimitive] = []
    cylinders: list[CylinderPrimitive] = []
    lines: list[LinePrimitive] = []
    triangles: list[TriangleListPrimitive] = []
    texts: list[TextPrimitive] = []
    models: list[ModelPrimitive] = []


class SceneEntityDeletionType(enum.IntEnum):
    """Delete one entity by id, or all of them."""

    MATCHING_ID = 0
    ALL = 1


class SceneEntityDeletion(msgspec.Struct, kw_only=True):
    """Removes entities published earlier."""

    timestamp: Time = msgspec.field(default_factory=Time)
    type: SceneEntityDeletionType = SceneEntityDeletionType.MATCHING_ID
    id: str = ""


class SceneUpdate(Message, kw_only=True):
    """Adds, replaces or deletes scene entities (Foxglove ``SceneUpdate``).

    Entities have their own ``timestamp`` and ``frame_id``; the bus does not touch them, so set them from the
    header when building the update (`stamp_entities` does that).
    """

    schema_name = "pushlab.visualization.SceneUpdate"
    foxglove_name = "foxglove.SceneUpdate"

    deletions: list[SceneEntityDeletion] = []
    entities: list[SceneEntity] = []

    def stamp_entities(self) -> "SceneUpdate":
        """Gives every entity and deletion the header's stamp (and entities its frame when they have none)."""
        stamp = Time.from_ns(self.header.stamp_ns)
        for entity in self.entities:
            entity.timestamp = stamp
            entity.frame_id = entity.frame_id or self.header.frame_id
        for deletion in self.deletions:
            deletion.timestamp = stamp
        return self
