"""Behaviours against fake ports: a point hand that follows its commands exactly and a round object it shoves
aside on contact, seen by a perception stand-in. No bus, no simulator, no renderer: what is tested is the
behaviour's sequence (reset, detect, place, control, record, retreat) and its outcomes."""

from __future__ import annotations

import math

import msgspec
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bus.codec import decode, encode
from schemas.base import Header
from schemas.control import BehaviourRequest, BehaviourResult
from schemas.geometry import Pose, Vector3
from schemas.perception import Footprint, ObjectState, Point2, Rectangle2, TrackedObject
from schemas.sim import ArmState
from workers.arm.motion import MotionFailed
from workers.executor.behaviour import (BehaviourConfig, BehaviourRejected, check_request, episode_end, episode_start,
                                         run_behaviour)
from workers.executor.primitives import make_primitive
from workers.geometry import quaternion_message, rotation_of

TICK_NS = 33_333_333
RADIUS_M = 0.04
READY = {"l": np.array([0.4, 0.3, 1.0]), "r": np.array([0.4, -0.3, 1.0])}


class World:
    """A round object of ``RADIUS_M`` on the table that a hand point closer than its radius pushes out of the way."""

    def __init__(self, x: float, y: float) -> None:
        self.xy = np.array([x, y])
        self.hand_down = False  # a hand at the object's height (the last hand that moved)

    def touch(self, hand: np.ndarray) -> None:
        self.hand_down = hand[2] <= 0.72 + 0.1
        if not self.hand_down:  # above the object
            return
        offset = self.xy - hand[:2]
        distance = float(np.linalg.norm(offset))
        if 1e-9 < distance < RADIUS_M:
            self.xy = hand[:2] + offset / distance * RADIUS_M


class FakeArm:
    """Both hands as points in lockstep: twists are followed exactly, pose moves arrive in one tick.

    Attributes:
        moves: ``(side, fields)`` of every pose move.
        commands: ``(side, fields)`` of every tick's command (None: held).
        refuse: Pose moves whose target lies within this distance of a point are refused (out of reach).
        top: A straight-line pose move down, to within this distance of a point and below this height of the hand,
            stops there (``blocked``, its distance to the target): a hand that comes down on a tall object's top.
    """

    def __init__(self, world: World) -> None:
        self.world, self.tick = world, 0
        self.hands = {side: position.copy() for side, position in READY.items()}
        self.orientations = {side: Rotation.identity() for side in "lr"}
        self.moves, self.commands = [], []
        self.refuse: tuple[np.ndarray, float] | None = None
        self.top: tuple[np.ndarray, float, float] | None = None
        self.states = {side: self._state(side) for side in "lr"}

    def _state(self, side: str) -> ArmState:
        return ArmState(header=Header(stamp_ns=self.tick * TICK_NS), tick=self.tick, joint_names=[],
                        positions_rad=[], velocities_radps=[],
                        hand=Pose(position=Vector3(*map(float, self.hands[side])),
                                  orientation=quaternion_message(self.orientations[side].as_quat())))

    def step(self, right: dict | None = None, left: dict | None = None) -> dict[str, ArmState]:
        self.tick += 1
        for side, fields in (("l", left), ("r", right)):
            self.commands.append((side, fields))
            if fields and "v_x_mps" in fields:
                self.hands[side][:2] += np.array([fields["v_x_mps"], fields["v_y_mps"]]) * TICK_NS * 1e-9
                turn = Rotation.from_euler("z", fields.get("w_z_radps", 0.0) * TICK_NS * 1e-9)
                self.orientations[side] = turn * self.orientations[side]
                self.world.touch(self.hands[side])
        self.states = {side: self._state(side) for side in "lr"}
        return self.states

    def move(self, side: str, fields: dict) -> ArmState:
        self.moves.append((side, fields))
        if fields.get("ready"):
            target = READY[side]
        else:
            position = fields["pose"].position
            target = np.array([position.x, position.y, position.z])
            self.orientations[side] = rotation_of(fields["pose"].orientation)
        if self.refuse is not None and np.linalg.norm(target[:2] - self.refuse[0]) < self.refuse[1]:
            raise MotionFailed(f"arm {side}: out of reach", "rejected")
        if (self.top is not None and not fields.get("joint_space") and target[2] < self.top[2]
                and target[2] < self.hands[side][2] and np.linalg.norm(target[:2] - self.top[0]) < self.top[1]):
            stop = min(self.top[2], float(self.hands[side][2]))
            self.hands[side] = np.array([target[0], target[1], stop])
            self.step()
            raise MotionFailed(f"arm {side} blocked", "blocked", stop - float(target[2]))
        self.hands[side] = target.astype(float)
        self.world.touch(self.hands[side])
        return self.step()[side]


