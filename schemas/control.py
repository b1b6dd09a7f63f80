"""Behaviour messages: a behaviour request and its result (the executor's service), and the per-tick control record
the learners of ch. 4 and 5 train on."""

from __future__ import annotations

import msgspec

from schemas.base import Message
from schemas.perception import Footprint, ObjectState, Point2


class BehaviourRequest(Message, kw_only=True):
    """Move the tracked object to a goal with one behaviour: proxy x controller x primitive (ch. 3).

    Attributes:
        goal_x_m: Goal position, robot frame.
        goal_y_m: Goal position.
        goal_theta_rad: Goal heading (rotate-to-heading only).
        path: Reference trajectory of the object ending at the goal (MPC); empty: the straight line.
        proxy: Perceptual proxy, by registered name.
        controller: Control law, by registered name.
        primitive: Behaviour primitive, by registered name.
        arm: ``l``, ``r`` or ``auto`` (the arm on the object's side of the robot).
        epsilon_m: Success when the object is this close to the goal.
        timeout_s: Sim time the control phase may take.
        hidden_s: Sim time the object may stay hidden under the hand (a proxy carrying it with the hand, no
            observation) before the behaviour stops (``no_object``); None: it never stops for that and runs on to
            ``timeout_s`` (the trials of consistent length of ch. 4.2, "stopped all pushing trials after five
            seconds").
        max_speed_mps: Hand speed limit of the control law.
        episode_id: The episode this behaviour is (empty: the executor numbers it ``behaviour/<n>``).
        labels: The requester's description of it (``object``, ``trial``, ``attempt``, ``seed`` ...), copied into the
            episode markers so that learners can filter the log.
        contact: How the contact point is chosen, by registered name (`workers.executor.contacts`): ``goal_ray``
            (the primitive's own placement: behind the object on the ray from the goal through its centroid),
            ``random`` (a point drawn uniformly along the tracked footprint's boundary) or ``learned`` (the point
            the contact learner scores best, ch. 4.4).
        contact_seed: Seeds the ``random`` contact's draw (the same seed draws the same point on the same outline).
        goal_past_contact_m: Straight-line pushes of ch. 4.2.1: the goal lies this far past the object's centroid
            along the vector from the contact to the centroid (``goal_x_m``, ``goal_y_m`` are then ignored).
        goal_turn_rad: Rotate-to-heading pushes of ch. 4.2.2: the goal heading is the object's tracked heading
            at the start plus this (``goal_theta_rad`` is then ignored); the hand pushes perpendicular to the side
            of the footprint's rectangle nearest the contact, inwards (Fig. 35).
    """

    schema_name = "pushlab.control.BehaviourRequest"

    goal_x_m: float
    goal_y_m: float
    goal_theta_rad: float | None = None
    path: list[Point2] = []
    proxy: str = "centroid"
    controller: str = "centroid_alignment"
    primitive: str = "fingertip_push"
    arm: str = "auto"
    epsilon_m: float = 0.02
    timeout_s: float = 60.0
    hidden_s: float | None = 3.0
    max_speed_mps: float = 0.05
    episode_id: str = ""
    labels: dict[str, str] = {}
    contact: str = "goal_ray"
    contact_seed: int = 0
    goal_past_contact_m: float | None = None
    goal_turn_rad: float | None = None


class BehaviourResult(Message, kw_only=True):
    """How a behaviour ended.

    Attributes:
        success: The object ended within epsilon of the goal.
        outcome: ``success`` or the abort reason (``no_object``, ``not_moving``, ``too_far``, ``not_between``,
            ``timeout``), ``off_goal_at_rest`` (the monitor's success, the object outside epsilon once the hand
            had left), or why it could not start (``no_placement``, ``unreachable``, ``blocked``).
        reason: Details.
        arm: The arm used.
        position_error_m: Final distance of the object from the goal as the proxy saw it: at rest, with the hand
            gone, when ``at_rest``, else on the control phase's last frame; None if it never ran.
        heading_error_rad: Final heading error (goal heading given and proxy with orientation), else None.
        start_x_m, start_y_m: The object where the control phase began.
        final_x_m, final_y_m: And where it ended.
        duration_s: Sim time of the control phase.
        ticks: Control ticks.
        retreated: The hand got back to its ready pose afterwards (False: the arm is stuck somewhere, and the next
            behaviour starts from there unless somebody puts it back).
        goal_x_m, goal_y_m, goal_theta_rad: The goal the behaviour pursued (the request's, or the one it derived
            from the contact: `BehaviourRequest.goal_past_contact_m`, ``goal_turn_rad``); None if it never placed.
        start_theta_rad, final_theta_rad: The object's tracked heading at the start of the control phase and at
            the end (at rest when ``at_rest``; proxies with an orientation).
        stopped_error_m: The distance from the goal, as tracked, on the frame the control phase stopped on.
        at_rest: The final state is from a frame taken after the hand got back to its ready pose.
    """

    schema_name = "pushlab.control.BehaviourResult"

    success: bool
    outcome: str
    reason: str = ""
    arm: str = ""
    position_error_m: float | None = None
    heading_error_rad: float | None = None
    start_x_m: float | None = None
    start_y_m: float | None = None
    final_x_m: float | None = None
    final_y_m: float | None = None
    duration_s: float = 0.0
    ticks: int = 0
    retreated: bool = True
    goal_x_m: float | None = None
    goal_y_m: float | None = None
    goal_theta_rad: float | None = None
    start_theta_rad: float | None = None
    final_theta_rad: float | None = None
    stopped_error_m: float | None = None
    at_rest: bool = False


