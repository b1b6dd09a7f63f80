"""One behaviour, start to end (ch. 3): proxy x control law x primitive, over two small ports.

`run_behaviour` needs no bus and no simulator. It talks to the arm through an `ArmPort` (lockstep ticks, pose
moves, the latest states; `workers.arm.driver.ArmDriver` is the one over the bus) and to perception through a
`PerceptionPort` (forget the object, the track of a proxy for the current frame; the executor worker's is over the
bus). Tests run behaviours against fakes of both.

A behaviour:

1. resets perception and waits for the object (a detected track of the requested proxy), at most
   ``detect_ticks`` ticks;
2. chooses the contact by the request's rule (`workers.executor.contacts`: ``goal_ray``, the primitive's own
   placement, `Primitive.place` on the track's footprint: for pushes, the ray from the goal through the centroid to
   the far side of the footprint; ``random`` or ``learned``, a point of the boundary, with the goal the request
   derives from it, placed by `Primitive.place_at`; a contact whose derived goal lies off the table is passed
   over, `BehaviourConfig.goal_inside_table_m`), gives the `BehaviourPlan` (the track, footprint, contact
   point, hand start, heading and goal), then moves in joint space above that point (the primitive's orientation
   may be a large turn from the ready pose), then in a straight line down to the primitive's height; a placement
   out of reach goes on to the rule's next contact, up to ``contact_tries``;
3. starts from a frame taken after the placement (a camera that rests while the hand moves, as in experiments,
   takes one when the hand holds still a tick), then runs the law each tick: tracked state + hand state in, hand twist out, the monitor's stop rules (ch. 3.2.4), and
   a `ControlRecord` per tick with a detection (what the learners of ch. 4 and 5 train on: the state with its
   frame's stamp and age, the command, the model's prediction). The hand's heading phi
   is the heading of the primitive's push axis. When a push law leaves the wrist alone (w_phi = 0, and the law does
   not say it ``steers_wrist``), the behaviour
   keeps that axis facing the goal from the object, w_phi = ``face_gain`` times the heading error: the thesis
   oriented the hand once, at placement; in the simulator a hand that keeps its first heading while the
   goal-centroid line turns lets a box slide along the fingers (measured with the true state: the food box stalled
   2.1 cm from the goal with a 6.6 cm sideways drift; facing the goal, 2.0 cm and 0.9 cm);
4. raises the hand straight up, by ``approach_clearance_m`` and at least ``retreat_above_top_m`` above the top of
   the object it planned from, returns it to its ready pose in joint space, and gives the `BehaviourResult`;
5. judges it on the object at rest: with the hand back at its ready pose, the first detected frame after it got
   there (holding still up to ``rest_ticks`` ticks) is the final state, and a success the monitor saw under the
   hand ends ``off_goal_at_rest`` when the object at rest lies ``epsilon_m`` or more from the goal
   (``stopped_error_m`` keeps the error the monitor stopped on). Measured in the main job on
   an L-bracket outside the library: the registered model turned 5 degrees off for six frames under the hand,
   0.5 cm off, the monitor's two frames fell inside them, and "success at 1.0 cm" lay 1.5 cm from the goal in
   truth; at rest, seen whole, the same proxy was 0.14 cm off (1.4 cm from the goal).

The other arm holds still throughout. A placement out of reach (every contact tried) ends the behaviour with outcome
``unreachable``, no contact to choose (no learner to ask, no boundary, every contact tried putting its goal off
the table) with ``no_placement``, a hand stopped on its way down more than ``contact_tolerance_m`` short of its
start (on the object) with ``blocked``, unless the primitive has a start farther back that clears the hand's
upper parts of the object's top (`Primitive.clearing_standoff_m`: the fingers-down hand's wrist and forearm over a
tall bottle): the hand then rises to its approach height, moves back there, gives the plan again with that start
and comes down once more.
A hand that did not get back to its ready pose may still cover the object: that behaviour is judged on its control
phase's last frame, as the thesis judged every one.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Callable, Protocol

import msgspec
import numpy as np

from schemas.base import Header
from schemas.control import BehaviourPlan, BehaviourRequest, BehaviourResult, ControlRecord
from schemas.geometry import Pose, Vector3
from schemas.meta import EpisodeEvent
from schemas.perception import Point2, TrackedObject
from schemas.sim import ArmState
from workers.arm.motion import MotionFailed, pose_command
from workers.executor.controllers import (ControlState, Controller, Goal, HandTwist, Limits, controller_class,
                                          make_controller)
from workers.executor.contacts import (ROTATE, STRAIGHT, Candidate, ContactRule, ContactScorer, ContactUnavailable,
                                       PushSpec, make_contact_rule, push_from_contact)
from workers.executor.monitoring import OFF_GOAL_AT_REST, SUCCESS, Monitor, MonitorConfig
from workers.executor.primitives import PRIMITIVES, Placement, Primitive, make_primitive
from workers.geometry import heading_of_axis, wrap_angle
from workers.tracker.proxies import proxy_class

log = logging.getLogger("pushlab.executor")

ARMS = ("l", "r", "auto")


class ArmPort(Protocol):
    """The arms in lockstep, as a behaviour drives them.

    Attributes:
        states: The latest `ArmState` of each arm (``l``, ``r``).
    """

    states: dict[str, ArmState]

    def step(self, right: dict | None = None, left: dict | None = None) -> dict[str, ArmState]:
        """One tick with these `schemas.sim.ArmCommand` fields per arm (None: hold still); both arms' states."""

    def move(self, side: str, fields: dict) -> ArmState:
        """Repeats a pose move until the arm arrives.

        Raises:
            workers.arm.motion.MotionFailed: ``rejected``, ``blocked`` (with its distance) or ``timeout``.
        """


