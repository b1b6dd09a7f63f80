"""Single-object tracking (ch. 3.3): which cluster is the object, and its state through a perceptual proxy.

At start (or after `reset`) the object is the largest cluster, as in the thesis. Afterwards it is the cluster
whose centroid is nearest the last detection's, if that is within ``max_jump_m`` plus ``max_speed_mps`` times the
sim time since then; otherwise there is no detection this frame, and the state holds rather than jumping (onto an
arm remnant, another object, or noise). Clusters the segmenter marked as next to the robot by more than
``robot_adjacent_limit`` are never chosen.

Fragments, for a proxy that keeps a model of the object (`proxies.merges_fragments`): an arm across the object
splits it into several clusters, and the nearest one alone is part of what is seen (measured in the recorded
compare-controllers run: a fifth of the food box's frames showed it as two or more clusters). When the tracked
cluster borders the robot, the other clusters that border it too and whose centroids lie inside the model's
outline where the proxy last placed it, or within ``fragment_margin_m`` of it, go to the proxy with the tracked
one (parts the arm splits border the arm; a cluster seen clear of the robot is whole). When no cluster is near the
last detection, the largest of those inside the outline is the tracked one (a long brush whose seen end the hand
has just covered, while its other end shows).

Orientation: a proxy's theta comes with its period (pi for an axis). Each new theta is the representative
theta + k period nearest the previous one, so theta is unwrapped over time and an axis never flips by 180 degrees.
Velocities are differences over sim time between detections. The occluded fraction is the share of the first
detection's footprint area missing now.

A frame without the object (no cluster, none near the last state, or the proxy could not fit) holds the last
state, except for a proxy that follows the hand (`proxies.follows_hand`): when a hand is within
``follow_reach_m`` of the last state, the object is taken as hidden by it, and the proxy's model moves with that
hand's displacement since the previous frame if the hand was within reach then too and moved toward the object (a
hand pushes and never pulls; ``hidden_by_hand``; still not detected, so never a success). A proxy that sees the
object but cannot tell where it went (`proxies.ProxyUnsure`) is held, never carried.

Each frame gives a `TrackedObject` without its header (the worker stamps it): the `ObjectState`, and the chosen
cluster's footprint with its index in the frame's cluster list as ``cluster_id``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from schemas.perception import ObjectState, TrackedObject
from workers.segmenter.footprint import polygon_area
from workers.segmenter.messages import footprint_message
from workers.segmenter.cluster import SegmentedCluster
from workers.tracker.proxies import Proxy, ProxyFailed, ProxyInput, ProxyUnsure, follows_hand, merges_fragments


@dataclass(frozen=True)
class TrackerConfig:
    """Association limits.

    Attributes:
        max_jump_m: How far the object may seem to move between consecutive frames.
        max_speed_mps: How fast it may move during a gap in detections.
        robot_adjacent_limit: Clusters this close to the self-mask (share of pixels) are never the object.
        follow_reach_m: A hand this close (tool frame to the last state, on the table) hides the object it
            cannot see, for proxies that follow the hand.
        fragment_margin_m: A cluster whose centroid is this close outside the model's outline is still a part of
            the object, for proxies that merge fragments.
    """

    max_jump_m: float = 0.05
    max_speed_mps: float = 0.5
    robot_adjacent_limit: float = 0.8
    follow_reach_m: float = 0.15
    fragment_margin_m: float = 0.01


class SingleObjectTracker:
    """Tracks one object through ``proxy`` (see the module docstring)."""

    def __init__(self, proxy: Proxy, config: TrackerConfig = TrackerConfig()) -> None:
        self.proxy, self.config = proxy, config
        self.reset()

    def reset(self) -> None:
        """Forgets the object: the next frame's largest cluster is taken."""
        self.proxy.reset()
        self.last: ObjectState | None = None
        self._last_centroid: np.ndarray | None = None
        self._last_stamp_ns: int | None = None
        self._initial_area: float | None = None
        self._misses = 0  # frames without a detection since the last one
        self._hands: np.ndarray | None = None  # the hands' table positions at the previous frame

    def _missing(self, reason: str, hands: np.ndarray | None = None, stamp_ns: int | None = None) -> TrackedObject:
        last = self.last
        if last is None:
            return TrackedObject(proxy=self.proxy.name, detected=False, reason=reason)
        self._misses += 1
        if hands is not None and follows_hand(self.proxy):
            followed = self._follow(hands, stamp_ns)
            if followed is not None:
                return followed
        held = ObjectState(x_m=last.x_m, y_m=last.y_m, theta_rad=last.theta_rad,
                           theta_dot_radps=None if last.theta_rad is None else 0.0,
                           occluded_fraction=last.occluded_fraction, fit_residual_m=last.fit_residual_m,
                           frames_since_good_fit=last.frames_since_good_fit + self._misses)
        return TrackedObject(proxy=self.proxy.name, detected=False, reason=reason, object=held)

    def _follow(self, hands: np.ndarray, stamp_ns: int) -> TrackedObject | None:
        """The last state carried with the nearest hand, when one is within reach: by its displacement since the
        previous frame when it was within reach then too and moved toward the object (pushing), else not at all (it
        has just come over the object: a hand arriving from afar does not carry what it covers; a hand that moves
        away from it, leaving after a push, pulls nothing)."""
        last, previous = self.last, self._hands
        if not len(hands):
            return None
        distances = np.linalg.norm(hands - [last.x_m, last.y_m], axis=1)
        nearest = int(np.argmin(distances))
        if distances[nearest] > self.config.follow_reach_m:
            return None
        displacement = np.zeros(2)
        if previous is not None and previous.shape == hands.shape and \
                np.linalg.norm(previous[nearest] - [last.x_m, last.y_m]) <= self.config.follow_reach_m:
            moved = hands[nearest] - previous[nearest]
            if np.dot(moved, [last.x_m - previous[nearest][0], last.y_m - previous[nearest][1]]) > 0:
                displacement = moved
        try:
            estimate = self.proxy.follow(displacement)
        except ProxyFailed:
            return None
        dt = (stamp_ns - self._last_stamp_ns) * 1e-9 if self._last_stamp_ns is not None else 0.0
        state = ObjectState(x_m=estimate.x_m, y_m=estimate.y_m, theta_rad=last.theta_rad,
                            x_dot_mps=displacement[0] / dt if dt > 0 else 0.0,
                            y_dot_mps=displacement[1] / dt if dt > 0 else 0.0,
                            theta_dot_radps=None if last.theta_rad is None else 0.0,
                            fit_quality=estimate.quality, occluded_fraction=estimate.occluded_fraction,
                            frames_since_good_fit=estimate.frames_since_good_fit)
        self.last, self._last_stamp_ns = state, stamp_ns
        self._last_centroid = self._last_centroid + np.append(displacement, 0.0)
        return TrackedObject(proxy=self.proxy.name, detected=False, hidden_by_hand=True, object=state,
                             reason=f"hidden by the hand {distances[nearest]:.3f} m from it: moved with it")

    def _on_model(self, candidates: list[tuple[int, SegmentedCluster]]) -> list[tuple[int, SegmentedCluster]]:
        """The candidates whose centroids lie inside the proxy's model outline, or within ``fragment_margin_m`` of
        it (none for a proxy that does not merge fragments, or has no model yet)."""
        outline = self.proxy.outline() if merges_fragments(self.proxy) else None
        if outline is None or len(outline) < 3:
            return []
        contour = np.asarray(outline, dtype=np.float32).reshape(-1, 1, 2)
        return [(i, c) for i, c in candidates
                if cv2.pointPolygonTest(contour, (float(c.centroid[0]), float(c.centroid[1])), True)
                >= -self.config.fragment_margin_m]

    def update(self, stamp_ns: int, clusters: list[SegmentedCluster], color: np.ndarray | None = None,
               segmentation_reason: str = "", hands: np.ndarray | None = None) -> TrackedObject:
        """The track at sim time ``stamp_ns`` from this frame's clusters (``segmentation_reason``: why the frame
        has none, when segmentation failed; ``hands``: (n, 2) the hands' table positions at this frame, for
        proxies that follow the hand); ``cluster_id`` is the chosen cluster's index in ``clusters``."""
        hands = None if hands is None else np.asarray(hands, dtype=float).reshape(-1, 2)
        try:
            return self._update(stamp_ns, clusters, color, segmentation_reason, hands)
        finally:
            self._hands = hands

    def _update(self, stamp_ns: int, clusters: list[SegmentedCluster], color: np.ndarray | None,
                segmentation_reason: str, hands: np.ndarray | None) -> TrackedObject:
        if segmentation_reason:
            return self._missing(f"segmentation failed: {segmentation_reason}")
        candidates = [(i, c) for i, c in enumerate(clusters)
                      if c.robot_adjacent_fraction < self.config.robot_adjacent_limit]
        if not candidates:
            return self._missing("no clusters", hands, stamp_ns)
        on_model = self._on_model(candidates)
        if self._last_centroid is None:
            index, cluster = max(candidates, key=lambda ic: ic[1].point_count)
        else:
            distances = [float(np.linalg.norm(c.centroid[:2] - self._last_centroid[:2])) for _, c in candidates]
            nearest = int(np.argmin(distances))
            gap_s = (stamp_ns - self._last_stamp_ns) * 1e-9
            limit = self.config.max_jump_m + self.config.max_speed_mps * max(gap_s - 0.04, 0.0)
            if distances[nearest] <= limit:
                index, cluster = candidates[nearest]
            elif on_model:
                index, cluster = max(on_model, key=lambda ic: ic[1].point_count)
            else:
                return self._missing(f"no cluster near the last state (nearest {distances[nearest]:.3f} m away, "
                                     f"limit {limit:.3f} m)", hands, stamp_ns)
        fragments = [c for i, c in on_model if i != index and c.robot_adjacent_fraction > 0.0] \
            if cluster.robot_adjacent_fraction > 0.0 else []
        try:
            estimate = self.proxy.estimate(ProxyInput(cluster, color, fragments))
        except ProxyFailed as failure:  # a proxy unsure of a seen object is not followed with a hand: it is held
            return self._missing(f"proxy failed: {failure}", None if isinstance(failure, ProxyUnsure) else hands,
                                 stamp_ns)
        state = ObjectState(x_m=estimate.x_m, y_m=estimate.y_m, theta_rad=estimate.theta_rad,
                            fit_quality=estimate.quality, fit_residual_m=estimate.fit_residual_m,
                            frames_since_good_fit=estimate.frames_since_good_fit)
        last = self.last
        if last is not None and estimate.theta_rad is not None and last.theta_rad is not None:
            period = estimate.period_rad
            state.theta_rad = estimate.theta_rad + period * round((last.theta_rad - estimate.theta_rad) / period)
        if last is not None and self._last_stamp_ns is not None and stamp_ns > self._last_stamp_ns:
            dt = (stamp_ns - self._last_stamp_ns) * 1e-9
            state.x_dot_mps = (state.x_m - last.x_m) / dt
            state.y_dot_mps = (state.y_m - last.y_m) / dt
            if state.theta_rad is not None and last.theta_rad is not None:
                state.theta_dot_radps = (state.theta_rad - last.theta_rad) / dt
        elif state.theta_rad is not None:
            state.theta_dot_radps = 0.0
        area = polygon_area(cluster.boundary)
        if self._initial_area is None:
            self._initial_area = area
        if estimate.occluded_fraction is not None:
            state.occluded_fraction = estimate.occluded_fraction
        elif self._initial_area:
            state.occluded_fraction = float(np.clip(1.0 - area / self._initial_area, 0.0, 1.0))
        self.last, self._last_centroid, self._last_stamp_ns = state, cluster.centroid.copy(), stamp_ns
        self._misses = 0
        return TrackedObject(proxy=self.proxy.name, detected=True, object=state, point_count=cluster.point_count,
                             cluster_id=index, footprint=footprint_message(cluster))

