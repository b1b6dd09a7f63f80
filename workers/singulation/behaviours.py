"""Choosing the push behaviour and the arm for an abstract push (ch. 2.2.4, the original's thresholds).

The behaviour follows from the push's start and heading (robot frame, x away from the robot, heading 0 straight
away from it):

* ``overhead_pull`` for headings pointing toward the robot's torso, |heading| > 0.525 pi;
* ``overhead_push`` for starts close to the robot, x < 0.55 m, where the arm has no room between torso and object;
* ``gripper_sweep`` for lateral headings, |heading| >= ``lateral_rad`` (pi / 3) from straight ahead;
* ``fingertip_push`` otherwise.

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
    overhead_x_m: float = 0.55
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
    """(behaviour, arm) to try for ``push``, best first."""
    behaviour = push_behaviour(push, rules)
    return [(behaviour, arm) for arm in arm_order(push, rules)]


__all__ = ["BehaviourRules", "arm_order", "behaviour_choices", "push_behaviour"]