class FakePerception:
    """The object as a proxy sees it: exact, with its footprint, except on the ticks listed in ``hidden`` (where,
    as the tracker does, the track repeats the last estimate, not detected; ``carried``: the object where it is,
    carried with the hand that hides it, as the ``registered_model`` proxy's track), and off by ``bias_under_hand``
    (x, y) while a hand is down at the object."""

    def __init__(self, world: World, hidden: set[int] = frozenset(), present: bool = True,
                 every_ticks: int = 1, height_m: float = 0.06, bias_under_hand=(0.0, 0.0),
                 carried: bool = False) -> None:
        self.world, self.hidden, self.present, self.every_ticks = world, hidden, present, every_ticks
        self.carried = carried
        self.height_m, self.bias_under_hand = height_m, np.asarray(bias_under_hand, dtype=float)
        self.resets: list[list[str] | None] = []
        self.last = ObjectState()

    def reset(self, proxies: list[str] | None = None) -> None:
        self.resets.append(proxies)

    def track(self, proxy: str, stamp_ns: int) -> TrackedObject:
        tick = round(stamp_ns / TICK_NS) // self.every_ticks * self.every_ticks  # the newest camera frame's
        stamp_ns = tick * TICK_NS
        if self.present and tick in self.hidden and self.carried:
            self.last = ObjectState(x_m=float(self.world.xy[0]), y_m=float(self.world.xy[1]))
            return TrackedObject(header=Header(stamp_ns=stamp_ns), proxy=proxy, detected=False, hidden_by_hand=True,
                                 reason="hidden by the hand", object=self.last)
        if not self.present or tick in self.hidden:
            return TrackedObject(header=Header(stamp_ns=stamp_ns), proxy=proxy, detected=False, reason="hidden",
                                 object=self.last)
        x, y = self.world.xy + (self.bias_under_hand if self.world.hand_down else 0.0)
        angles = np.linspace(0, 2 * math.pi, 16, endpoint=False)
        boundary = [Point2(float(x + RADIUS_M * math.cos(a)), float(y + RADIUS_M * math.sin(a))) for a in angles]
        footprint = Footprint(boundary=boundary, rectangle=Rectangle2(centre=Point2(float(x), float(y)),
                                                                      length_m=0.08, width_m=0.08, angle_rad=0.0),
                              height_m=self.height_m)
        self.last = ObjectState(x_m=float(x), y_m=float(y))
        return TrackedObject(header=Header(stamp_ns=stamp_ns), proxy=proxy, detected=True, object=self.last,
                             footprint=footprint)


def _run(request: BehaviourRequest, world: World, perception: FakePerception | None = None, plans: list | None = None,
         config: BehaviourConfig = BehaviourConfig()):
    arm, records = FakeArm(world), []
    perception = perception or FakePerception(world)
    result = run_behaviour(check_request(request), arm, perception, config, behaviour_id=7, episode_id="e/1",
                           on_plan=None if plans is None else plans.append, on_tick=records.append)
    return result, arm, perception, records


