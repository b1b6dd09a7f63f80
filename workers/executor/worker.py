"""The behaviour executor: serves ``control/behaviour``, runs the closed loop across the bus, reports the result.

A request names a goal, a proxy, a control law, a primitive and an arm (or ``auto``). The executor checks the
combination (the law drives that primitive; a law that needs an orientation gets a proxy that gives one), then:

1. resets the tracker and waits for the object (``perception/track`` of the requested proxy);
2. places the hand with the primitive: the ray from the goal through the centroid to the far side of the
   footprint (``perception/clusters``), a joint-space move above that point (the primitive's orientation may be a
   large turn from the ready pose), then a straight line down to the primitive's height;
3. runs the law each tick: tracked state + hand state in, hand twist out on ``sim/arm/<side>/cmd``, the monitor's
   stop rules (ch. 3.2.4), and a `ControlRecord` on ``control/step`` (what the learners of ch. 4 and 5 train on).
   The hand's heading phi is the heading of the primitive's push axis. When a push law leaves the wrist alone
   (w_phi = 0), the executor keeps that axis facing the goal from the object, w_phi = ``face_gain`` times the
   heading error: the thesis oriented the hand once, at placement; in the simulator a hand that keeps its first
   heading while the goal-centroid line turns lets a box slide along the fingers (measured with the true state:
   the food box stalled 2.1 cm from the goal with a 6.6 cm sideways drift; facing the goal, 2.0 cm and 0.9 cm);
4. raises the hand straight up, returns it to its ready pose in joint space, and replies with the
   `BehaviourResult`.

It drives the simulator in lockstep (every tick is its command), through `workers.sim.driver.ArmDriver`; the other
arm holds still. A bad request (unknown names, an invalid combination, an arm that is neither) gets a
``bad_request`` error reply; a placement out of reach ends the behaviour with outcome ``unreachable``, a hand stopped
on its way down more than ``contact_tolerance_m`` short of its start (on the object) with ``blocked``.
"""

from __future__ import annotations

import logging
import math
import threading

import msgspec
import numpy as np
from scipy.spatial.transform import Rotation

from bus.base import Bus
from bus.errors import ServiceError
from schemas.base import Header
from schemas.control import BehaviourRequest, BehaviourResult, ControlRecord
from schemas.geometry import Pose, Vector3
from schemas.perception import TrackerResetRequest
from schemas.topics import CONTROL_BEHAVIOUR, CONTROL_STEP, PERCEPTION_CLUSTERS, PERCEPTION_TRACK, PERCEPTION_TRACK_RESET
from workers.executor.controllers import ControlState, Goal, Limits, controller_class, make_controller
from workers.executor.monitoring import SUCCESS, Monitor, MonitorConfig
from workers.executor.primitives import make_primitive, push_start, width_across
from workers.segmenter.messages import cluster_from_message
from workers.sim.driver import ArmDriver, MotionFailed, pose_command
from workers.tracker.proxies import proxy_class

log = logging.getLogger("pushlab.executor")


class ExecutorConfig(msgspec.Struct, kw_only=True):
    """The executor worker.

    Attributes:
        table_height_m: The table top (the segmenter's table model agrees within millimetres).
        approach_clearance_m: How far above its start the hand comes first.
        contact_tolerance_m: A hand stopped this close to its start on the way down (on an edge of the object the
            camera did not see) starts the control phase from there.
        move_speed_mps: Pose moves of the placement and the retreat.
        track_wait_s: Wall time to wait for a tick's track before using the last one.
        camera_period_s: Sim time between camera frames (a track is current if it is at most this old).
        face_gain: 1/s, how fast a push primitive's hand turns to face the goal (see the module docstring).
        detect_ticks: Ticks to wait for the object at the start.
    """

    table_height_m: float = 0.72
    approach_clearance_m: float = 0.1
    contact_tolerance_m: float = 0.015
    move_speed_mps: float = 0.15
    track_wait_s: float = 5.0
    camera_period_s: float = 1.0 / 30.0
    face_gain: float = 1.0
    detect_ticks: int = 30


class BehaviourRejected(Exception):
    """A request the executor cannot run; the message says why."""


