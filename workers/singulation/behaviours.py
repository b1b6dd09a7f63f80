"""Choosing the push behaviour and the arm for an abstract push (ch. 2.2.4).

The behaviour follows from the push's start and heading (robot frame, x away from the robot, heading 0 straight
away from it), by the thesis's rule:

* ``overhead_pull`` for headings pointing toward the robot's torso, |heading| > 0.525 pi (the original's);
* ``overhead_push`` for starts close to the robot, x < ``overhead_x_m``, where the arm has no room between torso
  and object;
* ``gripper_sweep`` for lateral headings, |heading| >= ``lateral_rad`` (pi / 3) from straight ahead;
* ``fingertip_push`` otherwise.

The original's "close" was x < 0.55 m for the real PR2; ours is 0.70 m, measured on the simulated PR2 with 8 cm
pushes on an empty table from x = 0.50 to 0.74 m (both arms, block height, `pushlab run singulate`'s hand heights):
the fingertip push's forearm meets the table on the way down (``blocked``) or stops short for every start nearer
than 0.70 m, and the sweep likewise (or is out of reach) for every start but 0.74 m toward -y; the overhead push
and pull carried out every push from 0.50 to 0.70 m (the push facing the robot stopping short beyond 0.56 m, which
is why those go to the pull). After the chosen behaviour's arms, the overhead hand (push, or pull toward the torso)
is the last resort on both arms.

The arm: the one that pushes away from its side (the right arm pushes toward +y, the left toward -y: the hand
comes from the arm's own side and the arm stays out of the rest of the scene); for pushes nearly straight ahead or
back (|sin heading| < ``lateral_sin``) the arm on the start's side. The other arm is the second choice, for when the
first cannot reach (the decision "based on workspace limits of the arms": the executor answers ``unreachable``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from workers.singulation.push_vectors import PushVector


@dataclass(frozen=True)
class BehaviourRules:
    """See the module docstring."""

    pull_rad: float = 0.525 * math.pi
    overhead_x_m: float = 0.70
    lateral_rad: float = math.pi / 3
    lateral_sin: float = 0.2


def push_behaviour(push: PushVector, rules: BehaviourRules = BehaviourRules()) -> str:
    """The behaviour that carries out ``push``."""
    heading = abs(math.remainder(push.heading_rad, 2 * math.pi))
    if heading > rules.pull_rad:
        return "overhead_pull"
    if push.start_xy[0] < rules.overhead_x_m:
        return "overhead_push"
    if heading >= rules.lateral_rad:
        return "gripper_sweep"
    return "fingertip_push"


def arm_order(push: PushVector, rules: BehaviourRules = BehaviourRules()) -> tuple[str, str]:
    """The arms to try for ``push``, preferred first."""
    sideways = math.sin(push.heading_rad)
    if abs(sideways) >= rules.lateral_sin:
        first = "r" if sideways > 0 else "l"
    else:
        first = "l" if push.start_xy[1] > 0 else "r"
    return (first, "r" if first == "l" else "l")


def behaviour_choices(push: PushVector, rules: BehaviourRules = BehaviourRules()) -> list[tuple[str, str]]:
    """(behaviour, arm) to try for ``push``, best first: the rule's behaviour with each arm, then the overhead hand's
    (see the module docstring)."""
    behaviour = push_behaviour(push, rules)
    overhead = "overhead_pull" if abs(math.remainder(push.heading_rad, 2 * math.pi)) > rules.pull_rad \
        else "overhead_push"
    arms = arm_order(push, rules)
    return [(behaviour, arm) for arm in arms] + ([] if behaviour == overhead else [(overhead, arm) for arm in arms])


__all__ = ["BehaviourRules", "arm_order", "behaviour_choices", "push_behaviour"]