def test_a_push_reaches_the_goal_from_a_start_behind_the_object_and_records_every_tick():
    world = World(0.65, 0.1)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="auto", epsilon_m=0.01)
    result, arm, perception, records = _run(request, world)
    assert result.success and result.outcome == "success" and result.arm == "l", result
    assert np.linalg.norm(world.xy - (0.65, -0.1)) < 0.011  # the fake object is there in truth too
    assert perception.resets == [["centroid"]]  # perception tracks the behaviour's proxy only
    above, down = arm.moves[0][1], arm.moves[1][1]
    assert above["joint_space"] and above["pose"].position.z > down["pose"].position.z
    start = np.array([down["pose"].position.x, down["pose"].position.y])
    assert start[1] > 0.1 + RADIUS_M and abs(start[0] - 0.65) < 1e-6  # behind the object on the goal's ray
    assert arm.moves[-1] == ("l", dict(ready=True, joint_space=True)) and result.retreated
    assert len(records) == result.ticks and all(r.behaviour_id == 7 and r.arm == "l" for r in records)
    assert records[0].object.y_m == pytest.approx(0.1) and records[-1].object.y_m < records[0].object.y_m
    assert all(fields is None for side, fields in arm.commands if side == "r")  # the other arm holds still


def test_a_success_seen_under_the_hand_is_judged_again_with_the_object_at_rest():
    # Under the hand the proxy says the object is 1.5 cm farther along toward the goal than it is.
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="l", epsilon_m=0.01)
    world = World(0.65, 0.1)
    result, arm, _, _ = _run(request, world, FakePerception(world, bias_under_hand=(0.0, -0.015)))
    true_error = float(np.linalg.norm(world.xy - (0.65, -0.1)))
    assert result.outcome == "off_goal_at_rest" and not result.success and result.at_rest, result
    assert result.stopped_error_m < 0.01 < true_error  # the monitor stopped on a success that was not there
    assert result.position_error_m == pytest.approx(true_error, abs=1e-6)  # at rest, seen as it is
    assert (result.final_x_m, result.final_y_m) == pytest.approx(tuple(world.xy))
    assert arm.moves[-1][1] == dict(ready=True, joint_space=True)  # judged after the hand had left
    # judged on the control phase's last frame, as the thesis did: a success
    world = World(0.65, 0.1)
    result, _, _, _ = _run(request, world, FakePerception(world, bias_under_hand=(0.0, -0.015)),
                           config=BehaviourConfig(rest_ticks=0))
    assert result.outcome == "success" and not result.at_rest and result.position_error_m < 0.01, result
    # an unbiased proxy's success stands at rest
    world = World(0.65, 0.1)
    result, _, _, _ = _run(request, world)
    assert result.outcome == "success" and result.at_rest and result.position_error_m < 0.01, result


def test_the_hand_leaves_over_the_top_of_a_tall_object_before_it_swings_back_to_its_ready_pose():
    world = World(0.65, 0.1)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="l", epsilon_m=0.01)
    result, arm, _, _ = _run(request, world, FakePerception(world, height_m=0.22))  # a sitting teddy bear
    assert result.success and arm.moves[-1][1] == dict(ready=True, joint_space=True)
    pushed_at, raised = arm.moves[1][1]["pose"].position, arm.moves[-2][1]["pose"].position
    assert raised.z == pytest.approx(0.72 + 0.22 + BehaviourConfig().retreat_above_top_m)
    assert raised.z > pushed_at.z + BehaviourConfig().approach_clearance_m  # higher than the usual clearance


def test_through_a_detection_gap_the_law_goes_on_and_only_detected_ticks_are_recorded():
    world = World(0.65, 0.1)
    hidden = set(range(8, 14))  # before contact, while the hand approaches
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="l", epsilon_m=0.01)
    result, arm, _, records = _run(request, world, FakePerception(world, hidden))
    assert result.success, result
    assert len(records) < result.ticks and not {r.tick for r in records} & {t + 1 for t in hidden}


