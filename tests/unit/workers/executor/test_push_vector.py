"""Abstract push vectors carried out open loop (ch. 2.2.4) against the fake arm of the behaviour tests: the hand
comes down its standoff behind the start, moves the push's length along it and retreats up and aside, off the
scene; a start out of reach is
``unreachable`` without the hand coming down, an end out of reach too (the hand goes back); the pull comes from above the object, facing away from the robot."""

import math

import numpy as np
import pytest

from schemas.planning import PushRequest
from tests.unit.workers.executor.test_behaviour import FakeArm, World
from workers.arm.motion import MotionFailed
from workers.executor.behaviour import BehaviourConfig
from workers.executor.push_vector import ASIDE_XY, PushRejected, check_push, run_push
from workers.geometry import rotation_of


def _positions(arm):
    return [np.array([f["pose"].position.x, f["pose"].position.y, f["pose"].position.z]) for _, f in arm.moves
            if "pose" in f]


def test_a_fingertip_push_moves_its_length_along_the_heading_and_retreats():
    arm = FakeArm(World(0.64, 0.0))
    result = run_push(PushRequest(start_x_m=0.6, start_y_m=0.0, heading_rad=0.0, length_m=0.1, arm="l",
                                  behaviour="fingertip_push"), arm)
    assert result.outcome == "pushed" and result.arm == "l" and result.retreated
    corner, above, down, end, up, aside = _positions(arm)
    assert corner[:2] == pytest.approx(ASIDE_XY["l"]) and arm.moves[0][1]["joint_space"]  # off the scene first,
    assert corner[2] == pytest.approx(above[2]) and not arm.moves[1][1].get("joint_space")  # then over it
    assert above[:2] == pytest.approx([0.56, 0.0]) and down[:2] == pytest.approx([0.56, 0.0])  # 4 cm standoff
    assert above[2] > down[2] and end[:2] == pytest.approx([0.70, 0.0]) and up[2] >= above[2]
    assert aside[:2] == pytest.approx(ASIDE_XY["l"]) and aside[2] == pytest.approx(up[2])  # off the scene, then
    # the ready pose
    assert result.pushed_m == pytest.approx(0.14)  # the standoff and the length
    assert arm.moves[-1][1].get("ready") and result.end_stamp_ns == arm.states["l"].header.stamp_ns


def test_a_start_out_of_reach_is_unreachable_and_the_hand_goes_back_without_coming_down():
    arm = FakeArm(World(0.9, 0.0))
    arm.refuse = (np.array([0.86, 0.0]), 0.05)
    result = run_push(PushRequest(start_x_m=0.9, start_y_m=0.0, heading_rad=0.0, length_m=0.1, arm="r"), arm)
    assert result.outcome == "unreachable" and result.retreated and np.allclose(arm.hands["r"], [0.4, -0.3, 1.0])
    assert min(p[2] for p in _positions(arm)) > 0.72 + 0.1  # never near the table


def test_a_push_whose_end_is_out_of_reach_is_unreachable_and_the_hand_goes_back():
    arm = FakeArm(World(0.64, 0.0))
    arm.refuse = (np.array([0.70, 0.0]), 0.01)  # the push's end
    result = run_push(PushRequest(start_x_m=0.6, start_y_m=0.0, heading_rad=0.0, length_m=0.1, arm="l",
                                  behaviour="overhead_push"), arm)
    assert result.outcome == "unreachable" and result.pushed_m == 0.0 and "out of reach" in result.reason
    assert result.retreated and arm.moves[-1][1].get("ready")


def test_the_overhead_pull_comes_from_above_the_object_facing_away_from_the_robot():
    arm = FakeArm(World(0.5, 0.0))
    config = BehaviourConfig()
    result = run_push(PushRequest(start_x_m=0.75, start_y_m=0.0, heading_rad=math.pi, length_m=0.1, arm="l",
                                  behaviour="overhead_pull", object_height_m=0.12), arm, config)
    assert result.outcome == "pushed"
    _, above, down, end, _, _ = _positions(arm)
    assert above[2] >= config.table_height_m + 0.12 + 0.05 and above[0] > 0.75  # beyond the object, over it
    assert end[0] == pytest.approx(0.75 - 0.1)
    facing = rotation_of(arm.moves[0][1]["pose"].orientation).apply([0.0, 0.0, 1.0])  # the overhead hand's push axis
    assert facing[0] > 0.9  # pointing away from the robot while it draws toward it


@pytest.mark.parametrize("fields, message", [(dict(behaviour="kick"), "unknown push behaviour"),
                                             (dict(arm="both"), "unknown arm"),
                                             (dict(length_m=float("nan")), "finite"),
                                             (dict(length_m=0.0), "positive")])
def test_bad_push_requests_are_rejected(fields, message):
    request = PushRequest(**{**dict(start_x_m=0.6, start_y_m=0.0, heading_rad=0.0, length_m=0.1), **fields})
    with pytest.raises(PushRejected, match=message):
        check_push(request)


class WristAtItsLimitArm(FakeArm):
    """The raise after the push (the fifth pose move: corner, above, down, end, up) ends ``distance_m`` short of
    its target and reports itself ``blocked``, as the arm does when the wrist, flexed to its limit, keeps the
    hand's orientation off."""

    def __init__(self, world: World, distance_m: float) -> None:
        super().__init__(world)
        self.distance_m = distance_m

    def move(self, side: str, fields: dict):
        state = super().move(side, fields)
        if len(self.moves) == 5:
            raise MotionFailed(f"arm {side} blocked, {self.distance_m:.3f} m from its target", "blocked",
                               self.distance_m)
        return state


@pytest.mark.parametrize("distance_m, goes_aside", [(0.001, True), (0.03, False)])
def test_a_raise_blocked_at_its_height_still_moves_the_hand_aside(distance_m, goes_aside):
    arm = WristAtItsLimitArm(World(0.64, 0.0), distance_m)
    result = run_push(PushRequest(start_x_m=0.6, start_y_m=0.0, heading_rad=0.0, length_m=0.1, arm="l",
                                  behaviour="fingertip_push"), arm)
    assert result.outcome == "pushed" and result.retreated and arm.moves[-1][1].get("ready")
    after_the_raise = _positions(arm)[5:]
    assert any(np.allclose(p[:2], ASIDE_XY["l"]) for p in after_the_raise) == goes_aside
