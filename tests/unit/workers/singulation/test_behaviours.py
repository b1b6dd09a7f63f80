"""Push behaviour and arm choice (ch. 2.2.4): pull toward the torso, overhead close to the robot (x < 0.70 m on the
simulated PR2), sweep for lateral pushes, fingertip otherwise; the arm that pushes away from its side first, the
overhead hand last."""

import math

import numpy as np

from workers.singulation.behaviours import arm_order, behaviour_choices, push_behaviour
from workers.singulation.push_vectors import PushVector


def _push(x, y, heading):
    return PushVector(0, 0, "A", np.array([x, y]), heading, 0.1, 1.0)


def test_the_behaviour_follows_the_start_and_heading_by_the_originals_thresholds():
    assert push_behaviour(_push(0.72, 0.0, 0.0)) == "fingertip_push"
    assert push_behaviour(_push(0.72, 0.0, math.pi / 2)) == "gripper_sweep"
    assert push_behaviour(_push(0.72, 0.0, -math.pi / 2)) == "gripper_sweep"
    assert push_behaviour(_push(0.72, 0.0, 0.53 * math.pi)) == "overhead_pull"  # past 0.525 pi: toward the torso
    assert push_behaviour(_push(0.72, 0.0, -math.pi)) == "overhead_pull"
    assert push_behaviour(_push(0.65, 0.0, 0.0)) == "overhead_push"  # little room between torso and object
    assert push_behaviour(_push(0.65, 0.0, math.pi / 2)) == "overhead_push"
    assert push_behaviour(_push(0.65, 0.0, math.pi)) == "overhead_pull"  # the pull rule comes first


def test_the_arm_that_pushes_away_from_its_side_comes_first_and_the_other_second():
    assert arm_order(_push(0.65, 0.0, math.pi / 2)) == ("r", "l")  # toward +y: the right arm, from its side
    assert arm_order(_push(0.65, 0.0, -math.pi / 2)) == ("l", "r")
    assert arm_order(_push(0.65, 0.1, 0.0)) == ("l", "r")  # straight ahead: the arm on the start's side
    assert arm_order(_push(0.65, -0.1, math.pi)) == ("r", "l")
    assert behaviour_choices(_push(0.72, 0.0, math.pi / 2)) == [("gripper_sweep", "r"), ("gripper_sweep", "l"),
                                                               ("overhead_push", "r"), ("overhead_push", "l")]
    assert behaviour_choices(_push(0.65, 0.0, math.pi)) == [("overhead_pull", "r"), ("overhead_pull", "l")]
