"""The singulation planner worker: serves ``planning/singulate`` by running `planner.SingulationPlanner` over the bus.

Subscribes: ``sensors/camera/color``, ``sensors/camera/depth`` and ``perception/clusters`` (the segmenter's, which
carry each cluster's points and the pixels they came from, so the camera's calibration is not needed again); never
``truth/``. A run:

1. holds both arms still (lockstep ticks, `workers.arm.driver.ArmDriver`) for ``settle_ticks``, then until the
   simulator renders a camera frame (at most ``frame_wait_ticks``; the sim clock names the frame,
   `schemas.meta.Clock.camera_stamp_ns`), then, with the arms held and no tick stepped, waits up to
   ``frame_wait_s`` of wall time for that frame's clusters, colour and depth, and gives them to the planner. So
   the frame the planner sees depends on the simulation only, never on how fast the segmenter is. A frame the
   segmenter could not segment, or a malformed one (clusters' arrays that do not decode, colour, depth and the
   clusters' source image of different sizes), is skipped for the next rendered frame;
2. stops when the method believes every cluster singulated (``singulated``: at once for an empty table), when
   ``max_pushes`` pushes were made (``budget``) or when no cluster left unsingulated can be pushed (``no_push``);
3. otherwise tries the method's candidates, best first (at most ``candidate_tries``), each with its behaviour and
   arms in turn (`behaviours.behaviour_choices`), asking the executor's ``planning/push_request``; a cluster none
   of whose candidates any arm reaches is left out for this step (reported as out of reach); then back to 1.

Every step publishes ``planning/singulation`` (`schemas.planning.SingulationState`) and its Foxglove markers on
``planning/singulation/scene``. A request with an unknown method or bins below 1 gets ``bad_request``, one while a
run is under way ``busy``.
"""

from __future__ import annotations

import logging
import threading

import msgspec
import numpy as np

from bus.base import Bus
from bus.errors import QueryError, ServiceError
from schemas.perception import Clusters
from schemas.planning import PushRequest, PushResult, SingulateRequest, SingulateResult
from schemas.topics import (CAMERA_COLOR, CAMERA_DEPTH, CLOCK, PERCEPTION_CLUSTERS, PLANNING_PUSH_REQUEST,
                            PLANNING_SINGULATE, PLANNING_SINGULATION, PLANNING_SINGULATION_SCENE)
from workers.arm.driver import ArmDriver
from workers.segmenter.messages import cluster_from_message
from workers.singulation.behaviours import behaviour_choices
from workers.singulation.markers import singulation_markers
from workers.singulation.methods import make_method
from workers.singulation.planner import Frame, FrameCluster, PendingPush, PlannerConfig, SingulationPlanner
from workers.singulation.push_vectors import Region

log = logging.getLogger("pushlab.singulation")

class SingulationConfig(msgspec.Struct, kw_only=True):
    """The singulation planner worker.

    Attributes:
        settle_ticks: Ticks held after a push before looking (the objects come to rest).
        clearance_m: A push's hand comes to its start this far above the tallest cluster's top.
        frame_wait_ticks: Ticks held at most for the simulator to render a camera frame.
        frame_wait_s: Wall time to wait for a rendered frame's clusters, colour and depth (the segmenter's first
            frame is the slowest).
        candidate_tries: Candidates tried per step while no arm reaches them (the original's ``push_guess_limit``).
        push_speed_mps: The hand's speed along a push.
        push_timeout_s: Wall time one push may take.
        workspace: (x_min, x_max, y_min, y_max) where pushes may start and end, metres.
        table_margin_m: Pushes ending closer than this to the table's edge count as off the table.
    """

    settle_ticks: int = 15
    clearance_m: float = 0.06
    frame_wait_ticks: int = 60
    frame_wait_s: float = 60.0
    candidate_tries: int = 16
    push_speed_mps: float = 0.05
    push_timeout_s: float = 900.0
    workspace: tuple[float, float, float, float] = (0.45, 0.75, -0.30, 0.30)
    table_margin_m: float = 0.03


