"""Push-choice methods of singulation (ch. 2.2, 2.3.2): which cluster to push, how, and when to stop.

A method is a class with a ``name``, registered with `register_method`; every module of this package is imported
when the registry is first used, so adding a method is adding a file. It sees the planner's `PlannerView` (the
clusters with their boundaries, push vectors, histograms and push records) and gives:

* ``singulated(view)``: the track ids of the clusters it believes are one object each;
* ``candidates(view, rng, excluded)``: the pushes to try next, best first, all of one cluster not in ``excluded``
  (the clusters no arm could push this step); empty when it has nothing left to push.

The planner's loop ends when every cluster is singulated in the method's view, when the budget is spent, or when
the only clusters left unsingulated cannot be pushed. The methods share everything else: perception, hypotheses,
the ICP outcome, the behaviours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from workers.registry import Registry
from workers.singulation.hypotheses import Boundary
from workers.singulation.outcome import ClusterTrack
from workers.singulation.push_vectors import PushParams, PushVector, Region, centroid_push


@dataclass
class PlannerView:
    """What a method sees of the scene after a push.

    Attributes:
        tracks: The clusters, with their identity, points, frame and push history (`ClusterTrack`).
        boundaries: Track id -> its boundary hypotheses this frame.
        pushes: Track id -> the four push vectors of each of its boundaries, unranked.
        histograms: Track id -> boundaries per orientation bin.
        counts: Track id -> pushes it received (any outcome).
        last_outcome: Track id -> the outcome of the last push it received (`workers.singulation.outcome`).
        last_pushed: The track pushed last (None before the first push, or when it is gone).
        table, workspace: The table top and the region the robot's pushes may start and end in.
        push_params: Lengths and clearances of pushes.
    """

    tracks: list[ClusterTrack]
    boundaries: dict[int, list[Boundary]] = field(default_factory=dict)
    pushes: dict[int, list[PushVector]] = field(default_factory=dict)
    histograms: dict[int, np.ndarray] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    last_outcome: dict[int, str] = field(default_factory=dict)
    last_pushed: int | None = None
    table: Region = Region(-np.inf, np.inf, -np.inf, np.inf)
    workspace: Region = Region(-np.inf, np.inf, -np.inf, np.inf)
    push_params: PushParams = PushParams()

    def track(self, track_id: int) -> ClusterTrack:
        return next(t for t in self.tracks if t.track_id == track_id)

    def others(self, track_id: int) -> list[np.ndarray]:
        """The points on the table, (m_i, 2), of every cluster but ``track_id``."""
        return [np.asarray(t.points, dtype=float)[:, :2] for t in self.tracks if t.track_id != track_id]


class Method(Protocol):
    name: ClassVar[str]

    def singulated(self, view: PlannerView) -> set[int]: ...

    def candidates(self, view: PlannerView, rng: np.random.Generator, excluded: set[int]) -> list[PushVector]: ...


METHODS = Registry("singulation method", __name__)
register_method = METHODS.register
method_names = METHODS.names


def make_method(name: str, **options: Any) -> Method:
    """A new method of the registered ``name`` (ValueError, listing the known ones, for an unknown name)."""
    return METHODS.make(name, **options)


def feasible(push: PushVector) -> bool:
    """Whether a random push is kept (ch. 2.3.2: not into other objects, not out of the workspace or off the
    table)."""
    return not (push.off_table or push.collides or push.starts_in_collision or push.leaves_workspace
                or push.starts_outside)


def random_centroid_pushes(view: PlannerView, track_id: int, rng: np.random.Generator, count: int = 4,
                           draws: int = 32) -> list[PushVector]:
    """Up to ``count`` feasible pushes through the cluster's centroid in uniformly random directions, in the order
    drawn (of ``draws`` tried)."""
    track, others = view.track(track_id), view.others(track_id)
    kept = []
    for heading in rng.uniform(-math.pi, math.pi, draws):
        push = centroid_push(track_id, track.points, float(heading), others, view.table, view.workspace,
                             view.push_params)
        if push is not None and feasible(push):
            kept.append(push)
            if len(kept) == count:
                break
    return kept


def recentring_pushes(view: PlannerView, track_id: int, min_offset_m: float, max_length_m: float = 0.10,
                      spread_rad: tuple[float, ...] = tuple(math.radians(d) for d in (0, 15, -15, 30, -30, 45, -45))
                      ) -> list[PushVector]:
    """Pushes through the cluster's centroid back toward the centre of the robot's workspace, or turned from that
    line by up to ``spread_rad``, in that order, those starting inside the workspace first: only those that end
    nothing off the table or out of the workspace, run into no other cluster and start clear of them; none when the
    centroid lies within ``min_offset_m`` of the centre. Each runs the centroid's distance to the centre, at most
    ``max_length_m`` (at least the least push): a push back the cluster's extent, 19 cm for a pair, moved it beyond
    the 15 cm within which the next frame matches it (`workers.singulation.outcome`), and it lost its push history."""
    track, others, workspace = view.track(track_id), view.others(track_id), view.workspace
    offset = (np.array([(workspace.x_min + workspace.x_max) / 2, (workspace.y_min + workspace.y_max) / 2])
              - np.asarray(track.points, dtype=float)[:, :2].mean(axis=0))
    if np.linalg.norm(offset) < min_offset_m:
        return []
    toward, length = math.atan2(offset[1], offset[0]), min(float(np.linalg.norm(offset)), max_length_m)
    pushes = [centroid_push(track_id, track.points, toward + turn, others, view.table, workspace, view.push_params,
                            length) for turn in spread_rad]
    clear = [p for p in pushes if p is not None and set(p.avoided()) <= {"starts_outside"}]
    return sorted(clear, key=lambda p: p.starts_outside)


def random_cluster_pushes(view: PlannerView, rng: np.random.Generator, done: set[int], excluded: set[int]
                          ) -> list[PushVector]:
    """Random centroid pushes of a random cluster neither ``done`` nor ``excluded`` with a feasible push."""
    choices = [t.track_id for t in view.tracks if t.track_id not in done and t.track_id not in excluded]
    rng.shuffle(choices)
    for track_id in choices:
        pushes = random_centroid_pushes(view, track_id, rng)
        if pushes:
            return pushes
    return []


__all__ = ["METHODS", "Method", "PlannerView", "feasible", "make_method", "method_names", "random_centroid_pushes",
           "random_cluster_pushes", "recentring_pushes", "register_method"]