class PerceptionPort(Protocol):
    """The tracker, as a behaviour reads it."""

    def reset(self, proxies: list[str] | None = None) -> None:
        """Forgets the tracked object (the next frame's largest cluster is taken) and every track from before;
        tracks ``proxies`` from then on (None: those perception was configured with)."""

    def track(self, proxy: str, stamp_ns: int) -> TrackedObject | None:
        """The track of ``proxy`` for the newest camera frame at sim time ``stamp_ns`` (waiting for it); the newest
        track after a timeout, None when there is none since the reset."""


class BehaviourConfig(msgspec.Struct, kw_only=True, frozen=True):
    """How a behaviour places and retreats the hand (the executor worker's config carries these).

    Attributes:
        table_height_m: The table top (the segmenter's table model agrees within millimetres).
        approach_clearance_m: How far above its start the hand comes first.
        contact_tolerance_m: A hand stopped this close to its start on the way down (on an edge of the object the
            camera did not see) starts the control phase from there.
        move_speed_mps: Pose moves of the retreat, and the hand's move back after it stopped on an object.
        face_gain: 1/s, how fast a push primitive's hand turns to face the goal (see the module docstring).
        detect_ticks: Ticks to wait for the object at the start.
        track_every_proxy: Have perception track every proxy it was configured with during the behaviour (for a
            comparison of proxies on the same pushes) rather than only the behaviour's own.
        contact_tries: Contacts of the request's rule tried, best first, while the hand cannot reach them (the
            thesis's robot took the next best ranked location when inverse kinematics failed).
        retreat_above_top_m: When it leaves, the hand's tool frame rises at least this far above the top of the
            object it planned from (the fingertips reach about 4 cm below it; 5 cm clear of the top), so that the
            arm's joint-space swing to the ready pose passes over what it pushed. Measured in the recorded
            compare-controllers run: raised only ``approach_clearance_m``, the arm swinging back knocked the teddy
            bear 17 cm after MPC had pushed it to 1.6 cm of its goal.
        rest_ticks: Ticks the hand, back at its ready pose, holds still for a frame of the object at rest, on which
            the behaviour is judged (0: on the control phase's last frame, as the thesis did).
        table_x_m: The table top's extent along x, robot frame (the simulator's scene, `workers.sim.scene`).
        table_y_m: The table top's extent along y.
        goal_inside_table_m: A push whose goal the contact gives (ch. 4.2.1's straight push, the goal 0.3 m past the
            centroid) and lies less than this inside the table's edges is not made: the rule's next contact is
            tried, and with none left the behaviour ends ``no_placement``. Measured at `458e9d9` in contact-eval,
            whose contacts meet the object from every side: 101 of 359 straight pushes had their goal off the
            table, most toward the robot; they drove the object over the near edge and out of the camera's view,
            and on 38 of them the tracker ended more than 2 cm off it (up to 18 cm), against 7 of the 258 others.
    """

    table_height_m: float = 0.72
    approach_clearance_m: float = 0.1
    contact_tolerance_m: float = 0.015
    move_speed_mps: float = 0.15
    face_gain: float = 1.0
    detect_ticks: int = 30
    track_every_proxy: bool = False
    contact_tries: int = 5
    retreat_above_top_m: float = 0.09
    rest_ticks: int = 10
    table_x_m: tuple[float, float] = (0.42, 1.17)
    table_y_m: tuple[float, float] = (-0.65, 0.65)
    goal_inside_table_m: float = 0.05

    def off_table(self, xy) -> bool:
        """Whether ``xy`` lies less than ``goal_inside_table_m`` inside the table's edges."""
        margin = self.goal_inside_table_m
        return not (self.table_x_m[0] + margin <= xy[0] <= self.table_x_m[1] - margin
                    and self.table_y_m[0] + margin <= xy[1] <= self.table_y_m[1] - margin)


