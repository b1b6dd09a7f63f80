"""The behaviour executor worker: serves ``control/behaviour`` by running `behaviour.run_behaviour` over the bus.

It provides the behaviour's two ports over the bus: the arm (`workers.arm.driver.ArmDriver`: lockstep commands on
``sim/arm/<side>/cmd``, states from ``sim/arm/<side>/state``) and perception (`BusPerception`: the tracker's reset
service and ``perception/track``, the frame timing from ``sim/clock``), and the ``learned`` contact rule's scores
(`BusContactScorer`: the contact learner's ``learn/contact/score``). Every behaviour is an episode: its
``meta/episode`` start and end markers carry the request's labels (object, trial, attempt, seed, as the requester
gave them) with the behaviour's own (proxy, controller, primitive, arm, and at the end the outcome); its
`BehaviourPlan` goes out on ``control/plan`` and each tick's `ControlRecord` on ``control/step``. It also serves
``planning/push_request``: the singulation planner's abstract push vectors (ch. 2.2.4, `push_vector.run_push`),
each an episode too. A bad request (unknown names, an invalid combination, an arm that is neither) gets a
``bad_request`` error reply, a request while a behaviour or push runs ``busy``.

It imports no simulator: beside a real robot's driver that speaks the arm topics it runs unchanged.
"""

from __future__ import annotations

import threading

import msgspec

import numpy as np

from bus.base import Bus
from bus.errors import QueryError, ServiceError
from schemas.control import BehaviourRequest, BehaviourResult
from schemas.learning import ContactScoreRequest
from schemas.meta import EpisodeEvent
from schemas.perception import Point2, TrackedObject, TrackerResetRequest
from schemas.planning import PushRequest, PushResult
from schemas.topics import (CLOCK, CONTROL_BEHAVIOUR, CONTROL_PLAN, CONTROL_STEP, EPISODE, LEARN_CONTACT_SCORE,
                            PERCEPTION_TRACK, PERCEPTION_TRACK_RESET, PLANNING_PUSH_REQUEST)
from workers.arm.driver import ArmDriver
from workers.executor.behaviour import (Behaviour, BehaviourConfig, BehaviourRejected, check_request, episode_end,
                                       episode_start, run_behaviour, seed_of)
from workers.executor.contacts import ContactUnavailable
from workers.executor.push_vector import PushRejected, check_push, run_push


class ExecutorConfig(msgspec.Struct, kw_only=True):
    """The executor worker.

    Attributes:
        behaviour: How behaviours place and retreat the hand (`BehaviourConfig`).
        track_wait_s: Wall time to wait for a tick's track before using the last one. The simulator waits in
            lockstep meanwhile, so this only bounds a lost tracker: a tracker slow on its first frame (measured over
            5 s on a busy machine) must not be overtaken, or the episode depends on the machine's load.
        reset_timeout_s: Wall time the tracker's reset may take.
        learner_timeout_s: Wall time a contact learner's score query may take (``learned`` contacts).
    """

    behaviour: BehaviourConfig = msgspec.field(default_factory=BehaviourConfig)
    track_wait_s: float = 30.0
    reset_timeout_s: float = 30.0
    learner_timeout_s: float = 10.0


class BusContactScorer:
    """The ``learned`` contact rule's scorer over the bus: the contact learner's ``learn/contact/score``.

    Args:
        bus: The bus the learner serves on.
        timeout_s: Wall time a query may take.
    """

    def __init__(self, bus: Bus, timeout_s: float = 10.0) -> None:
        self.bus, self.timeout_s = bus, timeout_s

    def __call__(self, kind: str, points: np.ndarray, centroid: np.ndarray) -> np.ndarray:
        request = ContactScoreRequest(kind=kind, boundary=[Point2(float(x), float(y)) for x, y in points],
                                      centroid=Point2(float(centroid[0]), float(centroid[1])))
        try:
            reply = self.bus.query(LEARN_CONTACT_SCORE, request, timeout_s=self.timeout_s)
        except QueryError as error:
            raise ContactUnavailable(f"the contact learner gave no scores: {error}") from None
        return np.asarray(reply.scores, dtype=float)


