"""The singulation planner's loop, without a bus (ch. 2.1-2.2): observe a frame, explain the last push, choose the
next.

`SingulationPlanner.observe` takes one segmented frame (`Frame`: the clusters' points and pixels, the colour and
depth images, the table). The first frame starts a track per cluster; after a push, `outcome.explain` matches the
clusters by ICP, keeps or renews their identity, frame and push history, and judges the push (split, merged, not
moved, bad fit, moved together). Then, for every cluster, the frame's edges (`edges`) give its boundary hypotheses
in its own frame (`hypotheses`), their orientation histogram and their push vectors (`push_vectors`). The method
(`methods`) says which clusters it believes singulated and which pushes to try next; `pushed` records the push the
executor carried out, for the next frame's explanation. A push that left its cluster where it was (``not_moved``)
``max_not_moved`` times is not offered again (from within ``same_start_m`` and ``same_heading_rad`` of it): a hand
that stops short against something, or misses, would otherwise be sent the same way until the budget is spent
(Guided pushes a bin until it is counted); a cluster with nothing else to push is left out, as one out of reach.

`state` gives the `schemas.planning.SingulationState` of the step: what a person watching needs to see the planner
think.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from schemas.base import Header
from schemas.perception import Point2
from schemas.planning import BoundaryHypothesis, ChosenPush, ClusterState, SingulationState
from workers.singulation.edges import EdgeParams, edge_components, edge_image
from workers.singulation.hypotheses import HypothesisParams, boundary_histogram, boundary_hypotheses, orientation_bin
from workers.singulation.methods import Method, PlannerView
from workers.singulation.outcome import NOT_MOVED, ClusterTrack, Outcome, OutcomeParams, explain
from workers.singulation.push_vectors import PushParams, PushVector, Region, push_vectors


@dataclass(frozen=True)
class FrameCluster:
    """One cluster of a frame.

    Attributes:
        points: (n, 3) its points, robot frame.
        pixels: (n, 2) their image (column, row).
        footprint: (k, 2) its outline on the table.
        height_m: Its top above the table.
    """

    points: np.ndarray
    pixels: np.ndarray
    footprint: np.ndarray
    height_m: float


@dataclass(frozen=True)
class Frame:
    """One segmented camera frame.

    Attributes:
        clusters: Its object clusters.
        colour: (H, W, 3) uint8 RGB, or None.
        depth_m: (H, W) metres (NaN: no reading), or None.
        table: The table top's extent (the ranking keeps pushes on it).
        stamp_ns: Sim time of the frame.
    """

    clusters: list[FrameCluster]
    colour: np.ndarray | None
    depth_m: np.ndarray | None
    table: Region
    stamp_ns: int = 0

    @property
    def image_shape(self) -> tuple[int, int]:
        image = self.depth_m if self.depth_m is not None else self.colour
        return tuple(np.asarray(image).shape[:2])


@dataclass(frozen=True)
class PlannerConfig:
    """The planner's parameters (each module's own, and the robot's workspace).

    Attributes:
        workspace: Where pushes may start and end: the table region both arms reach.
    """

    edges: EdgeParams = EdgeParams()
    hypotheses: HypothesisParams = HypothesisParams()
    pushes: PushParams = PushParams()
    outcome: OutcomeParams = OutcomeParams()
    workspace: Region = Region(0.45, 0.75, -0.30, 0.30)
    max_not_moved: int = 3
    same_start_m: float = 0.03
    same_heading_rad: float = 0.3


@dataclass
class PendingPush:
    push: PushVector
    behaviour: str
    arm: str


@dataclass
class SingulationPlanner:
    """One singulation run's state (see the module docstring).

    Args:
        method: The push choice (`workers.singulation.methods.make_method`).
        bins: Orientation histogram bins.
        config: The parameters.
        seed: Seeds RANSAC and the method's draws.
    """

    method: Method
    bins: int = 4
    config: PlannerConfig = PlannerConfig()
    seed: int = 0
    view: PlannerView | None = None
    outcome: Outcome | None = None
    pushes: int = 0
    frame_stamp_ns: int = 0
    _pending: PendingPush | None = None
    _next_id: int = 0
    _frames: int = 0
    _frame_clusters: dict[int, FrameCluster] = field(default_factory=dict)
    _not_moved: dict[int, list[PushVector]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.bins < 1:
            raise ValueError(f"a histogram needs at least one bin, got {self.bins}")
        self.rng = np.random.default_rng(self.seed)

    def observe(self, frame: Frame) -> Outcome | None:
        """Takes a frame; the outcome of the push before it (None for the first frame, or when no push was
        made since the last frame)."""
        points = [np.asarray(c.points, dtype=float) for c in frame.clusters]
        previous = self.view
        self.outcome = None
        if previous is None:
            tracks = [ClusterTrack(i, p, history=np.zeros(self.bins, dtype=int)) for i, p in enumerate(points)]
            self._next_id = len(tracks)
        else:
            pushed = self._pending.push.cluster if self._pending is not None else -1
            tested = self._pending is not None and self._pending.push.boundary >= 0
            heading = self._pending.push.heading_rad if tested else None
            self.outcome, tracks = explain(previous.tracks, points, pushed, heading, self.bins, self._next_id,
                                           self.config.outcome)
            self._next_id = max([self._next_id - 1, *(t.track_id for t in tracks)]) + 1
            if self._pending is None:
                self.outcome = None
        counts = {t.track_id: previous.counts.get(t.track_id, 0) for t in tracks} if previous else {}
        last = {t.track_id: previous.last_outcome[t.track_id] for t in tracks
                if previous and t.track_id in previous.last_outcome}
        last_pushed = None
        if self._pending is not None and any(t.track_id == self._pending.push.cluster for t in tracks):
            last_pushed = self._pending.push.cluster
            last[last_pushed] = self.outcome.kind
            if self.outcome.kind == NOT_MOVED:
                self._not_moved.setdefault(last_pushed, []).append(self._pending.push)
        self._pending = None
        self.view = self._view(frame, tracks, counts, last, last_pushed)
        self._frame_clusters = {t.track_id: c for t, c in zip(tracks, frame.clusters)}
        self.frame_stamp_ns = frame.stamp_ns
        self._frames += 1
        return self.outcome

    def _view(self, frame: Frame, tracks: list[ClusterTrack], counts: dict[int, int], last: dict[int, str],
              last_pushed: int | None) -> PlannerView:
        config = self.config
        view = PlannerView(tracks, counts=counts, last_outcome=last, last_pushed=last_pushed, table=frame.table,
                           workspace=config.workspace, push_params=config.pushes)
        edges = edge_components(edge_image(frame.colour, frame.depth_m, config.edges), config.edges) \
            if tracks else []
        for track, cluster in zip(tracks, frame.clusters):
            boundaries = boundary_hypotheses(cluster.points, cluster.pixels, frame.image_shape, edges, track.yaw_rad,
                                             config.hypotheses, seed=self.seed + self._frames)
            view.boundaries[track.track_id] = boundaries
            view.histograms[track.track_id] = boundary_histogram(boundaries, self.bins)
            view.pushes[track.track_id] = push_vectors(track.track_id, cluster.points, boundaries,
                                                       view.others(track.track_id), frame.table, config.workspace,
                                                       params=config.pushes)
        return view

    def singulated(self) -> set[int]:
        """Track ids of the clusters the method believes are one object each."""
        return self.method.singulated(self.view)

    def finished(self) -> bool:
        """Whether the method believes every cluster is one object (at once for an empty table)."""
        return len(self.singulated()) == len(self.view.tracks)

    def candidates(self, excluded: set[int]) -> list[PushVector]:
        """The method's pushes to try next (see `workers.singulation.methods.Method.candidates`), without those
        that failed to move their cluster ``max_not_moved`` times (see the module docstring)."""
        excluded = set(excluded)
        while True:
            offered = self.method.candidates(self.view, self.rng, excluded)
            kept = [push for push in offered if not self._failed(push)]
            if kept or not offered:
                return kept
            excluded.add(offered[0].cluster)

    def _failed(self, push: PushVector) -> bool:
        config = self.config
        alike = [p for p in self._not_moved.get(push.cluster, [])
                 if np.linalg.norm(p.start_xy - push.start_xy) < config.same_start_m
                 and abs(math.remainder(p.heading_rad - push.heading_rad, 2 * math.pi)) < config.same_heading_rad]
        return len(alike) >= config.max_not_moved

    def height_of(self, track_id: int) -> float:
        """The cluster's height above the table in the latest frame."""
        return float(self._frame_clusters[track_id].height_m)

    def tallest_m(self) -> float:
        """The tallest cluster's height above the table in the latest frame (0 for none)."""
        return max((float(c.height_m) for c in self._frame_clusters.values()), default=0.0)

    def pushed(self, push: PushVector, behaviour: str, arm: str) -> None:
        """Records a push the executor carried out: the next frame explains it."""
        self._pending = PendingPush(push, behaviour, arm)
        self.pushes += 1
        self.view.counts[push.cluster] = self.view.counts.get(push.cluster, 0) + 1

    def state(self, episode_id: str, method: str, chosen: PendingPush | None = None, done: bool = False,
              reason: str = "", last_push: str = "", unreachable: set[int] = frozenset()) -> SingulationState:
        """The step's `SingulationState`."""
        view, singulated = self.view, self.singulated()
        clusters = []
        for track in view.tracks:
            track_id = track.track_id
            boundaries = view.boundaries[track_id]
            clusters.append(ClusterState(
                track_id=track_id, centroid=Point2(*map(float, track.centroid)),
                footprint=[Point2(float(x), float(y)) for x, y in self._frame_clusters[track_id].footprint],
                yaw_rad=float(track.yaw_rad),
                boundaries=[BoundaryHypothesis(
                    point=Point2(float(b.point[0]), float(b.point[1])),
                    direction_rad=float(math.atan2(b.direction[1], b.direction[0])), angle_rad=float(b.angle_rad),
                    ratio=float(b.ratio), pushed=bool(track.history[orientation_bin(b.angle_rad, self.bins)] > 0))
                    for b in boundaries],
                boundary_histogram=[int(v) for v in view.histograms[track_id]],
                push_history=[int(v) for v in track.history], pushes=view.counts.get(track_id, 0),
                singulated=track_id in singulated, reachable=track_id not in unreachable))
        chosen_push = None
        if chosen is not None:
            push = chosen.push
            angle = None
            if push.boundary >= 0:
                angle = float(view.boundaries[push.cluster][push.boundary].angle_rad)
            chosen_push = ChosenPush(track_id=push.cluster, start=Point2(*map(float, push.start_xy)),
                                     heading_rad=float(push.heading_rad), length_m=float(push.length_m),
                                     behaviour=chosen.behaviour, arm=chosen.arm, boundary_angle_rad=angle,
                                     avoided=push.avoided())
        return SingulationState(header=Header(stamp_ns=self.frame_stamp_ns, frame_id="base_footprint"),
                                episode_id=episode_id, method=method, bins=self.bins, step=self.pushes,
                                frame_stamp_ns=self.frame_stamp_ns, clusters=clusters,
                                outcome=self.outcome.kind if self.outcome else "", last_push=last_push,
                                chosen=chosen_push, done=done, reason=reason)


__all__ = ["Frame", "FrameCluster", "PendingPush", "PlannerConfig", "SingulationPlanner"]