def test_an_object_hidden_under_the_hand_stops_the_push_after_hidden_s_or_with_none_never():
    def push(hidden_s):
        world = World(0.65, 0.1)
        request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.4, proxy="centroid", controller="centroid_alignment",
                                   primitive="overhead_push", arm="l", epsilon_m=0.01, timeout_s=5.0,
                                   hidden_s=hidden_s)
        perception = FakePerception(world, hidden=set(range(20, 1000)), carried=True)  # hidden once it pushes
        return _run(request, world, perception)

    stopped, _, _, _ = push(3.0)
    assert stopped.outcome == "no_object" and 3.0 < stopped.duration_s < 4.0
    full, _, _, records = push(None)
    assert full.outcome == "timeout" and full.duration_s == pytest.approx(5.0, abs=0.05)
    assert full.position_error_m < stopped.position_error_m  # pushed on, carried with the hand
    assert records and max(r.tick for r in records) <= 20  # only ticks with a detection (a frame before) are recorded


def test_the_plan_names_the_track_the_contact_and_the_start_and_each_record_its_frame_and_age():
    world, plans = World(0.65, 0.1), []
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="l", epsilon_m=0.01)
    result, arm, _, records = _run(request, world, FakePerception(world, every_ticks=2), plans)  # a 15 Hz camera
    assert result.success and len(plans) == 1
    plan = plans[0]
    assert (plan.behaviour_id, plan.episode_id, plan.arm, plan.primitive) == (7, "e/1", "l", "overhead_push")
    assert (plan.object.x_m, plan.object.y_m) == pytest.approx((0.65, 0.1)) and plan.footprint.boundary
    assert plan.heading_rad == pytest.approx(-math.pi / 2)  # toward the goal
    assert (plan.contact.x, plan.contact.y) == pytest.approx((0.65, 0.1 + RADIUS_M), abs=1e-3)  # the far side
    down = arm.moves[1][1]["pose"].position
    assert (plan.hand_start.x, plan.hand_start.y) == pytest.approx((down.x, down.y))
    assert plan.track_stamp_ns % (2 * TICK_NS) == 0
    ages = {round(r.age_s * 30) for r in records}
    assert ages == {0, 1}  # a state is fresh on a frame's tick and one tick old on the next
    assert all(r.track_stamp_ns % (2 * TICK_NS) == 0 for r in records)


def test_episode_markers_carry_the_requesters_labels_and_the_outcome():
    request = BehaviourRequest(goal_x_m=0.7, goal_y_m=0.0, proxy="centroid", controller="mpc",
                               primitive="overhead_push", episode_id="explore/mug/3",
                               labels=dict(object="mug", trial="2", attempt="1", seed="11"))
    start = episode_start(request, 5)
    assert (start.episode_id, start.event, start.seed) == ("explore/mug/3", "start", 11)
    assert start.labels == dict(object="mug", trial="2", attempt="1", seed="11", proxy="centroid", controller="mpc",
                                primitive="overhead_push", arm="auto", behaviour_id="5")
    end = episode_end(start, BehaviourResult(success=False, outcome="timeout", arm="r"))
    assert end.event == "end" and end.labels["outcome"] == "timeout" and end.labels["arm"] == "r"
    assert end.labels["success"] == "false" and episode_end(start, None).labels["outcome"] == "failed"
    assert episode_start(BehaviourRequest(goal_x_m=0.7, goal_y_m=0.0), 9).episode_id == "behaviour/9"


def test_no_object_ends_the_behaviour_before_the_hand_moves():
    world = World(0.65, 0.1)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, controller="centroid_alignment", primitive="overhead_push")
    result, arm, _, records = _run(request, world, FakePerception(world, present=False))
    assert result.outcome == "no_object" and not result.success and not arm.moves and not records


