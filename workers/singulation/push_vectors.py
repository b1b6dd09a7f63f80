"""Abstract push vectors for a boundary hypothesis, and their ranking (ch. 2.2.2).

A boundary splits its cluster into hypothesised objects A and B. For each, the line through its centroid parallel to
the splitting plane gives two pushes (one each way along it): four per boundary. A push starts where that line
enters the hypothesised object's outline (its convex hull on the table) from behind, and runs ``length`` =
the hypothesised object's extent along the push plus ``inflation_m``, clamped to [``min_push_m``, ``max_push_m``]
(the original's 0.02, 0.07 and 0.30 m). The original measured the boundary's own length; an edge is often seen
along part of its boundary only, and a push shorter than the object leaves it touching its neighbour, while the
whole cluster's extent (our first choice) sent the objects of a five-object cluster 27-29 cm.

The ranking is the original's, lexicographic: first the pushes that do not end off the table, then those whose path
does not come within ``path_clearance_m`` of another cluster (0.03 m), whose start is not within
``start_clearance_m`` of one (0.05 m), that stay inside the robot's workspace (the hand's end, and the pushed
object's centre carried the push's length: an object pushed out of reach cannot be pushed again), that start
inside it; among equals the
most even split (R_AB = min(|A|, |B|) / max(|A|, |B|), higher first), then the start nearer the robot (smaller x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from workers.singulation.hypotheses import Boundary


@dataclass(frozen=True)
class PushParams:
    """See the module docstring."""

    inflation_m: float = 0.02
    min_push_m: float = 0.07
    max_push_m: float = 0.30
    path_clearance_m: float = 0.03
    start_clearance_m: float = 0.05


@dataclass(frozen=True)
class Region:
    """An axis-aligned region of the table plane (the table top, the robot's workspace)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def contains(self, xy: np.ndarray) -> bool:
        return bool(self.x_min <= xy[0] <= self.x_max and self.y_min <= xy[1] <= self.y_max)


@dataclass(frozen=True)
class PushVector:
    """One abstract push.

    Attributes:
        cluster: The pushed cluster (its index, or its track id in the planner).
        boundary: The boundary it tests (index among the cluster's; -1: a push through the centroid).
        side: ``A`` or ``B``: the hypothesised object pushed (empty: the whole cluster).
        start_xy: (2,) where the push starts.
        heading_rad: Its direction.
        length_m: How far.
        ratio: The boundary's R_AB.
        width_m: How wide the pushed part (the hypothesised object, or the cluster) is across the push.
        off_table, collides, starts_in_collision, leaves_workspace, starts_outside: What the ranking avoids.
    """

    cluster: int
    boundary: int
    side: str
    start_xy: np.ndarray
    heading_rad: float
    length_m: float
    ratio: float
    width_m: float = 0.0
    off_table: bool = False
    collides: bool = False
    starts_in_collision: bool = False
    leaves_workspace: bool = False
    starts_outside: bool = False

    @property
    def end_xy(self) -> np.ndarray:
        return self.start_xy + self.length_m * np.array([math.cos(self.heading_rad), math.sin(self.heading_rad)])

    def rank_key(self) -> tuple:
        """Sorts best first (see the module docstring)."""
        return (self.off_table, self.collides, self.starts_in_collision, self.leaves_workspace, self.starts_outside,
                -self.ratio, float(self.start_xy[0]))


def _entry_point(hull_xy: np.ndarray, through: np.ndarray, direction: np.ndarray) -> np.ndarray | None:
    """Where the line through ``through`` along ``direction`` enters the convex polygon ``hull_xy`` from behind (the
    hull's farthest point behind ``through`` along the line), None when the line misses it."""
    lateral = np.array([-direction[1], direction[0]])
    behind = None
    for a, b in zip(hull_xy, np.roll(hull_xy, -1, axis=0)):
        s_a, s_b = float((a - through) @ lateral), float((b - through) @ lateral)
        if s_a == s_b or s_a * s_b > 0:
            continue
        crossing = a + (b - a) * (s_a / (s_a - s_b))
        along = float((crossing - through) @ direction)
        if behind is None or along < behind:
            behind = along
    return None if behind is None else through + behind * direction


def _hull(points_xy: np.ndarray) -> np.ndarray | None:
    try:
        hull = ConvexHull(points_xy)
    except (QhullError, ValueError):
        return None
    return points_xy[hull.vertices]


def _near(points_xy: np.ndarray, start: np.ndarray, end: np.ndarray, distance_m: float) -> bool:
    """Whether any of ``points_xy`` lies within ``distance_m`` of the segment from ``start`` to ``end``."""
    if len(points_xy) == 0:
        return False
    segment = end - start
    length2 = float(segment @ segment)
    t = np.clip(((points_xy - start) @ segment) / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(points_xy))
    closest = start + t[:, None] * segment
    return bool(np.min(np.linalg.norm(points_xy - closest, axis=1)) < distance_m)


def push_vectors(cluster: int, points: np.ndarray, boundaries: list[Boundary], others_xy: np.ndarray,
                 table: Region, workspace: Region, params: PushParams = PushParams()) -> list[PushVector]:
    """The four pushes of each boundary of one cluster (see the module docstring), unranked.

    Args:
        cluster: The cluster's index.
        points: (n, 3) its points.
        boundaries: Its boundary hypotheses.
        others_xy: (m, 2) the other clusters' points on the table.
    """
    xy = np.asarray(points, dtype=float)[:, :2]
    pushes = []
    for index, boundary in enumerate(boundaries):
        for side, members in (("A", boundary.side_a), ("B", ~boundary.side_a)):
            hull = _hull(xy[members])
            if hull is None:
                continue
            along = xy[members] @ boundary.direction
            length = float(np.clip(float(along.max() - along.min()) + params.inflation_m, params.min_push_m,
                                   params.max_push_m))
            centre = xy[members].mean(axis=0)
            for sign in (1.0, -1.0):
                direction = sign * boundary.direction
                start = _entry_point(hull, centre, direction)
                if start is None:
                    continue
                heading = math.atan2(direction[1], direction[0])
                end = start + length * direction
                pushes.append(PushVector(
                    cluster, index, side, start, heading, length, boundary.ratio, _across(xy[members], direction),
                    off_table=not table.contains(end), collides=_near(others_xy, start, end, params.path_clearance_m),
                    starts_in_collision=_near(others_xy, start, start, params.start_clearance_m),
                    leaves_workspace=_leaves(workspace, end, centre + length * direction),
                    starts_outside=not workspace.contains(start)))
    return pushes


def centroid_push(cluster: int, points: np.ndarray, heading_rad: float, others_xy: np.ndarray, table: Region,
                  workspace: Region, params: PushParams = PushParams()) -> PushVector | None:
    """A push through the cluster's centroid toward ``heading_rad`` (the random baselines of ch. 2.3.2): it starts
    where that line enters the cluster's outline from behind and runs the cluster's extent along it plus
    ``inflation_m`` (clamped as a boundary's push); None for a degenerate outline."""
    xy = np.asarray(points, dtype=float)[:, :2]
    hull = _hull(xy)
    if hull is None:
        return None
    direction = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    start = _entry_point(hull, xy.mean(axis=0), direction)
    if start is None:
        return None
    along = xy @ direction
    length = float(np.clip(along.max() - along.min() + params.inflation_m, params.min_push_m, params.max_push_m))
    end = start + length * direction
    return PushVector(cluster, -1, "", start, float(heading_rad), length, 0.0, _across(xy, direction),
                      off_table=not table.contains(end), collides=_near(others_xy, start, end, params.path_clearance_m),
                      starts_in_collision=_near(others_xy, start, start, params.start_clearance_m),
                      leaves_workspace=_leaves(workspace, end, xy.mean(axis=0) + length * direction),
                      starts_outside=not workspace.contains(start))


def _across(xy: np.ndarray, direction: np.ndarray) -> float:
    """The extent of ``xy`` across the unit ``direction``."""
    lateral = xy @ np.array([-direction[1], direction[0]])
    return float(lateral.max() - lateral.min())


def _leaves(workspace: Region, hand_end: np.ndarray, object_end: np.ndarray) -> bool:
    return not (workspace.contains(hand_end) and workspace.contains(object_end))


def rank(pushes: list[PushVector]) -> list[PushVector]:
    """``pushes`` best first."""
    return sorted(pushes, key=PushVector.rank_key)


__all__ = ["PushParams", "PushVector", "Region", "centroid_push", "push_vectors", "rank"]