class BehaviourRejected(Exception):
    """A request no behaviour can run; the message says why."""


@dataclass
class Behaviour:
    """A checked request with its law and primitive, ready for `run_behaviour`."""

    request: BehaviourRequest
    law: Controller
    primitive: Primitive
    contact: ContactRule


def check_request(request: BehaviourRequest) -> Behaviour:
    """The behaviour of ``request``: its names resolved and its combination and values checked.

    Raises:
        BehaviourRejected: an unknown proxy, law, primitive, contact rule or arm; a goal derived from a contact
            that ``goal_ray`` does not choose; a law that does not drive that kind of primitive,
            or needs an orientation the proxy does not give; a goal, epsilon, timeout or speed not finite, or an
            epsilon or speed not positive.
    """
    try:
        proxy = proxy_class(request.proxy)
        law_class = controller_class(request.controller)
        primitive = make_primitive(request.primitive)
        contact = make_contact_rule(request.contact)
    except ValueError as error:
        raise BehaviourRejected(str(error)) from None
    if primitive.kind not in law_class.primitive_kinds:
        driven = [name for name in PRIMITIVES.names() if PRIMITIVES.get(name).kind in law_class.primitive_kinds]
        raise BehaviourRejected(f"{request.controller} drives {', '.join(driven)}, not {request.primitive}")
    if law_class.needs_theta and not proxy.provides_theta:
        raise BehaviourRejected(f"{request.controller} needs an orientation; the {request.proxy} proxy gives none")
    if request.arm not in ARMS:
        raise BehaviourRejected(f"unknown arm {request.arm!r}: use l, r or auto")
    values = [request.goal_x_m, request.goal_y_m, request.epsilon_m, request.timeout_s, request.max_speed_mps,
              *(v for v in (request.goal_past_contact_m, request.goal_turn_rad) if v is not None)]
    if not all(math.isfinite(v) for v in values) or request.epsilon_m <= 0 or request.max_speed_mps <= 0:
        raise BehaviourRejected("goal, epsilon, timeout and speed must be finite, epsilon and speed positive")
    if request.hidden_s is not None and not (math.isfinite(request.hidden_s) and request.hidden_s > 0):
        raise BehaviourRejected(f"hidden_s must be positive and finite, or None (never stop for a hidden object), "
                                f"got {request.hidden_s}")
    if (request.goal_past_contact_m is not None or request.goal_turn_rad is not None) and request.contact == "goal_ray":
        raise BehaviourRejected("a goal derived from the contact needs a contact rule that chooses one "
                                "(random or learned), not goal_ray")
    law = make_controller(request.controller, limits=Limits(max_speed_mps=request.max_speed_mps))
    return Behaviour(request, law, primitive, contact)