class SingulationPlannerWorker:
    """The singulation planner worker (see the module docstring)."""

    name = "singulation"

    def __init__(self, config: SingulationConfig | None = None) -> None:
        self.config = config or SingulationConfig()
        self.done = threading.Event()
        self.exit_code = 0
        self._bus: Bus | None = None
        self._arm: ArmDriver | None = None
        self._images: dict[str, dict[int, np.ndarray]] = {"colour": {}, "depth": {}}
        self._clusters: Clusters | None = None
        self._camera_stamps: dict[int, int | None] = {}  # tick stamp -> the newest camera frame's stamp then
        self._runs = 0
        self._busy = threading.Lock()
        self._lock = threading.Condition()  # notified when an image, clusters or a clock arrive

    def attach(self, bus: Bus) -> None:
        """Subscribes to the sim clock, the camera and the clusters, and serves ``planning/singulate``."""
        self._bus = bus
        self._arm = ArmDriver(bus)
        bus.subscribe(CLOCK, self._on_clock)
        bus.subscribe(CAMERA_COLOR, lambda image: self._on_image("colour", image.header.stamp_ns, image))
        bus.subscribe(CAMERA_DEPTH, lambda image: self._on_image("depth", image.header.stamp_ns, image))
        bus.subscribe(PERCEPTION_CLUSTERS, self.on_perception_clusters)
        bus.serve(PLANNING_SINGULATE, self._serve)

    def _on_clock(self, clock) -> None:
        with self._lock:
            if self._camera_stamps and clock.header.stamp_ns < max(self._camera_stamps):
                self._camera_stamps.clear()  # sim time went back: the simulator was reset
            self._camera_stamps[clock.header.stamp_ns] = clock.camera_stamp_ns
            while len(self._camera_stamps) > 64:
                del self._camera_stamps[min(self._camera_stamps)]
            self._lock.notify_all()

    def _on_image(self, kind: str, stamp_ns: int, image) -> None:
        with self._lock:
            frames = self._images[kind]
            frames[stamp_ns] = image
            while len(frames) > 4:
                del frames[min(frames)]
            self._lock.notify_all()

    def on_perception_clusters(self, clusters: Clusters) -> None:
        with self._lock:
            self._clusters = clusters
            self._lock.notify_all()

    def _camera_stamp(self, tick_stamp_ns: int) -> tuple[bool, int | None]:
        """Whether the sim clock of the tick of ``tick_stamp_ns`` came within ``frame_wait_s``, and the newest camera
        frame's stamp it names (None: no frame rendered yet, or no camera)."""
        with self._lock:
            came = self._lock.wait_for(lambda: tick_stamp_ns in self._camera_stamps, self.config.frame_wait_s)
            return came, self._camera_stamps.get(tick_stamp_ns)

    def _segmented(self, camera_ns: int) -> tuple[Clusters, object, object] | None:
        """The clusters, colour and depth of the frame of ``camera_ns`` (or a later one), waited for up to
        ``frame_wait_s``; None if they did not all come."""
        def arrived() -> bool:
            clusters = self._clusters
            return clusters is not None and clusters.header.stamp_ns >= camera_ns and all(
                clusters.header.stamp_ns in images for images in self._images.values())

        with self._lock:
            if not self._lock.wait_for(arrived, self.config.frame_wait_s):
                return None
            clusters = self._clusters
            stamp = clusters.header.stamp_ns
            return clusters, self._images["colour"][stamp], self._images["depth"][stamp]

    def _frame(self, clusters: Clusters, colour, depth) -> Frame | None:
        """The planner's frame of a segmented frame, or None (logged) if it cannot be used."""
        stamp = clusters.header.stamp_ns
        if clusters.status != "ok":
            log.warning("singulation: frame at %d ns skipped: the segmenter reports %s (%s)", stamp, clusters.status,
                        clusters.reason)
            return None
        polygon = clusters.table.polygon
        margin = self.config.table_margin_m
        table = Region(min(p.x for p in polygon) + margin, max(p.x for p in polygon) - margin,
                       min(p.y for p in polygon) + margin, max(p.y for p in polygon) - margin) if polygon else \
            Region(-np.inf, np.inf, -np.inf, np.inf)
        members = []
        try:
            for message in clusters.clusters:
                cluster = cluster_from_message(message)
                members.append(FrameCluster(cluster.points, cluster.pixels, cluster.boundary, cluster.height_m))
            frame = Frame(members, colour.to_array(), depth.metres(), table, stamp)
        except ValueError as error:  # a malformed frame: the next one is waited for
            log.warning("singulation: frame at %d ns skipped: %s", stamp, error)
            return None
        shapes = {frame.colour.shape[:2], frame.depth_m.shape}
        if clusters.image_width:  # the clusters' pixels refer to their source image
            shapes.add((clusters.image_height, clusters.image_width))
        if len(shapes) > 1:
            log.warning("singulation: frame at %d ns skipped: its colour, depth and clusters' images differ in size "
                        "(%s)", stamp, sorted(shapes))
            return None
        return frame

    def _look(self, after_ns: int) -> Frame | None:
        """Holds the arms, then gives the first usable frame rendered after them (see the module docstring, 1);
        None if none is rendered within ``frame_wait_ticks`` or its perception does not come."""
        for _ in range(self.config.settle_ticks):
            after_ns = max(after_ns, self._arm.step()["r"].header.stamp_ns)
        for _ in range(self.config.frame_wait_ticks):
            clocked, camera_ns = self._camera_stamp(self._arm.step()["r"].header.stamp_ns)
            if not clocked:
                log.warning("singulation: no sim clock for a tick within %g s (is the simulator publishing %s?)",
                            self.config.frame_wait_s, CLOCK.path)
                return None
            if camera_ns is None or camera_ns <= after_ns:
                continue
            segmented = self._segmented(camera_ns)
            if segmented is None:
                log.warning("singulation: no clusters, colour and depth of the frame at %d ns within %g s",
                            camera_ns, self.config.frame_wait_s)
                return None
            frame = self._frame(*segmented)
            if frame is not None:
                return frame
            after_ns = segmented[0].header.stamp_ns  # skipped: the next rendered frame
        return None

    def _serve(self, request: SingulateRequest) -> SingulateResult:
        try:
            method = make_method(request.method, bins=request.bins, fixed_pushes=request.fixed_pushes)
            if request.bins < 1 or request.max_pushes < 0:
                raise ValueError("bins must be at least 1 and max_pushes not negative")
        except ValueError as error:
            raise ServiceError("bad_request", str(error)) from None
        if not self._busy.acquire(blocking=False):
            raise ServiceError("busy", "a singulation run is already under way")
        try:
            self._runs += 1
            return self._run(request, method, request.episode_id or f"singulate/{self._runs}")
        finally:
            self._busy.release()

    def _publish(self, planner: SingulationPlanner, episode_id: str, method: str, **fields) -> None:
        state = planner.state(episode_id, method, **fields)
        self._bus.publish(PLANNING_SINGULATION, state)
        table_height = 0.72
        with self._lock:
            if self._clusters is not None:
                table_height = self._clusters.table.height_m
        self._bus.publish(PLANNING_SINGULATION_SCENE, singulation_markers(state, table_height))

    def _run(self, request: SingulateRequest, method, episode_id: str) -> SingulateResult:
        config = self.config
        x_min, x_max, y_min, y_max = config.workspace
        planner = SingulationPlanner(method, request.bins, PlannerConfig(workspace=Region(x_min, x_max, y_min, y_max)),
                                     request.seed)
        name = request.method if request.method != "guided" else f"guided({request.bins})"
        frame = self._look(-1)
        if frame is None:
            return SingulateResult(reason="no_frame")
        planner.observe(frame)
        attempts, outcomes, executed_outcomes, last_push, unreachable = 0, [], [], "", set()
        while True:
            if planner.finished():
                reason = "singulated"
                break
            if planner.pushes >= request.max_pushes:
                reason = "budget"
                break
            executed, unreachable, tries = self._next_push(request, planner, episode_id, name, last_push, attempts)
            attempts += tries
            if executed is None:  # every cluster left unsingulated is out of reach
                reason = "no_push"
                unreachable = {t.track_id for t in planner.view.tracks} - planner.singulated()
                break
            chosen, result = executed
            last_push = result.outcome
            executed_outcomes.append(result.outcome)
            planner.pushed(chosen.push, chosen.behaviour, chosen.arm)
            frame = self._look(result.end_stamp_ns)
            if frame is None:
                reason = "no_frame"
                break
            outcome = planner.observe(frame)
            outcomes.append(outcome.kind if outcome else "")
        self._publish(planner, episode_id, name, done=True, reason=reason, last_push=last_push,
                      unreachable=unreachable)
        final = planner.state(episode_id, name, unreachable=unreachable)
        return SingulateResult(reason=reason, pushes=planner.pushes, attempts=attempts, clusters=final.clusters,
                               unreachable=sorted(unreachable), outcomes=outcomes, executed=executed_outcomes)

    def _next_push(self, request: SingulateRequest, planner: SingulationPlanner, episode_id: str, name: str,
                   last_push: str, attempts: int) -> tuple[tuple[PendingPush, PushResult] | None, set[int], int]:
        """Tries the method's candidates (see the module docstring, 3): (the push carried out and its result, or
        None; the clusters no arm reached; the pushes asked of the executor)."""
        unreachable, tries = set(), 0
        while True:
            candidates = planner.candidates(unreachable)
            if not candidates:
                return None, unreachable, tries
            for push in candidates[:self.config.candidate_tries]:
                for behaviour, arm in behaviour_choices(push):
                    chosen = PendingPush(push, behaviour, arm)
                    self._publish(planner, episode_id, name, chosen=chosen, last_push=last_push,
                                  unreachable=unreachable)
                    result = self._push(request, planner, chosen, episode_id, attempts + tries)
                    tries += 1
                    if result.outcome != "unreachable":
                        return (chosen, result), unreachable, tries
            unreachable.add(candidates[0].cluster)

    def _push(self, request: SingulateRequest, planner: SingulationPlanner, chosen: PendingPush, episode_id: str,
              attempt: int) -> PushResult:
        push = chosen.push
        labels = {**request.labels, "method": request.method, "bins": str(request.bins), "step": str(planner.pushes),
                  "seed": str(request.seed), "track_id": str(push.cluster)}
        push_request = PushRequest(start_x_m=float(push.start_xy[0]), start_y_m=float(push.start_xy[1]),
                                   heading_rad=float(push.heading_rad), length_m=float(push.length_m),
                                   behaviour=chosen.behaviour, arm=chosen.arm,
                                   object_height_m=planner.height_of(push.cluster), width_m=float(push.width_m),
                                   clearance_height_m=planner.tallest_m() + self.config.clearance_m,
                                   speed_mps=self.config.push_speed_mps,
                                   episode_id=f"{episode_id}/push/{attempt}", labels=labels)
        try:
            return self._bus.query(PLANNING_PUSH_REQUEST, push_request, timeout_s=self.config.push_timeout_s)
        except QueryError as error:
            raise ServiceError("push_failed", f"the executor did not carry out the push: {error}") from None

    def close(self) -> None:
        """Nothing to release: the bus owns the subscriptions and the service."""


__all__ = ["SingulationConfig", "SingulationPlannerWorker"]
