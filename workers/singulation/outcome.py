"""Explaining a push's outcome and accumulating evidence (ch. 2.2.3).

After a push the scene is segmented again. Clusters before and after are matched one to one by the distance of
their centroids (the Hungarian assignment, scipy's ``linear_sum_assignment``, within ``match_distance_m``); a
moved cluster's motion is estimated by ICP (`workers.segmenter.icp.register`) and composed with its earlier motion,
so its frame, and with it the push history and the orientation of its boundaries, turns with it. Then:

* **split**: more clusters than before: a boundary is confirmed; the pieces (the clusters that match no earlier
  one, and the one that matches the pushed cluster) start as new clusters, with an empty push history and the
  identity motion;
* **merged**: fewer: the merged cluster (one that matches no earlier one, or holds ``merged_growth`` times the points
  of the one it matches) starts afresh (a conservative view of an accidental collision);
* otherwise the pushed cluster either **did not move** (its centroid moved less than ``moved_m``), moved with a
  **bad fit** (after ICP's alignment, the RMS distance of every point before to its nearest point after, or the
  other way, above ``max_rmse_m``: the original's fitness score, whose limit of 1e-4 m^2 is 1 cm; or ICP's fitness
  below ``min_fitness``: the push began to disturb several objects inside it without separating them, so the same
  push may yet do it) or **moved together**, one rigid body: only then does the push's direction bin of its history
  count (Fig. 10; the direction in the cluster's frame as it was when pushed, the frame its boundaries were found
  in: with the frame after the push, a pair pushed along its boundary at 89.7 degrees, which turned a little on the
  way, had the push counted in the bin at the other end of the half turn, and its boundary's bin stayed untested),
  and only for a push that tested a boundary (one of its hypothesised objects pushed along it): a push of the whole
  cluster through its centroid (the baselines', or Guided's push back into reach) moves a touching pair as one body
  whatever the direction: counted, it would mark tested a bin that no push along a boundary tested.

The 1 cm limit, measured on rendered 640 x 480 frames with depth noise (two blocks pressed together, moved by
set poses): the pair moved rigidly fits within 0.27-0.31 cm for moves up to 6 cm and 0.2 rad, 0.43-1.02 cm when it
turns 0.5-1.5 rad (the camera sees other faces); one block slid 1-3 cm along the seam fits within 0.33-0.57 cm,
0.69-0.85 cm when the pair also turned. No limit tells a slid pair from a turned rigid one: 1 cm counts every
rigid push but the largest turns, and a slid pair is judged as one body, the failure the thesis names for
rand-ICP ("moved together after being pushed").
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from workers.segmenter.icp import register
from workers.singulation.hypotheses import half_turn_angle, orientation_bin

SPLIT, MERGED, NOT_MOVED, BAD_FIT, MOVED_TOGETHER = "split", "merged", "not_moved", "bad_fit", "moved_together"


@dataclass(frozen=True)
class OutcomeParams:
    """See the module docstring (``max_rmse_m``: the original's ICP limit, 1e-4 m^2 of mean squared error)."""

    match_distance_m: float = 0.15
    moved_m: float = 0.01
    max_rmse_m: float = 0.01
    min_fitness: float = 0.8
    icp_distance_m: float = 0.02
    merged_growth: float = 1.3


@dataclass
class ClusterTrack:
    """What the planner keeps of one cluster across pushes.

    Attributes:
        track_id: Its identity (kept while it is matched).
        points: (n, 3) its points in the latest frame.
        yaw_rad: Its rotation since it was first seen (its frame's angle in the robot frame).
        history: (bins,) pushes counted per direction bin, in its own frame.
    """

    track_id: int
    points: np.ndarray
    yaw_rad: float = 0.0
    history: np.ndarray = field(default_factory=lambda: np.zeros(4, dtype=int))

    @property
    def centroid(self) -> np.ndarray:
        return np.asarray(self.points, dtype=float)[:, :2].mean(axis=0)


@dataclass(frozen=True)
class Outcome:
    """What a push did.

    Attributes:
        kind: ``split``, ``merged``, ``not_moved``, ``bad_fit`` or ``moved_together``.
        counted: Whether the push was added to the pushed cluster's history.
        fitness: ICP's fitness for the pushed cluster (None when it was not matched or did not move).
        rmse_m: The RMS distance of all its points after the alignment (`fit_error`), likewise.
        moved_m: How far the pushed cluster's centroid moved (None when it was not matched).
    """

    kind: str
    counted: bool
    fitness: float | None = None
    rmse_m: float | None = None
    moved_m: float | None = None


def fit_error(source: np.ndarray, target: np.ndarray, transform: np.ndarray) -> float:
    """The RMS distance of every point of ``source``, moved by ``transform``, to its nearest point of ``target``,
    and of every point of ``target`` to the moved ``source``: the larger (a cluster that lost or gained a part
    shows in one direction only)."""
    source, target = np.asarray(source, dtype=float), np.asarray(target, dtype=float)
    moved = source @ transform[:3, :3].T + transform[:3, 3]
    forward, _ = cKDTree(target).query(moved)
    backward, _ = cKDTree(moved).query(target)
    return float(max(np.sqrt(np.mean(forward ** 2)), np.sqrt(np.mean(backward ** 2))))


def match(before: list[ClusterTrack], after: list[np.ndarray], distance_m: float) -> dict[int, int]:
    """{index in ``after``: index in ``before``} of the one-to-one centroid matches within ``distance_m``."""
    if not before or not after:
        return {}
    centres = np.array([np.asarray(p, dtype=float)[:, :2].mean(axis=0) for p in after])
    cost = np.linalg.norm(centres[:, None, :] - np.array([t.centroid for t in before])[None, :, :], axis=2)
    rows, columns = linear_sum_assignment(cost)
    return {int(r): int(c) for r, c in zip(rows, columns) if cost[r, c] <= distance_m}


def explain(before: list[ClusterTrack], after: list[np.ndarray], pushed_id: int, push_heading_rad: float | None,
            bins: int, next_id: int, params: OutcomeParams = OutcomeParams()) -> tuple[Outcome, list[ClusterTrack]]:
    """The outcome of pushing the cluster ``pushed_id`` toward ``push_heading_rad`` (None: a push that tested no
    boundary, counted in no bin; see the module docstring), and the clusters after it with their kept or fresh state
    (new ids from ``next_id`` on)."""
    matches = match(before, after, params.match_distance_m)
    tracks, fresh = [], next_id
    pushed_after, fit, error = None, None, None
    for index, points in enumerate(after):
        if index in matches:
            old = before[matches[index]]
            moved = float(np.linalg.norm(np.asarray(points, dtype=float)[:, :2].mean(axis=0) - old.centroid))
            yaw = old.yaw_rad
            if moved >= params.moved_m:
                result = register(old.points, points, max_distance_m=params.icp_distance_m)
                yaw += result.yaw_rad
                if old.track_id == pushed_id:
                    fit, error = result, fit_error(old.points, points, result.transform)
            track = replace(old, points=np.asarray(points), yaw_rad=yaw, history=old.history.copy())
            if old.track_id == pushed_id:
                pushed_after = (track, moved, old.yaw_rad)
        else:
            track = ClusterTrack(fresh, np.asarray(points), history=np.zeros(bins, dtype=int))
            fresh += 1
        tracks.append(track)
    if len(after) != len(before):
        # a split or a merge: no history is updated, and the pieces or the merged cluster start afresh
        for index, track in enumerate(tracks):
            old = before[matches[index]] if index in matches else None
            if old is not None and (old.track_id == pushed_id if len(after) > len(before)
                                    else len(track.points) > params.merged_growth * len(old.points)):
                tracks[index] = ClusterTrack(fresh, track.points, history=np.zeros(bins, dtype=int))
                fresh += 1
        return Outcome(SPLIT if len(after) > len(before) else MERGED, False,
                       None if fit is None else fit.fitness, error, None if pushed_after is None else pushed_after[1]), \
            tracks
    if pushed_after is None:
        return Outcome(NOT_MOVED, False), tracks
    track, moved, yaw_pushed = pushed_after
    if moved < params.moved_m or fit is None:
        return Outcome(NOT_MOVED, False, moved_m=moved), tracks
    if error > params.max_rmse_m or fit.fitness < params.min_fitness:
        return Outcome(BAD_FIT, False, fit.fitness, error, moved), tracks
    if push_heading_rad is None:
        return Outcome(MOVED_TOGETHER, False, fit.fitness, error, moved), tracks
    track.history[orientation_bin(half_turn_angle(push_heading_rad - yaw_pushed), bins)] += 1
    return Outcome(MOVED_TOGETHER, True, fit.fitness, error, moved), tracks


def singulated(track: ClusterTrack, boundary_histogram: np.ndarray) -> bool:
    """Whether every direction bin holding a boundary of the cluster has been pushed (ch. 2.1)."""
    return bool(np.all((np.asarray(boundary_histogram) == 0) | (track.history > 0)))


__all__ = ["BAD_FIT", "ClusterTrack", "MERGED", "MOVED_TOGETHER", "NOT_MOVED", "Outcome", "OutcomeParams", "SPLIT",
           "explain", "fit_error", "match", "singulated"]