def test_a_hand_stopped_on_a_tall_objects_top_comes_down_again_farther_back_and_pushes():
    """The fingers-down hand's wrist on a 24 cm bottle's top: the hand rises, moves back to the clearing standoff,
    gives the plan again with that start and comes down there; the push then runs."""
    world, plans = World(0.65, 0.1), []
    arm = FakeArm(world)
    # the hand stops where the wrist met a red bottle's top (measured: 9.5 cm over the table), wherever it comes
    # down within 3.5 cm of the bottle's side: at the first start, 3 cm behind its far side
    arm.top = (np.array([0.65, 0.1]), RADIUS_M + 0.035, 0.72 + 0.095)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="l", epsilon_m=0.01)
    perception = FakePerception(world, height_m=0.24)
    result = run_behaviour(check_request(request), arm, perception, BehaviourConfig(), on_plan=plans.append)
    assert result.success, result
    push = make_primitive("overhead_push")
    first, second = plans
    extra = push.clearing_standoff_m(0.24) - push.standoff_m
    assert extra > 0.03 and (second.contact.x, second.contact.y) == (first.contact.x, first.contact.y)
    assert second.hand_start.y - first.hand_start.y == pytest.approx(extra)  # farther back, against the push
    positions = [fields["pose"].position for _, fields in arm.moves if "pose" in fields]
    down_again = next(p for p in positions if abs(p.y - second.hand_start.y) < 1e-9 and p.z < 0.72 + 0.1)
    assert down_again.z == pytest.approx(0.72 + push.hand_height_m(0.24))


@pytest.mark.parametrize("primitive, height_m", [("overhead_push", 0.06), ("fingertip_push", 0.24)])
def test_a_hand_stopped_on_the_object_without_a_clearing_start_ends_blocked(primitive, height_m):
    """A short object under the fingers-down hand, or a primitive whose hand has nothing above its pushing face
    that reaches farther: no second try."""
    world, plans = World(0.65, 0.1), []
    arm = FakeArm(world)
    arm.top = (np.array([0.65, 0.1]), 0.2, 0.72 + 0.095)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, controller="centroid_alignment", primitive=primitive,
                               arm="l")
    result = run_behaviour(check_request(request), arm, FakePerception(world, height_m=height_m), BehaviourConfig(),
                           on_plan=plans.append)
    assert result.outcome == "blocked" and "blocked" in result.reason and len(plans) == 1, result
    assert result.retreated


def test_a_placement_out_of_reach_is_unreachable_and_the_hand_retreats():
    world = World(0.65, 0.1)
    arm = FakeArm(world)
    arm.refuse = (np.array([0.65, 0.1]), 0.2)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, controller="centroid_alignment", primitive="overhead_push")
    result = run_behaviour(check_request(request), arm, FakePerception(world))
    assert result.outcome == "unreachable" and "out of reach" in result.reason
    assert result.retreated and arm.moves[-1][1] == dict(ready=True, joint_space=True)


def test_a_pull_grasps_at_the_rectangle_centre_and_closes_the_fingers_before_the_control_phase():
    world = World(0.65, -0.1)
    request = BehaviourRequest(goal_x_m=0.5, goal_y_m=-0.1, controller="direct_goal_pull", primitive="gripper_pull",
                               arm="r", timeout_s=0.5)
    result, arm, _, _ = _run(request, world)
    down = arm.moves[1][1]["pose"].position
    assert (down.x, down.y) == pytest.approx((0.65, -0.1))
    closing = [fields for side, fields in arm.commands if side == "r" and fields == dict(gripper_width_m=0.0)]
    assert len(closing) == 20 and result.arm == "r"


@pytest.mark.parametrize("fields, message", [
    (dict(controller="pid"), "unknown controller"),
    (dict(proxy="hull"), "unknown proxy"),
    (dict(controller="direct_goal_pull", primitive="overhead_push"), "drives gripper_pull, not overhead_push"),
    (dict(controller="mpc", primitive="gripper_pull"), "not gripper_pull"),
    (dict(controller="rotate_to_heading", proxy="centroid"), "needs an orientation"),
    (dict(goal_x_m=math.nan), "finite"),
    (dict(hidden_s=0.0), "hidden_s must be positive and finite, or None"),
    (dict(hidden_s=math.nan), "hidden_s must be positive and finite, or None"),
])
def test_requests_are_checked_before_anything_moves(fields, message):
    with pytest.raises(BehaviourRejected, match=message):
        check_request(BehaviourRequest(**{"goal_x_m": 0.7, "goal_y_m": 0.0, **fields}))


