"""Abstract push vectors for a boundary hypothesis, and their ranking (ch. 2.2.2).

A boundary splits its cluster into hypothesised objects A and B. For each, the line through its centroid parallel to
the splitting plane gives two pushes (one each way along it): four per boundary. A push starts on that line, level
with the hypothesised object's rearmost point along it (so the hand, as wide as the object, comes down behind all of
it: the point where the line enters its outline lies inside the object's extent whenever the object is turned to the
push, and the hand then came down on its corner and was blocked), and runs ``length`` = the hypothesised object's
extent along the push plus ``inflation_m``, clamped to [``min_push_m``, ``max_push_m``] (the original's 0.02, 0.07
and 0.30 m), and cut short where the hand's end or anything the push carries would leave the robot's reach (or, out
of it already, go further out), while at least ``min_push_m`` remains. What a push carries is the hypothesised
object and whatever lies before it in its lane (between its sides, ahead of its front by at most the push's length:
the rest of its cluster, where the hypothesis is wrong, its points in the lane standing for it; and, whole, every
other cluster with a point in the lane, where the push collides: a pulled salt shaker that brushed a bowl's rim, 7
mm of it in the lane, pushed the whole bowl 5 cm over the table's near edge on 6-mixed); all of it must end inside
the workspace with its far side ``pull_margin_m`` (0.05 m) short of the workspace's far edge, so that a pull can
bring it back (``reach_slack_m`` = 1 cm further out is let pass: a boundary's direction, fitted anew every frame,
turns a push along the table's width by a few degrees), as the pull's hand comes down 3 cm beyond the far side, and
the overhead hand facing away reaches x = 0.73-0.74 m at y = 0 and 0.75-0.77 m at |y| = 0.15-0.30 m (the arms' IK, 5
to 22.5 cm above the table). With the pushed object's centre as the only test, 4 of 15 Guided(4) trials on the 2-
and 3-object sets ended out of reach: a part pushed into the rest of its cluster carried that rest 7-10 cm deeper
(2-low-texture/1, 2-high-texture/1), and objects whose centres ended at 0.73-0.76 m had their far sides where the
pull's hand (0.77-0.84 m) could not reach; with other clusters not counted, a pull of a 5-object set's part dragged
the block before it over the table's near edge (a colliding push, chosen as every other left the workspace). The
original measured the boundary's own length; an edge is often seen along part of its boundary only, and a push
shorter than the object leaves it touching its neighbour, while the whole cluster's extent (our first choice) sent
the objects of a five-object cluster 27-29 cm.

The ranking is lexicographic, the original's keys with reachability first (as ch. 2.2.2 lists them): first the
pushes that do not end off the table (the hand's end, or anything the push carries ending off the table top or
further off it: Guided never makes those, `workers.singulation.methods.feasible` keeps none for the baselines), then
those that stay inside the robot's workspace (the hand's end, and all the push carries, carried the push's length:
an object pushed out of reach cannot be pushed again) and start inside it, then those whose path does not come
within ``path_clearance_m`` of another cluster (0.03 m), nor has one ahead of the pushed object in the area it
sweeps (it runs ahead of the hand: a push of a block toward a neighbour 4 cm before it passed the hand's path test
and merged the two again), whose start is not within ``start_clearance_m`` of one (0.05 m) nor has the other
hypothesised object under the hand's way down (within ``approach_m`` behind the start and the pushed object's half
width beside it: the hand would land on it); among equals the most even split (R_AB = min(|A|, |B|) / max(|A|, |B|),
higher first), then the start nearer the robot (smaller x). The original ranked the workspace after collisions; its
PR2 could still carry out a push that left its workspace, ours cannot (the overhead hand reaches x = 0.77 m at
most): a push into a neighbour can still be made and tested, one out of reach only fails (on 2-high-texture, trials
ended with 16 candidates out of reach while the pull the other way ran into the neighbour).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from workers.singulation.hypotheses import Boundary


@dataclass(frozen=True)
class PushParams:
    """See the module docstring."""

    inflation_m: float = 0.02
    min_push_m: float = 0.07
    max_push_m: float = 0.30
    path_clearance_m: float = 0.03
    start_clearance_m: float = 0.05
    approach_m: float = 0.05
    pull_margin_m: float = 0.05
    reach_slack_m: float = 0.01


@dataclass(frozen=True)
class Region:
    """An axis-aligned region of the table plane (the table top, the robot's workspace)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def contains(self, xy: np.ndarray) -> bool:
        return bool(self.x_min <= xy[0] <= self.x_max and self.y_min <= xy[1] <= self.y_max)


# The flags the ranking avoids, first the most avoided (see the module docstring).
RANKED_FLAGS = ("off_table", "leaves_workspace", "starts_outside", "collides", "starts_in_collision")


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

    def avoided(self) -> list[str]:
        """The names of the flags the ranking avoids that this push carries, in ranking order."""
        return [name for name in RANKED_FLAGS if getattr(self, name)]

    def rank_key(self) -> tuple:
        """Sorts best first (see the module docstring)."""
        return (*(getattr(self, name) for name in RANKED_FLAGS), -self.ratio, float(self.start_xy[0]))


def _room_along(region: Region, points: np.ndarray, direction: np.ndarray) -> float:
    """How far ``points`` ((2,) or (n, 2)) can move along the unit ``direction`` before one of them leaves
    ``region``, or, for points outside it already, goes further out (0 when that is at once)."""
    points = np.atleast_2d(points)
    low, high = points.min(axis=0), points.max(axis=0)
    room = math.inf
    for axis, (region_low, region_high) in enumerate(((region.x_min, region.x_max), (region.y_min, region.y_max))):
        if direction[axis] > 1e-12:
            room = min(room, max(region_high - high[axis], 0.0) / direction[axis])
        elif direction[axis] < -1e-12:
            room = min(room, min(region_low - low[axis], 0.0) / direction[axis])
    return float(room)


def _goes_further_out(region: Region, points: np.ndarray, moved: np.ndarray, slack_m: float) -> bool:
    """Whether ``moved`` (``points`` after the push) lies more than ``slack_m`` further outside ``region`` than
    ``points`` did."""
    def excess(xy: np.ndarray) -> float:
        low, high = xy.min(axis=0), xy.max(axis=0)
        return max(region.x_min - low[0], high[0] - region.x_max, region.y_min - low[1], high[1] - region.y_max, 0.0)
    return excess(np.atleast_2d(moved)) > excess(np.atleast_2d(points)) + slack_m


def _start_behind(part_xy: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """On the line through the part's centroid along the unit ``direction``, level with its rearmost point."""
    centre = part_xy.mean(axis=0)
    return centre + float(np.min((part_xy - centre) @ direction)) * direction


def _under_the_way_down(points_xy: np.ndarray, start: np.ndarray, direction: np.ndarray, half_width_m: float,
                        approach_m: float) -> bool:
    """Whether any of ``points_xy`` lies where the hand comes down: up to ``approach_m`` behind ``start`` and within
    ``half_width_m`` of the push's line."""
    if len(points_xy) == 0:
        return False
    relative = points_xy - start
    along, lateral = relative @ direction, relative @ np.array([-direction[1], direction[0]])
    return bool(np.any((along < 0.0) & (along > -approach_m) & (np.abs(lateral) <= half_width_m)))


def _near(points_xy: np.ndarray, start: np.ndarray, end: np.ndarray, distance_m: float) -> bool:
    """Whether any of ``points_xy`` lies within ``distance_m`` of the segment from ``start`` to ``end``."""
    if len(points_xy) == 0:
        return False
    segment = end - start
    length2 = float(segment @ segment)
    t = np.clip(((points_xy - start) @ segment) / length2, 0.0, 1.0) if length2 > 0 else np.zeros(len(points_xy))
    closest = start + t[:, None] * segment
    return bool(np.min(np.linalg.norm(points_xy - closest, axis=1)) < distance_m)


def push_vectors(cluster: int, points: np.ndarray, boundaries: list[Boundary], others: Sequence[np.ndarray],
                 table: Region, workspace: Region, params: PushParams = PushParams()) -> list[PushVector]:
    """The four pushes of each boundary of one cluster (see the module docstring), unranked.

    Args:
        cluster: The cluster's index.
        points: (n, 3) its points.
        boundaries: Its boundary hypotheses.
        others: The other clusters' points on the table, (m_i, 2) each.
    """
    xy = np.asarray(points, dtype=float)[:, :2]
    pushes = []
    for index, boundary in enumerate(boundaries):
        for side, members in (("A", boundary.side_a), ("B", ~boundary.side_a)):
            part, rest = xy[members], xy[~members]
            if len(part) < 3:
                continue
            along = part @ boundary.direction
            full_length = float(np.clip(float(along.max() - along.min()) + params.inflation_m, params.min_push_m,
                                        params.max_push_m))
            for sign in (1.0, -1.0):
                pushes.append(_planned_push(cluster, index, side, part, sign * boundary.direction, full_length,
                                            boundary.ratio, others, table, workspace, params, rest))
    return pushes


def centroid_push(cluster: int, points: np.ndarray, heading_rad: float, others: Sequence[np.ndarray], table: Region,
                  workspace: Region, params: PushParams = PushParams(),
                  length_m: float | None = None) -> PushVector | None:
    """A push through the cluster's centroid toward ``heading_rad`` (the random baselines of ch. 2.3.2): it starts
    level with the cluster's rearmost point along that line and runs the cluster's extent along it plus
    ``inflation_m``, or ``length_m`` where given (clamped as a boundary's push); None for fewer than 3 points."""
    xy = np.asarray(points, dtype=float)[:, :2]
    if len(xy) < 3:
        return None
    direction = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    along = xy @ direction
    wanted = along.max() - along.min() + params.inflation_m if length_m is None else length_m
    length = float(np.clip(wanted, params.min_push_m, params.max_push_m))
    return _planned_push(cluster, -1, "", xy, direction, length, 0.0, others, table, workspace, params)


def _planned_push(cluster: int, boundary: int, side: str, part_xy: np.ndarray, direction: np.ndarray,
                  full_length_m: float, ratio: float, others: Sequence[np.ndarray], table: Region, workspace: Region,
                  params: PushParams, rest_xy: np.ndarray | None = None) -> PushVector:
    """The push of ``part_xy`` along the unit ``direction``: its start behind the part, its length cut short at the
    edge of reach, and the ranking's flags (see the module docstring); ``others``: the other clusters' points,
    ``rest_xy``: the rest of its cluster."""
    start = _start_behind(part_xy, direction)
    width = _across(part_xy, direction)
    lands_on_rest = rest_xy is not None and _under_the_way_down(rest_xy, start, direction, width / 2,
                                                                params.approach_m)
    others = [np.asarray(other, dtype=float).reshape(-1, 2) for other in others]
    others_xy = np.vstack(others) if others else np.zeros((0, 2))
    rest_ahead = [] if rest_xy is None else [_in_lane_ahead(rest_xy, part_xy, direction, full_length_m)]
    others_hit = [other for other in others if len(_in_lane_ahead(other, part_xy, direction, full_length_m))]
    carried = np.vstack([part_xy, *rest_ahead, *others_hit])
    pullable = Region(workspace.x_min, workspace.x_max - params.pull_margin_m, workspace.y_min, workspace.y_max)
    room = min(_room_along(workspace, start, direction), _room_along(pullable, carried, direction))
    length = min(full_length_m, room) if room >= params.min_push_m else full_length_m
    end, moved = start + length * direction, carried + length * direction
    collides = (_near(others_xy, start, end, params.path_clearance_m)
                or _in_sweep(others_xy, part_xy, direction, length, params.path_clearance_m))
    return PushVector(cluster, boundary, side, start, math.atan2(direction[1], direction[0]), length, ratio, width,
                      off_table=not table.contains(end) or _goes_further_out(table, carried, moved, 0.0),
                      collides=collides,
                      starts_in_collision=lands_on_rest or _near(others_xy, start, start, params.start_clearance_m),
                      leaves_workspace=(_goes_further_out(workspace, start, end, params.reach_slack_m)
                                        or _goes_further_out(pullable, carried, moved, params.reach_slack_m)),
                      starts_outside=not workspace.contains(start))


def _in_lane_ahead(points_xy: np.ndarray, part_xy: np.ndarray, direction: np.ndarray, reach_m: float) -> np.ndarray:
    """Those of ``points_xy`` in ``part_xy``'s lane along the unit ``direction`` (between its sides) and ahead of
    its front by at most ``reach_m``: what the part, pushed that far that way, carries along."""
    lateral_axis = np.array([-direction[1], direction[0]])
    lateral, other_lateral = part_xy @ lateral_axis, points_xy @ lateral_axis
    front, other_along = float(np.max(part_xy @ direction)), points_xy @ direction
    return points_xy[(other_along > front) & (other_along <= front + reach_m)
                     & (other_lateral >= lateral.min()) & (other_lateral <= lateral.max())]


def _in_sweep(points_xy: np.ndarray, part_xy: np.ndarray, direction: np.ndarray, length_m: float,
              clearance_m: float) -> bool:
    """Whether any of ``points_xy`` lies ahead of ``part_xy`` in the area it sweeps when carried ``length_m`` along
    the unit ``direction``, grown by ``clearance_m`` (the pushed object runs ahead of the hand, into what lies
    before it; what lies beside it is the hand's path's to judge)."""
    if len(points_xy) == 0:
        return False
    lateral_axis = np.array([-direction[1], direction[0]])
    along, lateral = part_xy @ direction, part_xy @ lateral_axis
    other_along, other_lateral = points_xy @ direction, points_xy @ lateral_axis
    return bool(np.any((other_along > along.max())
                       & (other_along <= along.max() + length_m + clearance_m)
                       & (other_lateral >= lateral.min() - clearance_m)
                       & (other_lateral <= lateral.max() + clearance_m)))


def _across(xy: np.ndarray, direction: np.ndarray) -> float:
    """The extent of ``xy`` across the unit ``direction``."""
    lateral = xy @ np.array([-direction[1], direction[0]])
    return float(lateral.max() - lateral.min())


def rank(pushes: list[PushVector]) -> list[PushVector]:
    """``pushes`` best first."""
    return sorted(pushes, key=PushVector.rank_key)


__all__ = ["RANKED_FLAGS", "PushParams", "PushVector", "Region", "centroid_push", "push_vectors", "rank"]
