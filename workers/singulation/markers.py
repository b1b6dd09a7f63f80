"""The singulation planner's state as Foxglove 3D markers (`schemas.visualization.SceneUpdate`): per cluster its
outline (green once the method believes it singulated, orange before), its boundary hypotheses as lines across it
(grey once their orientation bin has been pushed, red while untested), a label with its track id, push history and
boundary histogram; the chosen push as a blue arrow from its start, as long as the push."""

from __future__ import annotations

import math

from schemas.geometry import Pose, Quaternion, Vector3
from schemas.planning import SingulationState
from schemas.visualization import (ArrowPrimitive, Color, LinePrimitive, Point3, SceneEntity, SceneEntityDeletion,
                                   SceneEntityDeletionType, SceneUpdate, TextPrimitive)

SINGULATED, PENDING = Color(0.2, 0.8, 0.3, 1.0), Color(1.0, 0.55, 0.1, 1.0)
UNTESTED, TESTED, PUSH = Color(0.9, 0.1, 0.1, 1.0), Color(0.6, 0.6, 0.6, 1.0), Color(0.1, 0.4, 1.0, 1.0)
BOUNDARY_HALF_LENGTH_M = 0.06


def _yaw(yaw_rad: float) -> Quaternion:
    return Quaternion(0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2))


def singulation_markers(state: SingulationState, table_height_m: float) -> SceneUpdate:
    """The markers of ``state``, drawn ``table_height_m`` high (just above the table)."""
    z = table_height_m + 0.002
    entities = []
    for cluster in state.clusters:
        outline = [Point3(p.x, p.y, z) for p in cluster.footprint]
        lines = [LinePrimitive(points=outline + outline[:1], thickness=0.004,
                               color=SINGULATED if cluster.singulated else PENDING)] if outline else []
        for boundary in cluster.boundaries:
            dx = BOUNDARY_HALF_LENGTH_M * math.cos(boundary.direction_rad)
            dy = BOUNDARY_HALF_LENGTH_M * math.sin(boundary.direction_rad)
            lines.append(LinePrimitive(points=[Point3(boundary.point.x - dx, boundary.point.y - dy, z + 0.06),
                                               Point3(boundary.point.x + dx, boundary.point.y + dy, z + 0.06)],
                                       thickness=0.003, color=TESTED if boundary.pushed else UNTESTED))
        label = (f"#{cluster.track_id} pushed {cluster.push_history} boundaries {cluster.boundary_histogram}"
                 + ("" if cluster.reachable else " (out of reach)"))
        entities.append(SceneEntity(id=f"cluster/{cluster.track_id}", frame_id="base_footprint", lines=lines,
                                    texts=[TextPrimitive(pose=Pose(position=Vector3(cluster.centroid.x,
                                                                                    cluster.centroid.y, z + 0.12)),
                                                         text=label, font_size=0.015)]))
    if state.chosen is not None:
        push = state.chosen
        entities.append(SceneEntity(id="chosen_push", frame_id="base_footprint", arrows=[ArrowPrimitive(
            pose=Pose(position=Vector3(push.start.x, push.start.y, z + 0.03), orientation=_yaw(push.heading_rad)),
            shaft_length=max(push.length_m - 0.02, 0.01), head_length=0.02, color=PUSH)],
            texts=[TextPrimitive(pose=Pose(position=Vector3(push.start.x, push.start.y, z + 0.08)),
                                 text=f"{push.behaviour} ({push.arm})", font_size=0.015)]))
    # the last step's markers go first: clusters that split or merged are not left behind
    update = SceneUpdate(header=state.header, entities=entities,
                         deletions=[SceneEntityDeletion(type=SceneEntityDeletionType.ALL)])
    return update.stamp_entities()


__all__ = ["singulation_markers"]