def test_a_request_may_lift_the_hidden_object_limit_and_it_travels_in_the_message():
    request = BehaviourRequest(goal_x_m=0.7, goal_y_m=0.0, hidden_s=None)
    assert check_request(request).request.hidden_s is None
    assert decode(encode(request), BehaviourRequest).hidden_s is None
    assert BehaviourRequest(goal_x_m=0.7, goal_y_m=0.0).hidden_s == 3.0  # a request without the field: as before


def test_a_behaviour_for_a_comparison_of_proxies_has_perception_track_every_configured_proxy():
    world = World(0.65, 0.1)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="l", epsilon_m=0.01)
    perception = FakePerception(world)
    run_behaviour(check_request(request), FakeArm(world), perception, BehaviourConfig(track_every_proxy=True))
    assert perception.resets == [None]


class RestingCameraArm(FakeArm):
    """Knows whether the hand has moved since the last tick it held or pushed (a resting camera's view)."""

    def __init__(self, world: World) -> None:
        super().__init__(world)
        self.in_move, self.moved = 0, False

    def move(self, side: str, fields: dict) -> ArmState:
        self.in_move += 1
        try:
            return super().move(side, fields)
        finally:
            self.in_move -= 1
            self.moved = True

    def step(self, right: dict | None = None, left: dict | None = None) -> dict[str, ArmState]:
        if not self.in_move:
            self.moved = False
        return super().step(right, left)


class RestingCameraPerception(FakePerception):
    """A camera that takes no frame while the hand moves (as in experiment cells): until a tick without a move,
    the newest track is the one from before the moves."""

    def __init__(self, world: World, arm: RestingCameraArm) -> None:
        super().__init__(world)
        self.arm, self.newest = arm, None

    def track(self, proxy: str, stamp_ns: int) -> TrackedObject:
        if self.newest is None or not self.arm.moved:
            self.newest = super().track(proxy, stamp_ns)
        return self.newest


def test_a_control_phase_starts_from_a_frame_taken_after_the_placement():
    world = World(0.65, 0.1)
    request = BehaviourRequest(goal_x_m=0.65, goal_y_m=-0.1, proxy="centroid", controller="centroid_alignment",
                               primitive="overhead_push", arm="l", epsilon_m=0.01)
    arm, records, plans = RestingCameraArm(world), [], []
    perception = RestingCameraPerception(world, arm)
    result = run_behaviour(check_request(request), arm, perception, on_plan=plans.append, on_tick=records.append)
    assert result.success and arm.moves
    assert records[0].track_stamp_ns > plans[0].track_stamp_ns  # not the frame planned from, before the moves
    assert records[0].age_s < 0.05, records[0]  # but one of its own tick


