"""The registered-model proxy: the robot's own model of the object, captured before contact and registered every
frame to what the camera still sees, so the estimate stays on the object while the hand covers part of it.

Not one of the thesis's five proxies (they keep their definitions): a proxy for the learners and controllers that
need the object's pose under the hand. The thesis's proxies summarise the visible points (their centroid, box or
ellipse), so when the hand hides part of the object the summary moves though the object does not (on main the
centroid proxy was 2.8 cm median off during a push, from the hidden points alone).

- **Model.** The first frame after `reset` (the executor resets perception before the hand comes): the outline of
  the cluster on the table (its concave boundary), resampled every ``spacing_m`` with its outward normals, in the
  frame of its minimum-area rectangle (centre and long axis). Only what the robot saw; never the truth.
- **Registration.** Each later frame: the visible outline, registered onto the model's by 2-D ICP, point to line
  (x, y and the rotation about the vertical: objects slide on the table), from the last pose moved on by one
  frame's motion (after frames that placed nothing, the change since the model was last placed is spread over
  them: measured at `caaefbc`, taken as one frame's, it carried a teddy bear's model 3 cm off). Each visible
  outline point is paired with the nearest model outline point and its distance measured along that point's
  normal, so a long side constrains only across itself (point to point, the interior of a filled model pulls
  toward no motion at all: measured, the estimate stayed put while the box slid 9 cm).
  The outline where the robot in front cuts the view (within ``occlusion_edge_m`` of the cluster's occlusion-edge
  points, `SegmentedCluster.occlusion_edge`) is left out when at least ``min_points`` others remain: it is where
  the view stops, not where the object does (measured at `2d75fe1` on the same recorded frames: a food box under
  the overhead hand and a telephone under the fingertips showed a corner and the hand's cut across it; the cut
  turned the model 0.12-0.18 rad off, p95 2.39 and 1.66 cm in contact, 0.48 and 0.35 cm without it).
  Pairs are weighted by Tukey's biweight (``robust_m``): the edge the hand cuts into the visible outline lies
  inside the model and pulls little; the model's parts that the robot hides are unknown, not absent, and pull
  nothing (visible points are paired with the model, never the other way round). Gauss-Newton steps until the
  pose moves less than 0.05 mm. When the fit from that prediction is stale (below), registration starts again from
  the last pose turned by 0, +-0.2 and +-0.4 rad, and from the visible outline's rectangle, and keeps the best of
  those that are not stale, if any (a box the gripper turns quickly can fall into a wrong local minimum, 2.5 cm
  off, and stay there).
- **What the visible outline does not constrain** stays where it was. Each step's information (`_information`:
  J^T W J of the pairs, over normals smoothed over ``shape_smoothing_m``, so the raster's staircase along a slanted
  edge counts as the straight edge it is) says along which directions of (x, y, r theta) anything seen tells the
  model where to stop; along translations under ``min_information``, and the turn under ``min_turn_information``,
  the step goes to the last pose instead of on with the prediction (solution remapping, Zhang et al. 2016, "On
  degeneracy of optimization-based state estimation problems"). The information is a mean over the pairs, but
  over no fewer than ``information_floor`` of the model's outline points: a small piece of a long model says
  little of where the model is, though its pairs point every way (measured at `49f643b`: a 2 cm piece of a small
  brush under the fingertips, read as fixing its pose, turned and slid the model 1 cm a frame along the brush at
  rest, 5.8 cm off). Measured at `96ac5c8` in a recorded push: a small brush at rest, the arm over all but a 5 cm
  strip of one side, whose staircase fits again 1.8 cm along;
  the model slid on with that motion 4.5 cm along its axis, then 10 cm back (the eval's worst step); a 2 cm
  piece of its handle end turned the model about it, 3.7 cm off. Such a fit is held; another start's fit
  replaces it only when constrained throughout and better by ``rescue_margin`` of quality, and a fit out of the
  trust region (below) must be constrained along its jump by ``jump_information``. Another start's fit that is
  held is never kept: held at its start, it is where that start put it, not where anything seen does (measured at
  `c31b9b4`: a 1 x 2 cm piece of a small brush's end, the model kept at the start turned 0.2 rad about it, 2.0 cm
  off for 9 frames). What the visible outline constrains only weakly moves only in part: the pose kept is the fit
  turned back toward the last pose, and moved back toward it, by shares that fall linearly from all of it at
  ``min_turn_information`` and ``min_information`` to none at ``full_turn_information`` and ``full_information``
  (`_partly_back`: the fit weighted with the last pose, as a filter weighs a measurement by its information). The turn
  is taken back about the pairs' centre, with the translation that best fits what is seen given that turn (measured at
  `4454218`: turned back about the visible outline's centre, a mug spinning under the gripper sweep, whose handle
  alone fixes its turn, stepped 2.1 cm off its circle). Measured at `fddec2e` on the recorded frames of a hair brush
  at rest under the fingertips-down push, its head under the hand: with 0.05-0.13 of information along the handle (the
  handle's end, on the raster), the fits went 0.5-1.2 cm back and forth along it from frame to frame, and the model,
  carried with them, ended 1.4-1.8 cm off; with 0.019 of turn information the model turned 0.12 rad in a frame about
  the 4 cm of handle in view, 1.6 cm off across it (p95 2.11-2.25 cm in contact on two runs; 0.91 and 0.99 cm with the
  shares).
- **Trust region.** A fit that moves the model's centre more than ``max_motion_m`` from the last frame's is
  believed only when it is good (``jump_quality`` of the visible outline points on the model's) and sees at least
  ``jump_seen`` of the model's outline; otherwise the frame fails as `ProxyUnsure`: the object is in view, so the
  tracker holds the last estimate rather than carrying it with the hand (measured: carried, a hand sliding along a
  brush's handle took the model 11 cm off the brush, which stayed). A small piece of a long object fits at many
  places along it: measured in a recorded compare-controllers run, with only the tip of a 30 cm brush in view (18 %
  of its outline) the model slid 17.6 cm along its axis in one frame and stayed there; a correction the trust region
  must let through (the same brush's model 5 cm off, found again 7 cm away) saw 36 % of the outline with 90 % of
  its points on it. Nor may such a fit leave more than ``jump_outside`` of all the outline seen, the robot's cut
  included, outside the model: the cut lies on the object, so inside it (measured at `86a05d1`: a medicine bottle
  under the overhead hand, a sliver of its rim in view, the model jumped 3.6 cm with 95 % of the rim on it and the
  cut 4 cm outside it, and stayed 3.8-4.3 cm off; the fits let through in that run left at most 0.4 % outside,
  those this refuses 37-57 %). The region is centred on the last pose, not on the prediction: a wrong step would
  otherwise carry the region on with it (measured: a camcorder's model stayed 3 cm off for 800 frames).
- **Parts.** When the arm across the object splits it into several clusters, the tracker passes the others with the
  tracked one (``merges_fragments``, `outline`): every part's outline is registered together, and the rescue starts
  from the rectangle around them all. So are the other blobs of a cluster's footprint (`_other_blobs`): the
  clustering's tolerance can join pieces that the footprint's raster keeps apart, and a cluster's boundary is its
  largest blob's. A frame seen in parts is never clear of the robot (no re-capture from it).
- **Estimate.** The model rectangle's centre and long axis, moved by the registration: a full heading, continuous
  from the first frame (period 2 pi). The centre is that of the model's rectangle grown to the outline seen beyond
  it (`_leaning`, within ``lean_reach_m``): a tall object leaning under the hand shows its top beyond its standing
  footprint, seen from above, and its true footprint grows with it, while the model stays rigid (what the robot
  hides is taken from the model). Hidden under the hand, the model moves on as it leaned when last seen.
- **Hidden under the hand** (``follows_hand``): on a frame where the tracker finds nothing of the object while a
  hand is at it (a small box under the overhead hand shows no cluster at all), `follow` moves the model by the
  hand's displacement since the last frame (in contact, the object goes where the hand pushes it: the naive model
  of ch. 5) and counts the frame as not a good fit; the next frame that shows the object is registered from there.
- **Captured afresh** when the model no longer explains what is seen: an object that tips over (a bottle knocked
  down), turns a new side up, or was still settling when first seen. A frame is stale when fewer than
  ``stale_quality`` of the visible outline points lie within ``inlier_m`` of the model's, or, with nothing of the
  robot bordering the object in the image (``robot_adjacent_fraction`` zero: nothing of it is hidden by the
  robot), more than ``stale_occluded`` of the model's outline is not seen or more than ``grown_share`` of the visible
  outline lies more than ``outside_m`` outside the model (seen whole, the object shows more than the model has:
  measured at `fddec2e`, a large brush at rest captured from a frame that showed it 28 cm long, the next ones 30 cm
  with nothing of the robot in view; the short model stayed 1.3 cm off through the push, p95 1.57 cm), or registration
  finds too few outline points near the model's. After ``recapture_frames`` stale frames in a row clear of the robot
  whose outlines agree in size to within ``settled_m`` (settled, not still falling), the model is the outline seen
  now, in its rectangle's frame turned by the multiple of pi that keeps the heading continuous. Not from a frame
  the robot borders (an outline the hand cuts is no model: the rule of the feature-point proxy), unless the object
  is seen outside its model: what the robot hides only removes outline from view, so when ``contradicted_share`` of the
  visible outline, or of all the outline seen, the robot's cut included (it lies on the object), lies more than
  ``outside_m`` outside the registered model, seen whole (not in parts), the object has changed its shape under
  the hand (measured at `fa64a88`: a red bottle and a shampoo bottle that fell under the hand were tracked by their
  standing models, 2-8 cm off for 2-6 s, until the hand left; at `54f7c84`, in three recorded evals, a medicine
  bottle tipping over under the fingertip kept its own edges on the standing model while the cut lay 2-3 cm
  beyond it: the model fell 1.8-2.0 cm behind the footprint, then stepped 2.1 cm to it); so it has when the
  trust region refuses every fit and each leaves that share outside the model. Such frames count too; until they
  settle the estimate is the footprint seen on a frame on which the robot hides none of the object (clear of it,
  or beside it with none of the outline on an occlusion edge: its rectangle, as a capture would make it; the model
  stays where it was), and elsewhere the proxy is unsure (`ProxyUnsure`: the tracker holds the object where it was
  last placed, rather than report a model known not to fit while the object falls). A model captured from a frame
  the robot borders is provisional: it is captured again from the first settled frames clear of the robot. Nor is
  it captured from such a frame when its footprint has the model's area (to within ``changed_area``): an object
  that fell shows a footprint of another size, while one that only leans under the hand keeps its size, and its
  outline there misses what the hand hides (`_check_cut_capture`). The estimate steps to where the object is at
  each capture (``pushlab eval perception --contact`` reports steps beyond the true footprint centre's own apart).
- **Uncertainty**, in the track: ``fit_residual_m``, the weighted RMS distance of the visible outline to the
  model's; ``occluded_fraction``, the share of the model's outline with no visible outline point within 1 cm
  (hidden by the hand, or by the object's own turn); ``frames_since_good_fit``, frames since the fit was good (the
  residual under ``good_residual_m`` and the frame not stale); the quality, the share of visible outline points
  within ``inlier_m`` of the model's.

Limits: under the hand, a model that has gone stale is kept until the object is seen clear of the robot (its
estimate is then as wrong as the model, and the track says so); the model is one view's outline, so the far side
of a round object the camera cannot see is missing from it (a sitting teddy bear's footprint centre is 0.7 cm
off); the heading of a round outline is not observable and drifts (`pushlab eval perception --contact` measures
these).
"""