class BusPerception:
    """The perception port over the bus: the tracker's tracks, current to the simulator's newest camera frame.

    A track is current for a tick when it is of the newest camera frame at that tick, which the sim clock names
    (`schemas.meta.Clock.camera_stamp_ns`): no camera rate is configured anywhere but in the simulator. Before the
    first frame, and until the first frame after the tracker's reset, there is nothing to wait for.

    Args:
        bus: The bus the tracker and the simulator are on.
        wait_s: Wall time to wait for a current track before returning the newest one.
        reset_timeout_s: Wall time the tracker's reset may take.
    """

    def __init__(self, bus: Bus, wait_s: float = 30.0, reset_timeout_s: float = 30.0) -> None:
        self.bus, self.wait_s, self.reset_timeout_s = bus, wait_s, reset_timeout_s
        self._tracks: dict[str, TrackedObject] = {}
        self._frames: dict[int, int | None] = {}  # tick stamp -> the newest camera frame's stamp then
        self._stale_until_ns = -1  # frames up to this one came before the tracker's last reset
        self._changed = threading.Condition()
        bus.subscribe(PERCEPTION_TRACK, self._on_track)
        bus.subscribe(CLOCK, self._on_clock)

    def _on_track(self, track: TrackedObject) -> None:
        with self._changed:
            self._tracks[track.proxy] = track
            self._changed.notify_all()

    def _on_clock(self, clock) -> None:
        with self._changed:
            if self._frames and clock.header.stamp_ns < max(self._frames):
                # sim time went back: the simulator was reset, and what was seen before belongs to another run
                self._frames.clear()
                self._tracks.clear()
                self._stale_until_ns = -1
            self._frames[clock.header.stamp_ns] = clock.camera_stamp_ns
            while len(self._frames) > 64:
                del self._frames[min(self._frames)]
            self._changed.notify_all()

    def reset(self, proxies: list[str] | None = None) -> None:
        self.bus.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(proxies=proxies or []),
                       timeout_s=self.reset_timeout_s)
        with self._changed:
            self._tracks.clear()  # from before the reset: another object, or this one before it was placed
            # and frames from before it will get no track now: the first to wait for is the next one
            self._stale_until_ns = max((f for f in self._frames.values() if f is not None), default=-1)

    def track(self, proxy: str, stamp_ns: int) -> TrackedObject | None:
        def current() -> bool:
            if stamp_ns not in self._frames:  # this tick's clock is still on its way
                return False
            frame = self._frames[stamp_ns]
            if frame is None or frame <= self._stale_until_ns:  # no frame since the (tracker's) reset: no wait
                return True
            return proxy in self._tracks and self._tracks[proxy].header.stamp_ns >= frame

        with self._changed:
            self._changed.wait_for(current, self.wait_s)
            return self._tracks.get(proxy)


class Executor:
    """The executor worker (see the module docstring)."""

    name = "executor"

    def __init__(self, config: ExecutorConfig | None = None) -> None:
        self.config = config or ExecutorConfig()
        self.done = threading.Event()
        self.exit_code = 0
        self._bus: Bus | None = None
        self._arm: ArmDriver | None = None
        self._perception: BusPerception | None = None
        self._scorer: BusContactScorer | None = None
        self._behaviours = 0
        self._pushes = 0
        self._busy = threading.Lock()

    def attach(self, bus: Bus) -> None:
        """Subscribes to the arm states, the tracks and the clock, and serves ``control/behaviour`` and
        ``planning/push_request``."""
        self._bus = bus
        self._arm = ArmDriver(bus)
        self._perception = BusPerception(bus, self.config.track_wait_s, self.config.reset_timeout_s)
        self._scorer = BusContactScorer(bus, self.config.learner_timeout_s)
        bus.serve(CONTROL_BEHAVIOUR, self._serve)
        bus.serve(PLANNING_PUSH_REQUEST, self._serve_push)

    def _serve_push(self, request: PushRequest) -> PushResult:
        try:
            check_push(request)
        except PushRejected as rejection:
            raise ServiceError("bad_request", str(rejection)) from None
        return self._exclusively(lambda: self._push(request))

    def _push(self, request: PushRequest) -> PushResult:
        self._pushes += 1
        labels = {**request.labels, "behaviour": request.behaviour, "arm": request.arm}
        episode = request.episode_id or f"push/{self._pushes}"
        start = EpisodeEvent(episode_id=episode, event="start", labels=labels, seed=seed_of(labels),
                             description=f"{request.behaviour} from ({request.start_x_m:.3f}, "
                                         f"{request.start_y_m:.3f}) toward {request.heading_rad:.2f} rad, "
                                         f"{request.length_m:.3f} m")
        self._bus.publish(EPISODE, start)
        result = None
        try:
            result = run_push(request, self._arm, self.config.behaviour)
            return result
        finally:
            self._bus.publish(EPISODE, EpisodeEvent(
                episode_id=episode, event="end", seed=start.seed, description=start.description,
                labels={**labels, "outcome": result.outcome if result else "failed"}))

    def _exclusively(self, run):
        """``run()`` while no other behaviour or push runs (``busy`` otherwise): one arm driver, one at a time."""
        if not self._busy.acquire(blocking=False):
            raise ServiceError("busy", "a behaviour is already running")
        try:
            return run()
        finally:
            self._busy.release()

    def _serve(self, request: BehaviourRequest) -> BehaviourResult:
        try:
            behaviour = check_request(request)
        except BehaviourRejected as rejection:
            raise ServiceError("bad_request", str(rejection)) from None

        def run() -> BehaviourResult:
            self._behaviours += 1
            return self._run(behaviour, self._behaviours)

        return self._exclusively(run)

    def _run(self, behaviour: Behaviour, number: int) -> BehaviourResult:
        bus, start = self._bus, episode_start(behaviour.request, number)
        bus.publish(EPISODE, start)
        result = None
        try:
            result = run_behaviour(behaviour, self._arm, self._perception, self.config.behaviour, behaviour_id=number,
                                   episode_id=start.episode_id, on_plan=lambda plan: bus.publish(CONTROL_PLAN, plan),
                                   on_tick=lambda record: bus.publish(CONTROL_STEP, record), scorer=self._scorer)
            return result
        finally:  # the end marker also when the behaviour failed: the episode is over either way
            bus.publish(EPISODE, episode_end(start, result))

    def close(self) -> None:
        """Nothing to release: the bus owns the subscriptions and the service."""