def test_a_straight_push_at_a_random_contact_derives_its_goal_from_the_contact():
    """ch. 4.2.1: the goal 0.3 m past the centroid along the contact-to-centroid vector; the same seed, the same
    contact."""
    world, plans = World(0.65, 0.1), []
    request = BehaviourRequest(goal_x_m=0.0, goal_y_m=0.0, proxy="centroid", controller="centroid_alignment",
                               primitive="fingertips_down_push", arm="l", contact="random", contact_seed=3,
                               goal_past_contact_m=0.3, timeout_s=5.0)
    result, arm, _, _ = _run(request, world, plans=plans)
    plan = plans[-1]
    contact, centre = np.array([plan.contact.x, plan.contact.y]), np.array([plan.object.x_m, plan.object.y_m])
    assert np.linalg.norm(contact - centre) == pytest.approx(RADIUS_M, abs=2e-3)  # on the outline
    direction = (centre - contact) / np.linalg.norm(centre - contact)
    assert (plan.goal_x_m, plan.goal_y_m) == pytest.approx(tuple(centre + 0.3 * direction))
    assert (result.goal_x_m, result.goal_y_m) == (plan.goal_x_m, plan.goal_y_m) and plan.contact_rule == "random"
    assert plan.heading_rad == pytest.approx(math.atan2(direction[1], direction[0]))
    again = []
    _run(request, World(0.65, 0.1), plans=again)
    assert (again[-1].contact.x, again[-1].contact.y) == (plan.contact.x, plan.contact.y)
    other = []
    _run(msgspec.structs.replace(request, contact_seed=4), World(0.65, 0.1), plans=other)
    assert (other[-1].contact.x, other[-1].contact.y) != (plan.contact.x, plan.contact.y)


def test_a_learned_contact_pushes_at_the_best_scored_point_and_goes_on_down_the_ranking_when_out_of_reach():
    world, plans = World(0.65, 0.1), []
    asked = []

    def scorer(kind, points, centroid):  # best: the point farthest in -x (a push away from the robot)
        asked.append(kind)
        return points[:, 0]

    request = BehaviourRequest(goal_x_m=0.0, goal_y_m=0.0, proxy="centroid", controller="centroid_alignment",
                               primitive="fingertips_down_push", arm="l", contact="learned", goal_past_contact_m=0.3,
                               timeout_s=3.0)
    probe = []
    run_behaviour(check_request(request), FakeArm(World(0.65, 0.1)), FakePerception(World(0.65, 0.1)),
                  on_plan=probe.append, scorer=scorer)
    asked.clear()
    arm = FakeArm(world)
    arm.refuse = (np.array([probe[0].hand_start.x, probe[0].hand_start.y]), 0.001)  # the best point's: out of reach
    run_behaviour(check_request(request), arm, FakePerception(world), on_plan=plans.append, scorer=scorer)
    assert asked == ["straight"] and len(plans) == 2
    assert plans[0].contact.x == pytest.approx(0.65 - RADIUS_M, abs=1e-3) and plans[0].contact_rank == 0
    assert plans[1].contact_rank == 1 and plans[1].contact_score >= plans[0].contact_score
    no_learner = run_behaviour(check_request(request), FakeArm(World(0.65, 0.1)), FakePerception(World(0.65, 0.1)))
    assert no_learner.outcome == "no_placement" and "no contact learner" in no_learner.reason


def test_a_contact_whose_straight_push_goal_lies_off_the_table_is_passed_over():
    """A straight push 0.3 m past the centroid from the far side of an object 0.75 m out would put its goal at x
    0.45, less than ``goal_inside_table_m`` inside the table (its near edge at 0.42): the rule's next contacts are
    tried, and with every one off the table the behaviour ends ``no_placement``, nothing moved (measured in
    contact-eval: such pushes drove objects over the near edge, out of the camera's view)."""
    request = BehaviourRequest(goal_x_m=0.0, goal_y_m=0.0, proxy="centroid", controller="centroid_alignment",
                               primitive="fingertips_down_push", arm="l", contact="learned", goal_past_contact_m=0.3,
                               timeout_s=2.0)
    toward_robot = lambda kind, points, centroid: -points[:, 0]  # noqa: E731 (best: the far side, pushing to -x)
    config = BehaviourConfig()
    plans, world = [], World(0.75, 0.1)
    result = run_behaviour(check_request(request), FakeArm(world), FakePerception(world), config,
                           on_plan=plans.append, scorer=toward_robot)
    assert result.outcome != "no_placement" and len(plans) == 1, result
    plan = plans[0]
    assert plan.contact_rank > 0 and not config.off_table((plan.goal_x_m, plan.goal_y_m))
    assert plan.goal_x_m < 0.75  # still a push toward the robot: the best-ranked contact whose goal stays on
    world = World(0.65, 0.1)
    arm = FakeArm(world)
    off = run_behaviour(check_request(request), arm, FakePerception(world), config, scorer=toward_robot)
    assert off.outcome == "no_placement" and "off the table" in off.reason and not arm.moves
    assert not config.off_table((0.65, 0.1)) and config.off_table((0.35, 0.1)) and config.off_table((0.65, 0.62))


