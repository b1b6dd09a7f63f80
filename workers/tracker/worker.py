"""The tracker worker: follows one object through the segmenter's clusters with one or more perceptual proxies.

Subscribes: ``perception/clusters`` and, when a proxy needs it, ``sensors/camera/color`` (matched to the clusters
by header stamp). Publishes ``perception/track`` once per frame and proxy (the ``proxy`` field tells them apart),
stamped with the frame's time, with the tracked cluster's footprint. Serves ``perception/track/reset``: forget the
object and take the next frame's largest cluster (the executor calls it at the start of each episode). A frame the
segmenter could not segment, or one whose clusters are malformed, gives a not-detected state with the reason; the
worker goes on.
"""

from __future__ import annotations

import logging
import threading

import msgspec

from bus.base import Bus
from schemas.base import Header
from schemas.perception import TrackerResetReply
from schemas.topics import CAMERA_COLOR, PERCEPTION_CLUSTERS, PERCEPTION_TRACK, PERCEPTION_TRACK_RESET
from workers.segmenter.messages import cluster_from_message
from workers.tracker.proxies import make_proxy, proxy_names
from workers.tracker.tracker import SingleObjectTracker, TrackerConfig

log = logging.getLogger("pushlab.tracker")


class TrackerWorkerConfig(msgspec.Struct, kw_only=True):
    """The tracker worker.

    Attributes:
        proxies: Proxies to run, by registered name (all of them by default).
        max_jump_m: Largest apparent motion between consecutive frames.
        max_speed_mps: Largest motion speed during a gap in detections.
        color_frames_kept: Colour images kept while their clusters are computed.
    """

    proxies: list[str] = msgspec.field(default_factory=proxy_names)
    max_jump_m: float = 0.05
    max_speed_mps: float = 0.5
    color_frames_kept: int = 8


class Tracker:
    """The tracker worker (see the module docstring)."""

    name = "tracker"

    def __init__(self, config: TrackerWorkerConfig | None = None) -> None:
        self.config = config or TrackerWorkerConfig()
        settings = TrackerConfig(max_jump_m=self.config.max_jump_m, max_speed_mps=self.config.max_speed_mps)
        self.trackers = {name: SingleObjectTracker(make_proxy(name), settings) for name in self.config.proxies}
        self._needs_color = any(t.proxy.needs_color for t in self.trackers.values())
        self._colors: dict[int, object] = {}
        self._bus: Bus | None = None
        self.done = threading.Event()  # never set: the worker serves until stopped
        self.exit_code = 0

    def attach(self, bus: Bus) -> None:
        """Subscribes to the clusters (and the colour image) and serves the reset."""
        self._bus = bus
        if self._needs_color:
            bus.subscribe(CAMERA_COLOR, self._on_color)
        bus.subscribe(PERCEPTION_CLUSTERS, self._on_clusters)
        bus.serve(PERCEPTION_TRACK_RESET, self._reset)

    def _reset(self, request) -> TrackerResetReply:
        for tracker in self.trackers.values():
            tracker.reset()
        return TrackerResetReply(proxies=list(self.trackers))

    def _on_color(self, image) -> None:
        self._colors[image.header.stamp_ns] = image
        while len(self._colors) > self.config.color_frames_kept:
            del self._colors[min(self._colors)]

    def _on_clusters(self, message) -> None:
        stamp = message.header.stamp_ns
        failure = "" if message.status == "ok" else f"{message.status}: {message.reason}"
        clusters = []
        if not failure:
            try:
                clusters = [cluster_from_message(c) for c in message.clusters]
            except ValueError as error:
                failure = f"malformed clusters: {error}"
        color = None
        if self._needs_color and stamp in self._colors:
            try:
                color = self._colors.pop(stamp).to_array()
            except ValueError as error:
                log.warning("tracker: colour image at %d ns unreadable: %s", stamp, error)
        for tracker in self.trackers.values():
            track = tracker.update(stamp, clusters, color if tracker.proxy.needs_color else None, failure)
            track.header = Header(stamp_ns=stamp, frame_id=message.header.frame_id)
            if track.detected:  # the frame's own id of the chosen cluster
                track.cluster_id = message.clusters[track.cluster_id].cluster_id
            self._bus.publish(PERCEPTION_TRACK, track)

    def close(self) -> None:
        """Nothing to release: the bus owns the subscriptions."""