def control_state(track: TrackedObject, arm_state: ArmState, push_axis) -> ControlState:
    """What the law sees: the tracked object's state and the hand's pose at the arm state's sim time."""
    hand = arm_state.hand
    return ControlState(object=track.object, hand_x_m=hand.position.x, hand_y_m=hand.position.y,
                        hand_phi_rad=heading_of_axis(hand.orientation, push_axis),
                        time_s=arm_state.header.stamp_ns * 1e-9)


def run_behaviour(behaviour: Behaviour, arm: ArmPort, perception: PerceptionPort,
                  config: BehaviourConfig = BehaviourConfig(), behaviour_id: int = 0, episode_id: str = "",
                  on_plan: Callable[[BehaviourPlan], None] | None = None,
                  on_tick: Callable[[ControlRecord], None] | None = None,
                  scorer: ContactScorer | None = None) -> BehaviourResult:
    """Runs ``behaviour`` (see the module docstring); ``on_plan`` gets its `BehaviourPlan` (when it got as far as a
    placement) and ``on_tick`` each tick's `ControlRecord`; ``scorer`` scores contacts for the ``learned`` rule."""
    request, law, primitive = behaviour.request, behaviour.law, behaviour.primitive
    side = request.arm
    goal = Goal(request.goal_x_m, request.goal_y_m, request.goal_theta_rad,
                np.array([(p.x, p.y) for p in request.path]) if request.path else None)
    perception.reset(None if config.track_every_proxy else [request.proxy])
    track = None
    for _ in range(config.detect_ticks):
        states = arm.step()
        track = perception.track(request.proxy, states["r"].header.stamp_ns)
        if track is not None and track.detected:
            break
    if track is None or not track.detected:
        return BehaviourResult(success=False, outcome="no_object", reason="the tracker found no object")
    if side == "auto":
        side = "l" if track.object.y_m > 0 else "r"
    if track.footprint is None:
        return BehaviourResult(success=False, outcome="no_placement", arm=side,
                               reason="no footprint for the tracked cluster")
    push = push_spec(request)
    try:
        candidates = behaviour.contact.candidates(track.footprint, track.object.xy, push, primitive, scorer)
    except ContactUnavailable as error:
        return BehaviourResult(success=False, outcome="no_placement", arm=side, reason=str(error))
    height = config.table_height_m + primitive.hand_height_m(track.footprint.height_m)
    clear_z = config.table_height_m + track.footprint.height_m + config.retreat_above_top_m
    failure, passed_over = None, ""
    for rank, candidate in enumerate(candidates[:config.contact_tries]):
        try:
            placement, candidate_goal = place_candidate(candidate, push, primitive, track, goal)
        except (ContactUnavailable, ValueError) as error:
            return BehaviourResult(success=False, outcome="no_placement", arm=side, reason=str(error))
        if push.goal_past_contact_m is not None and config.off_table((candidate_goal.x_m, candidate_goal.y_m)):
            passed_over = (f"every contact tried puts the goal off the table (the last at ({candidate_goal.x_m:.3f}, "
                           f"{candidate_goal.y_m:.3f}) m, {config.goal_inside_table_m} m inside its edges asked)")
            continue
        goal = candidate_goal
        if on_plan is not None:
            on_plan(behaviour_plan(behaviour, behaviour_id, episode_id, side, track, placement, goal, rank,
                                   candidate.score))
        rpy = primitive.hand_rpy(placement.heading_rad)
        start = placement.start_xy
        try:
            arm.move(side, pose_command((*start, height + config.approach_clearance_m), rpy, joint_space=True,
                                        gripper_width_m=placement.gripper_width_m))
        except MotionFailed as unreachable:
            failure = unreachable
            if unreachable.kind == "rejected":  # out of reach: nothing moved, the next candidate may be reachable
                continue
            break
        failure = None

        def replanned(backed: Placement) -> None:  # the behaviour's last plan is the one it executes
            if on_plan is not None:
                on_plan(behaviour_plan(behaviour, behaviour_id, episode_id, side, track, backed, goal, rank,
                                       candidate.score))

        try:
            lower_hand(arm, side, placement, primitive, track.footprint.height_m, height, config, replanned)
            primitive.before_control(arm, side)
        except MotionFailed as stopped:
            failure = stopped
        break
    else:  # no candidate placed: every one out of reach (below) or passed over
        if failure is None:
            return BehaviourResult(success=False, outcome="no_placement", arm=side, reason=passed_over)
    if failure is not None:
        return BehaviourResult(success=False, outcome="unreachable" if failure.kind == "rejected" else "blocked",
                               arm=side, reason=str(failure), retreated=retreat(arm, side, config, clear_z),
                               goal_x_m=goal.x_m, goal_y_m=goal.y_m, goal_theta_rad=goal.theta_rad)

    which = "right" if side == "r" else "left"
    monitor = Monitor(MonitorConfig(epsilon_m=request.epsilon_m, timeout_s=request.timeout_s,
                                    hidden_s=request.hidden_s, check_between=primitive.kind == "push"))
    planned_from_ns = track.header.stamp_ns
    arm_state = arm.states[side]
    held = track  # the last track: while the object is hidden it repeats the last estimate
    track = perception.track(request.proxy, arm_state.header.stamp_ns) or held
    if track.header.stamp_ns <= planned_from_ns:  # no frame since the plan (a camera resting while the hand moved):
        arm_state = arm.step()[side]  # hold a tick and look, rather than push on where the object was
        track = perception.track(request.proxy, arm_state.header.stamp_ns) or track
    start_time = arm_state.header.stamp_ns * 1e-9
    monitor.reset(start_time)
    state = control_state(track, arm_state, primitive.push_axis)
    law.reset(state, goal)
    initial = state.object
    start_xy, ticks, outcome, reason = state.object_xy, 0, None, ""
    while True:
        # A hand that covers the object hides it; holding still would keep it hidden until the monitor gives up
        # (lost_s), so through a gap the law goes on from the last estimate (or, for a proxy that follows the
        # hand, the model carried with it) and the hand's current pose. Only ticks with a detection are recorded:
        # a held or carried state is not something a learner should fit.
        detected = track.detected
        outcome = monitor.update(state.object_xy if detected or track.hidden_by_hand else None, state.hand_xy,
                                 goal.xy, state.time_s, track.header.stamp_ns, seen=detected)
        if outcome:
            break
        try:
            twist = law.command(state, goal)
        except (ValueError, RuntimeError) as error:
            outcome, reason = "controller_failed", str(error)
            break
        if primitive.kind == "push" and not getattr(law, "steers_wrist", False) and twist.w_phi_radps == 0.0:
            facing = math.atan2(goal.y_m - state.object.y_m, goal.x_m - state.object.x_m)
            twist.w_phi_radps = config.face_gain * wrap_angle(facing - state.hand_phi_rad)
        states = arm.step(**{which: dict(v_x_mps=twist.v_x_mps, v_y_mps=twist.v_y_mps, w_z_radps=twist.w_phi_radps)})
        ticks += 1
        if detected and on_tick is not None:
            on_tick(control_record(request, behaviour_id, side, states[side].tick, track, state, goal, twist,
                                   getattr(law, "last_prediction", None)))
        arm_state = states[side]
        if arm_state.status == "rejected":
            outcome, reason = "arm_rejected", arm_state.reason
            break
        track = perception.track(request.proxy, arm_state.header.stamp_ns) or track
        state = control_state(track, arm_state, primitive.push_axis)
    final, first = state.object, initial
    duration = state.time_s - start_time
    primitive.after_control(arm, side)
    retreated = retreat(arm, side, config, clear_z)
    stopped_error = math.hypot(final.x_m - goal.x_m, final.y_m - goal.y_m)
    rest = track_at_rest(arm, perception, request.proxy, side, config.rest_ticks) if retreated else None
    final = final if rest is None else rest.object
    error = math.hypot(final.x_m - goal.x_m, final.y_m - goal.y_m)
    if rest is not None and outcome == SUCCESS and error >= request.epsilon_m:
        outcome = OFF_GOAL_AT_REST
        reason = (f"within {request.epsilon_m:g} m of the goal under the hand ({stopped_error:.3f} m), "
                  f"{error:.3f} m from it at rest")
    heading_error = None
    if goal.theta_rad is not None and final.theta_rad is not None:
        heading_error = abs(wrap_angle(goal.theta_rad - final.theta_rad))  # in [0, pi], as the true one
    return BehaviourResult(success=outcome == SUCCESS, outcome=outcome, arm=side, position_error_m=error,
                           heading_error_rad=heading_error, start_x_m=float(start_xy[0]), start_y_m=float(start_xy[1]),
                           final_x_m=final.x_m, final_y_m=final.y_m, duration_s=duration, ticks=ticks, reason=reason,
                           retreated=retreated, goal_x_m=goal.x_m, goal_y_m=goal.y_m, goal_theta_rad=goal.theta_rad,
                           start_theta_rad=first.theta_rad, final_theta_rad=final.theta_rad,
                           stopped_error_m=stopped_error, at_rest=rest is not None)