def test_the_behaviours_table_is_the_simulators():
    from workers.sim.scene import SceneConfig
    scene, config = SceneConfig(), BehaviourConfig()
    assert config.table_x_m == pytest.approx((scene.table_front_x_m, scene.table_front_x_m + scene.table_depth_m))
    assert config.table_y_m == pytest.approx((-scene.table_width_m / 2, scene.table_width_m / 2))
    assert config.table_height_m == scene.table_height_m


def test_a_rotate_push_starts_square_to_the_nearest_rectangle_side_and_turns_the_goal_heading():
    """ch. 4.2.2 and Fig. 35: the goal heading the start's plus pi; the law turns the wrist itself."""
    world, plans = World(0.65, 0.1), []
    request = BehaviourRequest(goal_x_m=0.0, goal_y_m=0.0, proxy="bounding_box", controller="rotate_to_heading",
                               primitive="overhead_push", arm="l", contact="random", contact_seed=1,
                               goal_turn_rad=math.pi, timeout_s=2.0)

    class Oriented(FakePerception):
        def track(self, proxy, stamp_ns):
            track = super().track(proxy, stamp_ns)
            track.object.theta_rad, track.object.theta_dot_radps = 0.2, 0.0
            return track

    result, arm, _, records = _run(request, world, Oriented(world), plans)
    plan = plans[-1]
    assert plan.goal_theta_rad == pytest.approx(0.2 + math.pi) and result.goal_theta_rad == plan.goal_theta_rad
    assert result.start_theta_rad == 0.2
    # the fake's rectangle is axis-aligned: the push is along one of the axes, into the object
    assert min(abs(math.sin(plan.heading_rad)), abs(math.cos(plan.heading_rad))) == pytest.approx(0.0, abs=1e-9)
    assert all(r.u_phi_radps == 0.0 for r in records)  # theta_dot 0: eq. (20) asks no turn, the goal is not faced


def test_the_final_heading_error_is_the_angle_between_goal_and_heading_in_0_pi():
    """A continuous heading turned the other way (0.2 -> -0.3 rad, the goal 0.2 + pi) is pi - 0.5 from the goal,
    not |goal - final| = pi + 0.5: the error the true one is compared with."""
    world = World(0.65, 0.1)
    request = BehaviourRequest(goal_x_m=0.0, goal_y_m=0.0, proxy="bounding_box", controller="rotate_to_heading",
                               primitive="overhead_push", arm="l", contact="random", contact_seed=1,
                               goal_turn_rad=math.pi, timeout_s=2.0)

    class TurningBack(FakePerception):
        tracks = 0

        def track(self, proxy, stamp_ns):
            track = super().track(proxy, stamp_ns)
            self.tracks += 1
            track.object.theta_rad, track.object.theta_dot_radps = (0.2 if self.tracks <= 2 else -0.3), 0.0
            return track

    result, _, _, _ = _run(request, world, TurningBack(world), [])
    assert result.start_theta_rad == 0.2 and result.final_theta_rad == -0.3
    assert result.heading_error_rad == pytest.approx(math.pi - 0.5)


@pytest.mark.parametrize("fields, message", [
    (dict(contact="nearest"), "unknown contact rule"),
    (dict(goal_past_contact_m=0.3), "goal_ray"),
    (dict(contact="random", goal_turn_rad=math.nan), "finite"),
])
def test_contact_requests_are_checked(fields, message):
    with pytest.raises(BehaviourRejected, match=message):
        check_request(BehaviourRequest(goal_x_m=0.6, goal_y_m=0.0, **fields))
