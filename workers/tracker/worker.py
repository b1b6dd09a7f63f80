"""The tracker worker: follows one object through the segmenter's clusters with one or more perceptual proxies.

Subscribes: ``perception/clusters``, the arms' states (where each hand is at a frame's stamp, for proxies that
follow the hand that hides the object) and, when a proxy needs it, ``sensors/camera/color`` (matched to the
clusters by header stamp). Publishes ``perception/track`` once per frame and proxy (the ``proxy`` field tells them apart),
stamped with the frame's time, with the tracked cluster's footprint. Serves ``perception/track/reset``: forget the
object and take the next frame's largest cluster (the executor calls it at the start of each episode), tracking from
then on the proxies the request names (the behaviour's own: the others would cost every frame's work for nobody),
or the configured ones when it names none; an unknown name is refused (``bad_request``) and changes nothing. A frame the
segmenter could not segment, or one whose clusters are malformed, gives a not-detected state with the reason; the
worker goes on.
"""

from __future__ import annotations

import collections
import functools
import logging
import threading

import msgspec
import numpy as np

from bus.base import Bus
from bus.errors import ServiceError
from schemas.base import Header
from schemas.perception import TrackerResetReply
from schemas.topics import ARM_STATE, CAMERA_COLOR, PERCEPTION_CLUSTERS, PERCEPTION_TRACK, PERCEPTION_TRACK_RESET
from workers.segmenter.messages import cluster_from_message
from workers.tracker.proxies import make_proxy, proxy_names
from workers.tracker.tracker import SingleObjectTracker, TrackerConfig

log = logging.getLogger("pushlab.tracker")


def hands_at(kept_by_side, stamp_ns: int) -> np.ndarray | None:
    """(n, 2) each arm's hand position at ``stamp_ns``, from its states kept oldest first as (stamp ns, x, y) (one
    list per arm, in the arms' order): its latest state not after the stamp; None when no arm has one."""
    hands = []
    for kept in kept_by_side:
        before = [h for h in kept if h[0] <= stamp_ns]
        if before:
            hands.append(before[-1][1:])
    return np.array(hands) if hands else None


def clusters_of(message) -> tuple[list, str]:
    """A ``perception/clusters`` message's clusters and, when there are none to track, why: the segmenter's status
    and reason, or the message's malformed clusters (nothing of it is tracked then); an empty reason otherwise."""
    if message.status != "ok":
        return [], f"{message.status}: {message.reason}"
    try:
        return [cluster_from_message(c) for c in message.clusters], ""
    except ValueError as error:
        return [], f"malformed clusters: {error}"


class TrackerWorkerConfig(msgspec.Struct, kw_only=True):
    """The tracker worker.

    Attributes:
        proxies: Proxies to run when a reset names none, by registered name (all of them by default).
        max_jump_m: Largest apparent motion between consecutive frames.
        max_speed_mps: Largest motion speed during a gap in detections.
        color_frames_kept: Colour images kept while their clusters are computed.
        hand_states_kept: Hand positions kept per arm, to find each hand at a frame's stamp.
    """

    proxies: list[str] = msgspec.field(default_factory=proxy_names)
    max_jump_m: float = 0.05
    max_speed_mps: float = 0.5
    color_frames_kept: int = 8
    hand_states_kept: int = 64


class Tracker:
    """The tracker worker (see the module docstring)."""

    name = "tracker"

    def __init__(self, config: TrackerWorkerConfig | None = None) -> None:
        self.config = config or TrackerWorkerConfig()
        self._bus: Bus | None = None
        self._color_subscription = None
        self._settings = TrackerConfig(max_jump_m=self.config.max_jump_m, max_speed_mps=self.config.max_speed_mps)
        self._track(self.config.proxies)
        self._colors: dict[int, object] = {}
        self._hands: dict[str, collections.deque] = {}  # side -> (stamp ns, hand x, hand y), oldest first
        self._hands_lock = threading.Lock()
        self.done = threading.Event()  # never set: the worker serves until stopped
        self.exit_code = 0

    def _track(self, names: list[str]) -> None:
        """Tracks ``names`` (each from scratch), and only those.

        Raises:
            ValueError: a name no proxy is registered under.
        """
        trackers = {name: SingleObjectTracker(make_proxy(name), self._settings) for name in names}
        self.trackers = trackers  # one assignment: a frame being tracked meanwhile keeps the dict it started with
        self._subscribe_color()

    def _subscribe_color(self) -> None:
        """Subscribes to the colour image once a tracked proxy needs it (and keeps the subscription)."""
        if self._bus is not None and self._color_subscription is None and self._needs_color():
            self._color_subscription = self._bus.subscribe(CAMERA_COLOR, self._on_color)

    def attach(self, bus: Bus) -> None:
        """Subscribes to the clusters (and the colour image, while a proxy needs it) and serves the reset."""
        self._bus = bus
        self._subscribe_color()
        bus.subscribe(PERCEPTION_CLUSTERS, self._on_clusters)
        for side, key in ARM_STATE.items():
            bus.subscribe(key, functools.partial(self._on_arm_state, side))
        bus.serve(PERCEPTION_TRACK_RESET, self._reset)

    def _on_arm_state(self, side: str, state) -> None:
        with self._hands_lock:
            kept = self._hands.setdefault(side, collections.deque(maxlen=self.config.hand_states_kept))
            kept.append((state.header.stamp_ns, state.hand.position.x, state.hand.position.y))

    def _hands_at(self, stamp_ns: int) -> np.ndarray | None:
        with self._hands_lock:
            kept_by_side = [list(self._hands[side]) for side in sorted(self._hands)]
        return hands_at(kept_by_side, stamp_ns)

    def _reset(self, request) -> TrackerResetReply:
        try:
            self._track(list(request.proxies) or self.config.proxies)
        except ValueError as error:
            raise ServiceError("bad_request", str(error)) from None
        return TrackerResetReply(proxies=list(self.trackers))

    def _needs_color(self) -> bool:
        return any(t.proxy.needs_color for t in self.trackers.values())

    def _on_color(self, image) -> None:
        if not self._needs_color():
            self._colors.clear()
            return
        self._colors[image.header.stamp_ns] = image
        while len(self._colors) > self.config.color_frames_kept:
            del self._colors[min(self._colors)]

    def _on_clusters(self, message) -> None:
        stamp = message.header.stamp_ns
        clusters, failure = clusters_of(message)
        trackers = self.trackers
        color = None
        if stamp in self._colors and any(t.proxy.needs_color for t in trackers.values()):
            try:
                color = self._colors.pop(stamp).to_array()
            except ValueError as error:
                log.warning("tracker: colour image at %d ns unreadable: %s", stamp, error)
        hands = self._hands_at(stamp)
        for tracker in trackers.values():
            track = tracker.update(stamp, clusters, color if tracker.proxy.needs_color else None, failure, hands)
            track.header = Header(stamp_ns=stamp, frame_id=message.header.frame_id)
            if track.detected:  # the frame's own id of the chosen cluster
                track.cluster_id = message.clusters[track.cluster_id].cluster_id
            self._bus.publish(PERCEPTION_TRACK, track)

    def close(self) -> None:
        """Nothing to release: the bus owns the subscriptions."""