def seed_of(labels: dict[str, str]) -> int:
    """The requester's ``seed`` label as a number (0 without one, or for one that is not a whole number)."""
    seed = labels.get("seed", "")
    return int(seed) if seed.lstrip("-").isdigit() else 0


def episode_start(request: BehaviourRequest, behaviour_id: int) -> EpisodeEvent:
    """The start marker of a behaviour's episode: the request's episode id (``behaviour/<n>`` without one) and
    labels, with the behaviour's own; the seed from the labels (0 without one)."""
    labels = {**request.labels, "proxy": request.proxy, "controller": request.controller,
              "primitive": request.primitive, "arm": request.arm, "behaviour_id": str(behaviour_id)}
    thing = labels.get("object", "the object")
    return EpisodeEvent(episode_id=request.episode_id or f"behaviour/{behaviour_id}", event="start",
                        seed=seed_of(labels), labels=labels,
                        description=f"{thing}: {request.proxy} x {request.controller} x {request.primitive}, arm "
                                    f"{request.arm}, to ({request.goal_x_m:.3f}, {request.goal_y_m:.3f})")


def episode_end(start: EpisodeEvent, result: BehaviourResult | None) -> EpisodeEvent:
    """The end marker of the episode ``start`` began: its labels with the outcome (``failed`` without a result:
    the behaviour raised) and the arm used."""
    labels = {**start.labels, "outcome": result.outcome if result else "failed",
              "success": "true" if result is not None and result.success else "false"}
    if result is not None and result.arm:
        labels["arm"] = result.arm
    return EpisodeEvent(episode_id=start.episode_id, event="end", seed=start.seed, labels=labels,
                        description=start.description)