from __future__ import annotations

import collections
from typing import ClassVar, NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from workers.segmenter.footprint import concave_boundaries, min_area_rectangle
from workers.tracker.proxies import ProxyEstimate, ProxyFailed, ProxyInput, ProxyUnsure, register_proxy


def outline_samples(boundary: np.ndarray, spacing_m: float, smoothing_m: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``spacing_m`` along the closed counter-clockwise polygon ``boundary`` (m, 2), and the outward
    unit normal at each, from the chord ``smoothing_m`` either side of it (a boundary on a raster is a staircase)."""
    closed = np.vstack([boundary, boundary[:1]])
    lengths = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(lengths)])
    at = np.arange(0.0, along[-1], spacing_m)
    points = np.column_stack([np.interp(at, along, closed[:, 0]), np.interp(at, along, closed[:, 1])])
    half = max(1, int(round(smoothing_m / spacing_m)))
    ahead, behind = np.roll(points, -half, axis=0), np.roll(points, half, axis=0)
    tangent = ahead - behind
    normals = np.column_stack([tangent[:, 1], -tangent[:, 0]])  # outward for a counter-clockwise outline
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return points, normals


def _weighted_mean(points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``np.average(points, axis=0, weights=weights)`` for (n, 2) ``points``, by the same operations in the same
    order (the same bits), without its argument handling, which cost more than the sums on a model's outline.
    The weights must not sum to 0."""
    column = weights[:, None]
    return np.multiply(points, column).sum(axis=0) / column.sum(axis=0)


def _rotation(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def _axis_nearest(axis_rad: float, heading_rad: float) -> float:
    """The direction of the axis ``axis_rad`` (defined up to pi) nearest ``heading_rad``."""
    return axis_rad + np.pi * round((heading_rad - axis_rad) / np.pi)


class _Fit(NamedTuple):
    """A registration and how well it fits: the model's pose, the share of visible outline points within
    ``inlier_m`` of the model's, their robust RMS distance (m), and the share of them more than ``outside_m``
    outside the model's outline (what the robot hides only removes outline from view: an object seen outside its
    model has changed its shape on the table)."""

    t: np.ndarray
    theta: float
    quality: float
    residual_m: float
    outside: float = 0.0
    information: np.ndarray = np.zeros((3, 3))  # `RegisteredModelProxy._information` at this pose
    held: bool = False  # held at the anchor along what the visible outline does not constrain (`_register`)
    pivot: np.ndarray = np.zeros(2)  # the pairs' weighted centre on the table, about which ``information`` turns


@register_proxy
class RegisteredModelProxy:
    name: ClassVar[str] = "registered_model"
    provides_theta: ClassVar[bool] = True
    needs_color: ClassVar[bool] = False
    follows_hand: ClassVar[bool] = True
    merges_fragments: ClassVar[bool] = True

    def __init__(self, spacing_m: float = 0.002, robust_m: float = 0.008, inlier_m: float = 0.004,
                 good_residual_m: float = 0.004, iterations: int = 30, min_points: int = 10,
                 stale_quality: float = 0.6, stale_occluded: float = 0.15, recapture_frames: int = 3,
                 settled_m: float = 0.005, max_motion_m: float = 0.02, jump_quality: float = 0.8,
                 jump_seen: float = 0.25, outside_m: float = 0.01, contradicted_share: float = 0.25,
                 shape_smoothing_m: float = 0.03, min_information: float = 0.05,
                 min_turn_information: float = 0.015,
                 jump_information: float = 0.1, rescue_margin: float = 0.1,
                 occlusion_edge_m: float = 0.006, changed_area: float = 0.25, jump_outside: float = 0.1,
                 footprint_cell_m: float = 0.005, information_floor: float = 0.1,
                 full_information: float = 0.15, full_turn_information: float = 0.03,
                 grown_share: float = 0.05, lean_reach_m: float = 0.05, lean_tolerance_m: float = 0.004) -> None:
        self.spacing_m, self.robust_m, self.inlier_m = spacing_m, robust_m, inlier_m
        self.good_residual_m, self.iterations, self.min_points = good_residual_m, iterations, min_points
        self.stale_quality, self.stale_occluded, self.recapture_frames = stale_quality, stale_occluded, recapture_frames
        self.settled_m, self.max_motion_m = settled_m, max_motion_m
        self.jump_quality, self.jump_seen = jump_quality, jump_seen
        self.outside_m, self.contradicted_share = outside_m, contradicted_share
        self.shape_smoothing_m, self.min_information = shape_smoothing_m, min_information
        self.min_turn_information = min_turn_information
        self.jump_information, self.rescue_margin = jump_information, rescue_margin
        self.occlusion_edge_m, self.changed_area, self.jump_outside = occlusion_edge_m, changed_area, jump_outside
        self.footprint_cell_m, self.information_floor = footprint_cell_m, information_floor
        self.full_information, self.full_turn_information = full_information, full_turn_information
        self.grown_share = grown_share
        self.lean_reach_m, self.lean_tolerance_m = lean_reach_m, lean_tolerance_m
        self.reset()

    def reset(self) -> None:
        self._model: tuple[np.ndarray, np.ndarray] | None = None  # outline points and normals, rectangle frame
        self._shape_normals: np.ndarray | None = None  # the same points' normals over ``shape_smoothing_m``
        self._radius_m = 0.0  # the model outline's RMS distance from its centre
        self._area_m2 = 0.0  # the area of the rectangle the model was captured in
        self._tree: cKDTree | None = None
        self._pose: tuple[np.ndarray, float] | None = None  # (translation, rotation) of the model now
        self._motion: tuple[np.ndarray, float] = (np.zeros(2), 0.0)  # the change of pose per frame, lately
        self._frames_unplaced = 0  # frames since the model was last placed (a fit believed, a capture, the hand)
        self._frames_since_good = 0
        self._provisional = False  # captured while the robot bordered the object: replaced once it is seen clear
        self._lean = np.zeros(2)  # the footprint reported less the model's centre, in the model's frame (`_leaning`)
        # rectangle sizes of the latest consecutive frames seen clear of the robot that the model did not explain
        self._stale_sizes: collections.deque = collections.deque(maxlen=self.recapture_frames)

    def _capture(self, boundary: np.ndarray, rectangle, heading_near: float | None = None,
                 provisional: bool = False) -> ProxyEstimate:
        """Makes the model the outline seen now (in the frame of its rectangle, whose long axis is turned by the
        multiple of pi that keeps the heading nearest ``heading_near``) and returns its estimate; ``provisional``:
        the robot bordered the object (the outline may be cut), so the model is captured again once the object is
        seen clear of it, and not at all from a footprint of the model's size (`_check_cut_capture`)."""
        if provisional:
            self._check_cut_capture(rectangle)
        centre, angle = np.asarray(rectangle.centre, dtype=float), float(rectangle.angle_rad)
        if heading_near is not None:
            angle = _axis_nearest(angle, heading_near)
        local = (boundary - centre) @ _rotation(angle)
        points, normals = outline_samples(local, self.spacing_m)
        self._model, self._tree = (points, normals), cKDTree(points)
        self._shape_normals = outline_samples(local, self.spacing_m, self.shape_smoothing_m)[1]
        self._radius_m = float(np.sqrt(np.mean(np.sum(points ** 2, axis=1))))
        self._area_m2 = float(rectangle.length_m * rectangle.width_m)
        self._pose, self._motion = (centre, angle), (np.zeros(2), 0.0)
        self._frames_unplaced = 0
        self._frames_since_good = 0
        self._provisional = provisional
        self._lean = np.zeros(2)
        self._stale_sizes.clear()
        return ProxyEstimate(float(centre[0]), float(centre[1]), angle, quality=1.0, fit_residual_m=0.0,
                             occluded_fraction=0.0)

    def estimate(self, observation: ProxyInput) -> ProxyEstimate:
        cluster = observation.cluster
        self._frames_unplaced += 1  # until this frame places the model
        boundary = np.asarray(cluster.boundary, dtype=float)
        if len(boundary) < 3:
            raise ProxyFailed(f"an outline of {len(boundary)} points; registration needs a polygon")
        visible, _ = outline_samples(boundary, self.spacing_m)
        if len(visible) < self.min_points:
            raise ProxyFailed(f"{len(visible)} outline points; registration needs {self.min_points}")
        if self._model is None:  # the first frame: the model is what the robot sees now
            return self._capture(boundary, cluster.rectangle)
        # every part's outline is registered (each with the cluster it belongs to): the other clusters of the
        # object and the other blobs of each cluster's footprint (its boundary is its largest blob's)
        parts = []
        for owner in [cluster, *observation.fragments]:
            own = [] if owner is cluster else [np.asarray(owner.boundary, dtype=float)]
            parts += [(outline, owner) for outline in own + self._other_blobs(owner) if len(outline) >= 3]
        in_parts = bool(parts or observation.fragments)
        # no pixel of the object borders the robot's in the image, and it is seen whole (not split by the arm)
        clear = cluster.robot_adjacent_fraction <= 0.0 and not in_parts
        rectangle = cluster.rectangle
        hidden_beyond = self._occlusion_edge(visible, cluster)
        if parts:  # the rescue starts from the rectangle around them all
            samples = [outline_samples(outline, self.spacing_m)[0] for outline, _ in parts]
            visible = np.vstack([visible] + samples)
            hidden_beyond = np.concatenate([hidden_beyond] + [self._occlusion_edge(part_samples, owner)
                                                              for part_samples, (_, owner) in zip(samples, parts)])
            rectangle = min_area_rectangle(np.vstack([boundary] + [outline for outline, _ in parts]))
        # the robot borders the object but hides none of it (it lies behind, by the occlusion-edge flags)
        unhidden = (not in_parts and cluster.occlusion_edge is not None
                    and len(cluster.occlusion_edge) > 0 and not np.any(hidden_beyond))
        seen = visible  # all of the outline seen, the robot's cut included: it lies on the object, in its model
        if np.count_nonzero(~hidden_beyond) >= self.min_points:  # registered to the object's own edges only
            visible = visible[~hidden_beyond]
        previous_t, previous_theta = self._pose
        fit, failure, refused_outside = self._best_fit(visible, rectangle, seen)
        if fit is None:  # no start found enough outline points near the model's, or none counts (the trust region)
            # every fit the trust region refused leaves the outline seen whole outside the model: changed shape
            contradicted = refused_outside >= self.contradicted_share and not in_parts
            if self._stale(clear or contradicted, True, cluster.rectangle):
                return self._capture(boundary, cluster.rectangle, heading_near=previous_theta, provisional=not clear)
            if contradicted:
                return self._changing_shape(clear or unhidden, cluster.rectangle, refused_outside, previous_theta)
            raise failure
        t, theta, quality, residual, outside = fit[:5]
        occluded = self._occluded(visible, fit)
        # seen outside the model, whole, the robot's cut included (it lies on the object): the object changed its
        # shape (fell over) under the hand
        outside = max(outside, self._outside(seen, fit))
        contradicted = outside >= self.contradicted_share and not in_parts
        stale = (quality < self.stale_quality or contradicted
                 or (clear and (occluded > self.stale_occluded or self._provisional
                                or outside > self.grown_share)))
        if self._stale(clear or contradicted, stale, cluster.rectangle):
            return self._capture(boundary, cluster.rectangle, heading_near=theta, provisional=not clear)
        if contradicted:
            return self._changing_shape(clear or unhidden, cluster.rectangle, outside, previous_theta)
        t, theta = self._partly_back(fit, previous_t, previous_theta)
        good = residual < self.good_residual_m and not stale
        self._frames_since_good = 0 if good else self._frames_since_good + 1
        # per frame: after frames that placed nothing (the proxy unsure), the change spans all of them
        frames = self._frames_unplaced
        self._motion, self._frames_unplaced = ((t - previous_t) / frames, (theta - previous_theta) / frames), 0
        self._pose = (t, theta)
        self._lean = self._leaning(seen, t, theta)
        centre = self._reported_centre()
        return ProxyEstimate(float(centre[0]), float(centre[1]), theta, quality=quality, fit_residual_m=residual,
                             occluded_fraction=occluded, frames_since_good_fit=self._frames_since_good)

    def _leaning(self, seen: np.ndarray, t: np.ndarray, theta: float) -> np.ndarray:
        """How far the centre of the footprint the robot knows lies from the model's centre, in the model's frame:
        the model's rectangle, placed at (``t``, ``theta``), grown to the outline ``seen`` (all of it, the robot's cut
        included) that lies beyond it by more than ``lean_tolerance_m`` (by that much less) and within
        ``lean_reach_m`` of the model's outline. The model is what the object showed standing; an object that leans
        under the hand shows its top beyond it, seen from above, and so does its true footprint, while what the robot
        hides is taken from the model (measured at `9edf935` on recorded pushes: a red bottle tipping 20 degrees under
        the overhead hand, the model alone 2.8 cm off its true footprint centre, then a 2.9 cm step when it fell).
        Zero for an object that keeps its shape: its outline lies on the model's."""
        if self.lean_reach_m <= 0.0:
            return np.zeros(2)
        local = (seen - t) @ _rotation(theta)
        near, _ = self._tree.query(local, distance_upper_bound=self.lean_reach_m)
        local = local[np.isfinite(near)]
        model = self._model[0]
        low, high = model.min(axis=0), model.max(axis=0)
        if not len(local):
            return np.zeros(2)
        growth = np.maximum(0.0, np.concatenate([low - local.min(axis=0), local.max(axis=0) - high])
                            - self.lean_tolerance_m)  # beyond the rectangle's low sides, then its high sides
        return (growth[2:] - growth[:2]) / 2.0

    def _reported_centre(self) -> np.ndarray:
        """The centre of the footprint the robot knows (`_leaning`) where the model is now."""
        t, theta = self._pose
        return t + _rotation(theta) @ self._lean

    def _changing_shape(self, clear: bool, rectangle, outside: float, heading_near: float) -> ProxyEstimate:
        """A frame on which the object is seen changing its shape (``outside`` of the visible outline outside the
        model) before it settles: seen whole (``clear``: the robot hides none of it), the estimate is the footprint
        seen, its ``rectangle`` (its long axis turned nearest ``heading_near``), as a capture would make it, with
        the model left where it was (measured at `caaefbc`: a teddy bear falling over once the hand left, held where
        it had been for 12 frames while it fell, up to 13 cm off; at `63d6632`, a teddy bear falling beside the
        fingertip, which hid none of it, held up to 4.2 cm off where its footprint seen was 0.5-1.7 cm off);
        otherwise the proxy is unsure (`ProxyUnsure`: the robot may hide part of the new shape)."""
        if not clear:
            raise ProxyUnsure(f"{outside:.0%} of the visible outline lies outside the model: the object is changing "
                              "its shape on the table (falling over?); the model is captured again once it settles")
        self._frames_since_good += 1
        return ProxyEstimate(float(rectangle.centre[0]), float(rectangle.centre[1]),
                             float(_axis_nearest(float(rectangle.angle_rad), heading_near)), quality=0.0,
                             occluded_fraction=0.0, frames_since_good_fit=self._frames_since_good)

    def _check_cut_capture(self, rectangle) -> None:
        """Refuses (`ProxyUnsure`) a capture from an outline the robot borders whose footprint, its ``rectangle``,
        has the model's area to within ``changed_area``. An object that fell over under the hand shows a footprint
        of another size (measured at `caaefbc`: a shampoo bottle lying down, twice its standing one). One that only
        leans under it keeps its size, and the outline the hand cuts misses what the hand hides: its centre lies off
        by that (measured at `caaefbc`: a teddy bear leaning under the fingertips, 98 % of its standing footprint's
        area seen, a capture 3.0 cm off its true footprint centre where the standing model's fit had been 1.0-1.3 cm
        off). The model is then kept until the object is seen clear of the robot or in a footprint of another
        size."""
        ratio = float(rectangle.length_m * rectangle.width_m) / max(self._area_m2, 1e-12)
        if abs(ratio - 1.0) <= self.changed_area:
            raise ProxyUnsure(f"the model no longer fits, but the footprint the robot borders has {ratio:.0%} of the "
                              "model's area: the object leans under the hand rather than having fallen, and its "
                              "outline there misses what the hand hides; the model is kept until it is seen clear")

    def _other_blobs(self, cluster) -> list[np.ndarray]:
        """The outlines of the blobs of ``cluster``'s footprint other than its boundary's (the one nearest it; the
        segmenter's is the largest), on the segmenter's raster (``footprint_cell_m``), those long enough for
        ``min_points`` outline samples: the clustering's tolerance joins pieces of an object that the raster
        keeps apart, so a cluster the arm lies across can show two (measured at `49f643b`: a small brush under
        the fingertip, seen in its middle and at its end, the two pieces of about the same size; its boundary
        went from one to the other between frames, and the model, registered to each in turn, turned and slid
        3.7 cm along the brush at rest)."""
        points = np.asarray(cluster.points, dtype=float)
        if len(points) < 3:
            return []
        blobs = concave_boundaries(points[:, :2], self.footprint_cell_m)
        own = np.mean(np.asarray(cluster.boundary, dtype=float), axis=0)
        del blobs[int(np.argmin([np.linalg.norm(blob.mean(axis=0) - own) for blob in blobs]))]
        return [blob for blob in blobs
                if np.sum(np.linalg.norm(blob - np.roll(blob, 1, axis=0), axis=1)) >= self.min_points * self.spacing_m]

    def _occlusion_edge(self, samples: np.ndarray, cluster) -> np.ndarray:
        """Which outline ``samples`` of ``cluster`` lie within ``occlusion_edge_m`` of its occlusion-edge points
        (`SegmentedCluster.occlusion_edge`: the robot in front hides what lies beyond them, so the outline there is
        where the view stops, not where the object does); none when the cluster has no such flags."""
        flags = cluster.occlusion_edge
        if self.occlusion_edge_m <= 0.0 or flags is None or not np.any(flags):
            return np.zeros(len(samples), dtype=bool)
        edge = cKDTree(np.asarray(cluster.points, dtype=float)[np.asarray(flags, dtype=bool), :2])
        distances, _ = edge.query(samples, distance_upper_bound=self.occlusion_edge_m)
        return np.isfinite(distances)

    def _stale(self, capturable: bool, stale: bool, rectangle) -> bool:
        """Counts a frame the model did not explain and whose outline may be captured (nothing of the robot
        bordered the object, or the object was seen outside its model); True when ``recapture_frames`` such frames
        came in a row whose outlines' rectangles agree in size to within ``settled_m`` (the object has settled into
        its new shape: not captured while still falling)."""
        if not (stale and capturable):
            self._stale_sizes.clear()
            return False
        self._stale_sizes.append((float(rectangle.length_m), float(rectangle.width_m)))
        sizes = np.array(self._stale_sizes)
        return len(sizes) == self.recapture_frames and bool(np.all(np.ptp(sizes, axis=0) <= self.settled_m))

    def _best_fit(self, visible: np.ndarray, rectangle,
                  seen: np.ndarray) -> tuple[_Fit | None, ProxyFailed | None, float]:
        """The registration from the last pose moved on by the last motion; when that is stale or held, the best
        of those from the other starts (module docstring) that is neither, else it still. A fit whose centre lies
        more than ``max_motion_m`` from the last one (outside the trust region) counts only when it is good (quality
        at least ``jump_quality``), sees at least ``jump_seen`` of the model's outline, is constrained along its jump
        and leaves at most ``jump_outside`` of ``seen`` (all the outline seen, the robot's cut included) outside the
        model. None, with the reason, when no start found enough outline points near the model's or, `ProxyUnsure`,
        no fit counts; and the least share of the visible outline outside the model (`_Fit.outside`) of the fits the
        trust region refused (0 if none)."""
        previous_t, previous_theta = self._pose
        refused: list[tuple[float, float]] = []  # how far the fits the trust region refused moved the model, and
        # how much of the visible outline they leave outside it

        def trusted(fit: _Fit | None) -> _Fit | None:
            if fit is None:
                return None
            motion = fit.t - previous_t
            moved = float(np.linalg.norm(motion))
            if moved <= self.max_motion_m or (fit.quality >= self.jump_quality
                                               and 1.0 - self._occluded(visible, fit) >= self.jump_seen
                                               and motion @ fit.information[:2, :2] @ motion
                                               >= self.jump_information * moved ** 2
                                               and self._outside(seen, fit) <= self.jump_outside):
                return fit
            refused.append((moved, fit.outside))
            return None

        fit = trusted(self._fit(visible, previous_t + self._motion[0], previous_theta + self._motion[1],
                                anchor=self._pose))
        if fit is None or fit.quality < self.stale_quality or fit.held:
            starts = [(previous_t, previous_theta + turn) for turn in (0.0, -0.2, 0.2, -0.4, 0.4)]
            starts.append((np.asarray(rectangle.centre, dtype=float),
                           _axis_nearest(float(rectangle.angle_rad), previous_theta)))
            rescues = [other for other in (trusted(self._fit(visible, t, theta)) for t, theta in starts)
                       if other is not None and other.quality >= self.stale_quality and not other.held]
            if fit is not None and fit.quality >= self.stale_quality:  # held: only a clearly better fit is
                rescues = [other for other in rescues if other.quality >= fit.quality + self.rescue_margin]
            fit = max(rescues, key=lambda other: other.quality) if rescues else fit
        if fit is not None:
            return fit, None, 0.0
        if not refused:
            return None, ProxyFailed(f"fewer than {self.min_points} outline points within {self.robust_m:g} m of the "
                                     "model's"), 0.0
        return None, ProxyUnsure(f"no good fit within {self.max_motion_m:g} m of the model's last pose (the nearest "
                                 f"moved it {min(moved for moved, _ in refused):.3f} m), and none farther explains "
                                 "enough of the model to be believed"), min(outside for _, outside in refused)

    def _outside(self, points: np.ndarray, fit: _Fit) -> float:
        """The share of outline ``points`` more than ``outside_m`` outside the model's outline placed by ``fit``."""
        local = (points - fit.t) @ _rotation(fit.theta)
        _, nearest = self._tree.query(local)
        return float(np.mean(self._beyond(local, nearest) > self.outside_m))

    def _beyond(self, local: np.ndarray, nearest: np.ndarray) -> np.ndarray:
        """How far points ``local`` (in the model's frame) lie outside the model's outline points ``nearest`` to
        them, along those points' outward normals (negative: inside)."""
        model_points, model_normals = self._model
        return np.einsum("ij,ij->i", local - model_points[nearest], model_normals[nearest])

    def _occluded(self, visible: np.ndarray, fit: _Fit) -> float:
        """The share of the model's outline, placed by ``fit``, with no ``visible`` outline point within 1 cm."""
        seen, _ = cKDTree((visible - fit.t) @ _rotation(fit.theta)).query(self._model[0], distance_upper_bound=0.01)
        return float(np.mean(~np.isfinite(seen)))

    def _fit(self, visible: np.ndarray, t: np.ndarray, theta: float,
             anchor: tuple[np.ndarray, float] | None = None) -> _Fit | None:
        """`_register` from (``t``, ``theta``) and how well the result fits; None when registration found too few
        points near the model."""
        registered = self._register(visible, t, theta, anchor)
        if registered is None:
            return None
        t, theta, held = registered
        rotation = _rotation(theta)
        local = (visible - t) @ rotation
        distances, nearest = self._tree.query(local)
        weights = self._tukey(distances)
        residual = float(np.sqrt(np.sum(weights * distances ** 2) / max(np.sum(weights), 1e-12)))
        beyond = self._beyond(local, nearest)
        world = self._model[0][nearest] @ rotation.T + t
        pivot = _weighted_mean(world, weights) if np.sum(weights) > 0.0 else t
        information = self._information(world, nearest, weights, rotation, pivot)
        return _Fit(t, theta, float(np.mean(distances < self.inlier_m)), residual,
                    float(np.mean(beyond > self.outside_m)), information, held, pivot)

    def _tukey(self, distances: np.ndarray) -> np.ndarray:
        """Tukey's biweight of ``distances`` at ``robust_m``: the pairs' weights in registration and its measures."""
        return np.clip(1.0 - (distances / self.robust_m) ** 2, 0.0, None) ** 2

    def _information(self, world: np.ndarray, nearest: np.ndarray, weights: np.ndarray, rotation: np.ndarray,
                     centre: np.ndarray) -> np.ndarray:
        """How well pairs with the model's outline points ``nearest`` (at ``world`` on the table, the model turned
        by ``rotation``, ``weights`` the pairs' Tukey weights, `_tukey`, ``centre`` their weighted centre) fix the
        model's pose: J^T W J / sum W, rows J = (n, (a x n') / r) for the pair's shape normal n (`_shape_normals`:
        the raster's staircase smoothed away), its normal n', the arm a from the centre and the model's RMS radius r
        (rad to m at the model's size), weights W. Along a unit direction u of (x, y, r theta)
        the value u^T I u is near 0 when nothing seen says where the model stops moving along u: a translation
        along the sides of a long object seen without its ends, a turn about a small piece of outline; a whole
        rectangle gives its short sides' share of the outline along its long axis."""
        total = float(np.sum(weights))
        if total <= 0.0:
            return np.zeros((3, 3))
        normals = self._shape_normals[nearest] @ rotation.T
        fine = self._model[1][nearest] @ rotation.T
        arm = world - centre
        rows = np.column_stack([normals, (arm[:, 0] * fine[:, 1] - arm[:, 1] * fine[:, 0])
                                / max(self._radius_m, 1e-6)])
        return (rows * weights[:, None]).T @ rows / max(total, self.information_floor * len(self._model[0]))

    def _register(self, visible: np.ndarray, t: np.ndarray, theta: float,
                  anchor: tuple[np.ndarray, float] | None = None) -> tuple[np.ndarray, float, bool] | None:
        """The model's pose that fits the ``visible`` outline, by point-to-line ICP from (``t``, ``theta``) (module
        docstring), and whether it was held (below) at the last step; None when fewer than ``min_points`` outline
        points lie within ``robust_m`` of the model's.

        Gauss-Newton steps until the pose moves less than 0.05 mm. Along what the visible outline does not
        constrain (`_remap`), each step goes to ``anchor`` instead (default the
        start; the last pose when starting from a prediction: an object moves only where something seen says it
        did): solution remapping (Zhang et al. 2016)."""
        anchor = (np.asarray(t, dtype=float), theta) if anchor is None else anchor
        scale = np.array([1.0, 1.0, max(self._radius_m, 1e-6)])
        model_points, model_normals = self._model
        held = False
        for _ in range(self.iterations):
            rotation = _rotation(theta)
            _, nearest = self._tree.query((visible - t) @ rotation)  # R^T (v - t), row-wise
            world = model_points[nearest] @ rotation.T + t
            normals = model_normals[nearest] @ rotation.T
            residuals = np.einsum("ij,ij->i", visible - world, normals)
            weights = self._tukey(residuals)
            if np.count_nonzero(weights) < self.min_points:
                return None
            pivot = _weighted_mean(world, weights)
            arm = world - pivot
            jacobian = np.column_stack([normals, normals[:, 1] * arm[:, 0] - normals[:, 0] * arm[:, 1]])
            weighted = jacobian * weights[:, None]
            step = np.linalg.solve(weighted.T @ jacobian + 1e-9 * np.eye(3), weighted.T @ residuals)
            remap, held = self._remap(self._information(world, nearest, weights, rotation, pivot))
            if np.any(remap):
                back = float(anchor[1] - theta)
                to_anchor = np.append(anchor[0] - pivot - _rotation(back) @ (t - pivot), back) * scale
                scaled = step * scale
                step = (scaled + remap @ (to_anchor - scaled)) / scale
            t = _rotation(step[2]) @ (t - pivot) + pivot + step[:2]
            theta += float(step[2])
            if np.linalg.norm(step[:2]) + 0.05 * abs(step[2]) < 5e-5:
                break
        return t, theta, held

    def _remap(self, information: np.ndarray, partial: bool = False) -> tuple[np.ndarray, bool]:
        """How much of a step goes to the anchor instead, along each direction of (x, y, r theta), from
        ``information`` (`_information`): a 3 x 3 matrix P (the step s becomes s + P (anchor - s)), and whether
        any direction is held at the anchor entirely. All of it along a translation under ``min_information`` and
        for the turn under ``min_turn_information`` (apart: a round object's lumpy outline fixes its turn less than
        its position, yet enough to follow it); none of either when its threshold is 0. ``partial``: also a share
        above them, falling linearly to none at ``full_information`` and ``full_turn_information``
        (`_partly_back`)."""

        def share(value: float, least: float, full: float) -> float:
            if least <= 0.0 or value >= max(least, full if partial else least):
                return 0.0
            return 1.0 if value < least else (full - value) / (full - least)

        values, directions = np.linalg.eigh(information[:2, :2])
        remap = np.zeros((3, 3))
        for value, direction in zip(values, directions.T):
            remap[:2, :2] += share(value, self.min_information, self.full_information) * np.outer(direction, direction)
        remap[2, 2] = share(information[2, 2], self.min_turn_information, self.full_turn_information)
        held = ((self.min_information > 0.0 and values[0] < self.min_information)
                or (self.min_turn_information > 0.0 and information[2, 2] < self.min_turn_information))
        return remap, bool(held)

    def _partly_back(self, fit: _Fit, previous_t: np.ndarray, previous_theta: float) -> tuple[np.ndarray, float]:
        """The pose of ``fit`` moved back toward the last one (``previous_t``, ``previous_theta``) by the shares of
        `_remap` (partial) of its information: turned back about the pairs' centre (`_Fit.pivot`), with the
        translation that best fits what is seen given that turn (through the information's coupling of turn and
        translation: a round object turned back about an off-centre handle stays on its circle), then translated
        back."""
        remap = self._remap(fit.information, partial=True)[0]
        turn = float(remap[2, 2] * (previous_theta - fit.theta))
        information = fit.information
        coupled = np.linalg.solve(information[:2, :2] + max(self.min_information, 1e-6) * np.eye(2),
                                  information[:2, 2]) * self._radius_m * turn
        t = _rotation(turn) @ (fit.t - fit.pivot) + fit.pivot - coupled
        return t + remap[:2, :2] @ (previous_t - t), fit.theta + turn

    def outline(self) -> np.ndarray | None:
        """The model's outline points (m, 2) on the table where it was last placed, in order; None before the first
        frame."""
        if self._model is None:
            return None
        t, theta = self._pose
        return self._model[0] @ _rotation(theta).T + t

    def follow(self, displacement_xy: np.ndarray) -> ProxyEstimate:
        """The model moved by the hand's ``displacement_xy`` (m) since the last frame, the object being hidden.

        Raises:
            ProxyFailed: no model yet (nothing was seen since the reset).
        """
        if self._pose is None:
            raise ProxyFailed("no model to move: the object was not seen since the reset")
        displacement = np.asarray(displacement_xy, dtype=float)
        t, theta = self._pose
        self._pose = (t + displacement, theta)
        self._motion, self._frames_unplaced = (displacement, 0.0), 0
        self._frames_since_good += 1
        centre = self._reported_centre()  # as it leaned when last seen
        return ProxyEstimate(float(centre[0]), float(centre[1]), theta, quality=0.0,
                             occluded_fraction=1.0, frames_since_good_fit=self._frames_since_good)