class BehaviourPlan(Message, kw_only=True):
    """What a behaviour planned from, and what it planned (topic ``control/plan``, once per behaviour that placed
    its hand): the track and footprint it placed from, the contact, the hand's start and heading, the goal.

    Attributes:
        behaviour_id: Which behaviour (as in its control records).
        episode_id: Its episode.
        proxy, controller, primitive, arm: The behaviour (the arm resolved).
        track_stamp_ns: Sim time of the camera frame the plan was made from.
        cluster_id: The tracked cluster in that frame's `schemas.perception.Clusters`.
        object: The object's state then.
        footprint: The tracked cluster's outline then.
        contact: Where the hand meets the object: the footprint point the push starts from (pushes), the grasp
            centre (pulls).
        hand_start: The hand's start on the table.
        heading_rad: The heading the primitive's hand faces (the push direction, for pushes).
        gripper_width_m: The finger gap the hand opened to.
        goal_x_m, goal_y_m, goal_theta_rad: The goal (derived from the contact where the request asks so).
        contact_rule: How the contact was chosen (`BehaviourRequest.contact`).
        contact_rank: Which of the rule's candidates this is (0: its first choice; a later one after the hand could
            not reach the earlier ones). A behaviour whose hand could not reach its first placement publishes a
            plan for each it tried: the last is the one it executed.
        contact_score: The learner's predicted score of the contact (``learned`` only).
    """

    schema_name = "pushlab.control.BehaviourPlan"

    behaviour_id: int
    episode_id: str
    proxy: str
    controller: str
    primitive: str
    arm: str
    track_stamp_ns: int
    cluster_id: int
    object: ObjectState
    footprint: Footprint
    contact: Point2
    hand_start: Point2
    heading_rad: float
    gripper_width_m: float
    goal_x_m: float
    goal_y_m: float
    goal_theta_rad: float | None = None
    contact_rule: str = "goal_ray"
    contact_rank: int = 0
    contact_score: float | None = None


class ControlRecord(Message, kw_only=True):
    """One control tick (topic ``control/step``): what the law saw, what it commanded, what the model predicted.

    Version 2 nests the object's state in `ObjectState` (version 1 had its fields flat).

    Attributes:
        behaviour_id: Which behaviour run (the executor counts them).
        tick: The simulator tick commanded.
        proxy, controller, primitive, arm: The behaviour.
        object: The object's state from the proxy.
        track_stamp_ns: Sim time of the camera frame that state is from.
        age_s: How old that state is at this tick (sim seconds; a 15 Hz camera under 30 Hz control repeats a state
            once, 1/30 s older).
        hand_x_m, hand_y_m, hand_phi_rad: The hand.
        goal_x_m, goal_y_m: The goal.
        u_x_mps, u_y_mps, u_phi_radps: The command.
        predicted: The dynamics model's predicted next state (x_O, y_O, theta_O, x_EE, y_EE, phi_EE), model-based
            laws only.
    """

    schema_name = "pushlab.control.ControlRecord"
    schema_version = 2

    behaviour_id: int
    tick: int
    proxy: str
    controller: str
    primitive: str
    arm: str
    object: ObjectState = msgspec.field(default_factory=ObjectState)
    track_stamp_ns: int = 0
    age_s: float = 0.0
    hand_x_m: float = 0.0
    hand_y_m: float = 0.0
    hand_phi_rad: float = 0.0
    goal_x_m: float = 0.0
    goal_y_m: float = 0.0
    u_x_mps: float = 0.0
    u_y_mps: float = 0.0
    u_phi_radps: float = 0.0
    predicted: list[float] | None = None


__all__ = ["BehaviourPlan", "BehaviourRequest", "BehaviourResult", "ControlRecord"]