RETREAT_POSITION_TOLERANCE_M = 0.005  # the simulator's own arrival tolerance for a pose move


def _move_clear(arm: ArmPort, side: str, fields: dict) -> None:
    """A retreat's pose move, done once the hand is at the target's position.

    The move holds the hand's orientation, which it cannot always keep: after a push with the wrist flexed to its
    limit (after 67 of the 418 attempts of the explore run at `e6647af`), the hand rises to within 0-3 mm of its
    target, a joint stays at its limit, the orientation stays off and the arm reports itself ``blocked``. What a
    retreat needs is the height (and the position off the scene), so a move blocked within
    `RETREAT_POSITION_TOLERANCE_M` of its target counts as done; the move aside that follows is not skipped.
    """
    try:
        arm.move(side, fields)
    except MotionFailed as failure:
        if failure.kind != "blocked" or failure.distance_m is None or failure.distance_m > RETREAT_POSITION_TOLERANCE_M:
            raise
        log.debug("executor: retreat move taken as done: %s", failure)


def retreat(arm: ArmPort, side: str, config: BehaviourConfig, up_to_z_m: float | None = None,
            aside_xy: tuple[float, float] | None = None) -> bool:
    """Raises the hand of ``side`` straight up (``approach_clearance_m``, and at least to ``up_to_z_m``), moves it
    in a straight line at that height to ``aside_xy`` when given (out over the table's edge, so that the joint-space
    move to the ready pose does not sweep the arm through the scene), and takes it to the ready pose; whether it
    got there."""
    try:
        hand = arm.states[side].hand  # straight up, the hand's orientation kept
        z = max(hand.position.z + config.approach_clearance_m, up_to_z_m if up_to_z_m is not None else -math.inf)
        above = Pose(position=Vector3(hand.position.x, hand.position.y, z), orientation=hand.orientation)
        _move_clear(arm, side, dict(pose=above, speed_mps=config.move_speed_mps))
        if aside_xy is not None:
            _move_clear(arm, side, dict(pose=Pose(position=Vector3(float(aside_xy[0]), float(aside_xy[1]), z),
                                                  orientation=hand.orientation), speed_mps=config.move_speed_mps))
    except MotionFailed as failure:
        log.warning("executor: raising the hand failed: %s", failure)
    try:
        arm.move(side, dict(ready=True, joint_space=True))
    except MotionFailed as failure:
        log.warning("executor: the retreat to the ready pose failed: %s", failure)
        return False
    return True