def hand_heading(orientation, axis) -> float:
    """The heading (rad, about the vertical) of the hand-frame ``axis`` for a hand orientation (x, y, z, w)."""
    direction = Rotation.from_quat([orientation.x, orientation.y, orientation.z, orientation.w]).apply(axis)
    return math.atan2(direction[1], direction[0])


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


class Executor:
    """The executor worker (see the module docstring)."""

    name = "executor"

    def __init__(self, config: ExecutorConfig | None = None) -> None:
        self.config = config or ExecutorConfig()
        self.done = threading.Event()
        self.exit_code = 0
        self._bus: Bus | None = None
        self._driver: ArmDriver | None = None
        self._tracks: dict[str, object] = {}
        self._clusters: dict[int, object] = {}
        self._changed = threading.Condition()
        self._behaviours = 0
        self._busy = threading.Lock()

    def attach(self, bus: Bus) -> None:
        """Subscribes to the tracks, the clusters and the arm states, and serves ``control/behaviour``."""
        self._bus = bus
        self._driver = ArmDriver(bus)
        bus.subscribe(PERCEPTION_TRACK, self._on_track)
        bus.subscribe(PERCEPTION_CLUSTERS, self._on_clusters)
        bus.serve(CONTROL_BEHAVIOUR, self._serve)

    def _on_track(self, track) -> None:
        with self._changed:
            self._tracks[track.proxy] = track
            self._changed.notify_all()

    def _on_clusters(self, clusters) -> None:
        with self._changed:
            self._clusters[clusters.header.stamp_ns] = clusters
            while len(self._clusters) > 8:
                del self._clusters[min(self._clusters)]
            self._changed.notify_all()

    def _clusters_at(self, stamp_ns: int):
        """The segmentation of the frame at ``stamp_ns`` (a track can arrive before its clusters reach us)."""
        with self._changed:
            self._changed.wait_for(lambda: stamp_ns in self._clusters, self.config.track_wait_s)
            return self._clusters.get(stamp_ns)

    def _track_at(self, proxy: str, stamp_ns: int):
        """The track of ``proxy`` for the latest frame at ``stamp_ns`` (at most a camera period old); the newest one
        after a timeout."""
        oldest = stamp_ns - int(self.config.camera_period_s * 1e9) + 1000
        with self._changed:
            self._changed.wait_for(lambda: proxy in self._tracks and self._tracks[proxy].header.stamp_ns >= oldest,
                                   self.config.track_wait_s)
            return self._tracks.get(proxy)

    # --- the service ------------------------------------------------------------------------------------------------
    def _serve(self, request: BehaviourRequest) -> BehaviourResult:
        try:
            law, primitive, side = self._check(request)
        except BehaviourRejected as rejection:
            raise ServiceError("bad_request", str(rejection)) from None
        if not self._busy.acquire(blocking=False):
            raise ServiceError("busy", "a behaviour is already running")
        try:
            self._behaviours += 1
            return self._run(request, law, primitive, side)
        finally:
            self._busy.release()

    def _check(self, request: BehaviourRequest):
        try:
            proxy = proxy_class(request.proxy)
            law_class = controller_class(request.controller)
            primitive = make_primitive(request.primitive)
        except ValueError as error:
            raise BehaviourRejected(str(error)) from None
        if request.primitive not in law_class.primitives:
            raise BehaviourRejected(f"{request.controller} drives {', '.join(law_class.primitives)}, "
                                    f"not {request.primitive}")
        if law_class.needs_theta and not proxy.provides_theta:
            raise BehaviourRejected(f"{request.controller} needs an orientation; the {request.proxy} proxy gives none")
        if request.arm not in ("l", "r", "auto"):
            raise BehaviourRejected(f"unknown arm {request.arm!r}: use l, r or auto")
        values = [request.goal_x_m, request.goal_y_m, request.epsilon_m, request.timeout_s, request.max_speed_mps]
        if not all(math.isfinite(v) for v in values) or request.epsilon_m <= 0 or request.max_speed_mps <= 0:
            raise BehaviourRejected("goal, epsilon, timeout and speed must be finite, epsilon and speed positive")
        law = make_controller(request.controller, limits=Limits(max_speed_mps=request.max_speed_mps))
        return law, primitive, request.arm

    # --- one behaviour ----------------------------------------------------------------------------------------------
    def _run(self, request: BehaviourRequest, law, primitive, side: str) -> BehaviourResult:
        config, driver, bus = self.config, self._driver, self._bus
        goal = Goal(request.goal_x_m, request.goal_y_m, request.goal_theta_rad,
                    np.array([(p.x, p.y) for p in request.path]) if request.path else None)
        bus.query(PERCEPTION_TRACK_RESET, TrackerResetRequest(), timeout_s=30)
        with self._changed:
            self._tracks.clear()  # from before the reset: another object, or this one before it was placed
        track = None
        for _ in range(config.detect_ticks):
            states = driver.step()
            track = self._track_at(request.proxy, states["r"].header.stamp_ns)
            if track is not None and track.detected:
                break
        if track is None or not track.detected:
            return BehaviourResult(success=False, outcome="no_object", reason="the tracker found no object")
        if side == "auto":
            side = "l" if track.y_m > 0 else "r"
        clusters = self._clusters_at(track.header.stamp_ns)
        cluster = next((c for c in (clusters.clusters if clusters else []) if c.cluster_id == track.cluster_id), None)
        if cluster is None:
            return BehaviourResult(success=False, outcome="no_placement", arm=side,
                                   reason="no footprint for the tracked cluster")
        segmented = cluster_from_message(cluster)
        centroid = np.array([track.x_m, track.y_m])
        try:
            if primitive.kind == "pull":
                start, heading = segmented.rectangle.centre, segmented.rectangle.angle_rad + math.pi / 2
                start = np.asarray(start)
                gripper_width = primitive.gripper_width_m
            else:
                toward = np.asarray(goal.xy) - centroid
                gripper_width, half_width = primitive.hand_for(
                    width_across(segmented.boundary, toward / max(float(np.linalg.norm(toward)), 1e-9)))
                start, heading = push_start(segmented.boundary, centroid, goal.xy, primitive.standoff_m, half_width)
        except ValueError as error:
            return BehaviourResult(success=False, outcome="no_placement", arm=side, reason=str(error))
        height = config.table_height_m + primitive.hand_height_m(segmented.height_m)
        rpy = primitive.hand_rpy(heading)
        which = "right" if side == "r" else "left"
        try:
            driver.move(side, pose_command((*start, height + config.approach_clearance_m), rpy, joint_space=True,
                                           gripper_width_m=gripper_width))
            try:
                driver.move(side, pose_command((*start, height), rpy, speed_mps=0.05))
            except MotionFailed as failure:  # come down on an edge the camera did not see: close enough to push
                if failure.kind != "blocked" or failure.distance_m > config.contact_tolerance_m:
                    raise
            primitive.before_control(driver, side)
        except MotionFailed as failure:
            return BehaviourResult(success=False, outcome="unreachable" if failure.kind == "rejected" else "blocked",
                                   arm=side, reason=str(failure), retreated=self._retreat(side))

        monitor = Monitor(MonitorConfig(epsilon_m=request.epsilon_m, timeout_s=request.timeout_s,
                                        check_between=primitive.kind == "push"))
        arm_state = driver.states[side]
        held = track  # the last track message: while the object is hidden it repeats the last estimate
        track = self._track_at(request.proxy, arm_state.header.stamp_ns) or held
        start_time = arm_state.header.stamp_ns * 1e-9
        monitor.reset(start_time)
        state = self._control_state(track, arm_state, primitive.push_axis)
        law.reset(state, goal)
        start_xy, ticks, outcome, reason = (state.x_m, state.y_m), 0, None, ""
        while True:
            # A hand that covers the object hides it; holding still would keep it hidden until the monitor gives up
            # (lost_s), so through a gap the law goes on from the last estimate and the hand's current pose. Only
            # ticks with a detection are recorded: a held state is not something a learner should fit.
            detected = track.detected
            outcome = monitor.update(state.object_xy if detected else None, state.hand_xy, goal.xy, state.time_s)
            if outcome:
                break
            try:
                twist = law.command(state, goal)
            except (ValueError, RuntimeError) as error:
                outcome, reason = "controller_failed", str(error)
                break
            if primitive.kind == "push" and twist.w_phi_radps == 0.0:
                facing = math.atan2(goal.y_m - state.y_m, goal.x_m - state.x_m)
                twist.w_phi_radps = config.face_gain * _wrap(facing - state.hand_phi_rad)
            states = driver.step(**{which: dict(v_x_mps=twist.v_x_mps, v_y_mps=twist.v_y_mps,
                                                w_z_radps=twist.w_phi_radps)})
            ticks += 1
            if detected:
                self._record(request, side, states[side].tick, state, goal, twist, getattr(law, "last_prediction", None))
            arm_state = states[side]
            if arm_state.status == "rejected":
                outcome, reason = "arm_rejected", arm_state.reason
                break
            track = self._track_at(request.proxy, arm_state.header.stamp_ns) or track
            state = self._control_state(track, arm_state, primitive.push_axis)
        final = (state.x_m, state.y_m)
        duration = state.time_s - start_time
        primitive.after_control(driver, side)
        retreated = self._retreat(side)
        error = math.hypot(final[0] - goal.x_m, final[1] - goal.y_m)
        heading_error = None
        if goal.theta_rad is not None and state.theta_rad is not None:
            heading_error = abs(goal.theta_rad - state.theta_rad)
        return BehaviourResult(success=outcome == SUCCESS, outcome=outcome, arm=side, position_error_m=error,
                               heading_error_rad=heading_error, start_x_m=start_xy[0], start_y_m=start_xy[1],
                               final_x_m=final[0], final_y_m=final[1], duration_s=duration, ticks=ticks,
                               reason=reason, retreated=retreated)

    def _retreat(self, side: str) -> bool:
        """Raises the hand and takes it to the ready pose; whether it got there."""
        driver = self._driver
        try:
            hand = driver.states[side].hand  # straight up, the hand's orientation kept
            above = Pose(position=Vector3(hand.position.x, hand.position.y,
                                          hand.position.z + self.config.approach_clearance_m),
                         orientation=hand.orientation)
            driver.move(side, dict(pose=above, speed_mps=self.config.move_speed_mps))
        except MotionFailed as failure:
            log.warning("executor: raising the hand failed: %s", failure)
        try:
            driver.move(side, dict(ready=True, joint_space=True))
        except MotionFailed as failure:
            log.warning("executor: the retreat to the ready pose failed: %s", failure)
            return False
        return True

    @staticmethod
    def _control_state(track, arm_state, push_axis) -> ControlState:
        hand = arm_state.hand
        return ControlState(x_m=track.x_m, y_m=track.y_m, theta_rad=track.theta_rad, x_dot_mps=track.x_dot_mps,
                            y_dot_mps=track.y_dot_mps, theta_dot_radps=track.theta_dot_radps,
                            hand_x_m=hand.position.x, hand_y_m=hand.position.y,
                            hand_phi_rad=hand_heading(hand.orientation, push_axis),
                            time_s=arm_state.header.stamp_ns * 1e-9)

    def _record(self, request, side, tick, state: ControlState, goal: Goal, twist, prediction) -> None:
        self._bus.publish(CONTROL_STEP, ControlRecord(
            header=Header(frame_id="base_footprint"), behaviour_id=self._behaviours, tick=tick, proxy=request.proxy,
            controller=request.controller, primitive=request.primitive, arm=side, x_m=state.x_m, y_m=state.y_m,
            theta_rad=state.theta_rad, x_dot_mps=state.x_dot_mps, y_dot_mps=state.y_dot_mps,
            theta_dot_radps=state.theta_dot_radps, hand_x_m=state.hand_x_m, hand_y_m=state.hand_y_m,
            hand_phi_rad=state.hand_phi_rad, goal_x_m=goal.x_m, goal_y_m=goal.y_m, u_x_mps=twist.v_x_mps,
            u_y_mps=twist.v_y_mps, u_phi_radps=twist.w_phi_radps,
            predicted=None if prediction is None else [float(v) for v in prediction]))

    def close(self) -> None:
        """Nothing to release: the bus owns the subscriptions and the service."""