def track_at_rest(arm: ArmPort, perception: PerceptionPort, proxy: str, side: str,
                  ticks: int) -> TrackedObject | None:
    """The first detected track of ``proxy`` from a frame taken after now (the hand back at its ready pose), the
    arms held still up to ``ticks`` ticks; None when none came."""
    since_ns = arm.states[side].header.stamp_ns
    for _ in range(ticks):
        states = arm.step()
        track = perception.track(proxy, states[side].header.stamp_ns)
        if track is not None and track.detected and track.header.stamp_ns > since_ns:
            return track
    return None


def push_spec(request: BehaviourRequest) -> PushSpec:
    """What ``request`` asks of its push (a rotate push when it asks for a turn or a goal heading)."""
    kind = ROTATE if request.goal_turn_rad is not None or request.goal_theta_rad is not None else STRAIGHT
    return PushSpec(kind, np.array([request.goal_x_m, request.goal_y_m]), request.goal_theta_rad,
                    request.goal_past_contact_m, request.goal_turn_rad, request.contact_seed)


def come_down(arm: ArmPort, side: str, start_xy: np.ndarray, height_m: float, rpy, config: BehaviourConfig) -> None:
    """Lowers hand ``side`` in a straight line to ``height_m`` over ``start_xy``, facing ``rpy``. A hand stopped
    within ``contact_tolerance_m`` of it, on an edge of the object the camera did not see, is close enough to push.

    Raises:
        workers.arm.motion.MotionFailed: stopped farther up (``blocked``, on the object), or the move failed.
    """
    try:
        arm.move(side, pose_command((*start_xy, height_m), rpy, speed_mps=0.05))
    except MotionFailed as stopped:
        if stopped.kind != "blocked" or stopped.distance_m > config.contact_tolerance_m:
            raise


def lower_hand(arm: ArmPort, side: str, placement: Placement, primitive: Primitive, object_height_m: float,
               height_m: float, config: BehaviourConfig, replanned: Callable[[Placement], None]) -> None:
    """Brings hand ``side``, above ``placement``'s start, down to ``height_m`` (`come_down`). Stopped on the object
    (``blocked``), when the primitive has a start farther back that clears the hand's upper parts of an object
    ``object_height_m`` tall (`Primitive.clearing_standoff_m`): up to the approach height, back to that start
    (given to ``replanned`` first) and down again.

    Raises:
        workers.arm.motion.MotionFailed: the hand did not come down (at the second start, when there is one).
    """
    rpy = primitive.hand_rpy(placement.heading_rad)
    try:
        come_down(arm, side, placement.start_xy, height_m, rpy, config)
        return
    except MotionFailed as stopped:
        clearing = primitive.clearing_standoff_m(object_height_m)
        if stopped.kind != "blocked" or clearing <= primitive.standoff_m:
            raise
    backed = placement.backed_off(clearing - primitive.standoff_m)
    replanned(backed)
    approach = height_m + config.approach_clearance_m
    for xy in (placement.start_xy, backed.start_xy):  # straight up, then back at that height
        arm.move(side, pose_command((*xy, approach), rpy, speed_mps=config.move_speed_mps))
    come_down(arm, side, backed.start_xy, height_m, rpy, config)


def place_candidate(candidate: Candidate, push: PushSpec, primitive: Primitive, track: TrackedObject,
                    goal: Goal) -> tuple[Placement, Goal]:
    """The placement for ``candidate`` and the goal it gives (`workers.executor.contacts.push_from_contact`; the
    request's ``goal`` where the rule placed the hand itself)."""
    if candidate.placement is not None:
        return candidate.placement, goal
    direction, goal_xy, goal_theta = push_from_contact(push, track.footprint, track.object.xy, track.object.theta_rad,
                                                       candidate.contact_xy)
    placement = primitive.place_at(track.footprint, candidate.contact_xy, direction)
    return placement, Goal(float(goal_xy[0]), float(goal_xy[1]), goal_theta, goal.path)


def behaviour_plan(behaviour: Behaviour, behaviour_id: int, episode_id: str, side: str, track: TrackedObject,
                   placement: Placement, goal: Goal, rank: int = 0, score: float | None = None) -> BehaviourPlan:
    """The `BehaviourPlan` of a placement made from ``track`` toward ``goal`` (the ``rank``-th candidate of the
    request's contact rule, with the learner's ``score``)."""
    request = behaviour.request
    return BehaviourPlan(header=Header(frame_id="base_footprint"), behaviour_id=behaviour_id, episode_id=episode_id,
                         proxy=request.proxy, controller=request.controller, primitive=request.primitive, arm=side,
                         track_stamp_ns=track.header.stamp_ns, cluster_id=track.cluster_id, object=track.object,
                         footprint=track.footprint, contact=Point2(*map(float, placement.contact_xy)),
                         hand_start=Point2(*map(float, placement.start_xy)), heading_rad=float(placement.heading_rad),
                         gripper_width_m=float(placement.gripper_width_m), goal_x_m=goal.x_m, goal_y_m=goal.y_m,
                         goal_theta_rad=goal.theta_rad, contact_rule=request.contact, contact_rank=rank,
                         contact_score=score)


def control_record(request: BehaviourRequest, behaviour_id: int, side: str, tick: int, track: TrackedObject,
                   state: ControlState, goal: Goal, twist: HandTwist, prediction) -> ControlRecord:
    """The `ControlRecord` of one tick: the state the law saw (from ``track``'s frame), the command, the model's
    prediction (or None)."""
    stamp_ns = track.header.stamp_ns
    return ControlRecord(header=Header(frame_id="base_footprint"), behaviour_id=behaviour_id, tick=tick,
                         proxy=request.proxy, controller=request.controller, primitive=request.primitive, arm=side,
                         object=state.object, track_stamp_ns=stamp_ns, age_s=state.time_s - stamp_ns * 1e-9,
                         hand_x_m=state.hand_x_m, hand_y_m=state.hand_y_m,
                         hand_phi_rad=state.hand_phi_rad, goal_x_m=goal.x_m, goal_y_m=goal.y_m,
                         u_x_mps=twist.v_x_mps, u_y_mps=twist.v_y_mps, u_phi_radps=twist.w_phi_radps,
                         predicted=None if prediction is None else [float(v) for v in prediction])
