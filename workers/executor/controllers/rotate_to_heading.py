"""Rotate to heading (ch. 4.2.2, eqs. 19-20): push forward in the gripper frame, turn the wrist with the object.

u_x[k+1] = sigma_g |theta* - theta[k]|     (forward, along the hand's heading phi)   # eq. (19)
u_w[k+1] = -sigma_s theta_dot[k]           (about the palm's axis, which points down)  # eq. (20)

It does not force a rotation; it pushes through the contact and follows the object's turn. sigma_g = 0.1 and
sigma_s = 0.9 as the thesis sets them; the forward speed is capped at max_heading_push_u_x 0.03 m/s (original).

Eq. (20)'s sign belongs to the gripper's frame. The original (`rotateHeadingControllerPalm`) commands
``angular.x = -k theta_dot`` in the palm link's frame. In the overhead push the palm is pitched by pi/2, so that
axis points down at the table. About the table's vertical, the axis of every command here, the wrist therefore
turns by +sigma_s theta_dot: with the object, as the thesis says ("follows the dynamics of the object rotating the
robot's wrist", Fig. 34). Up to `fbfdd3a` it turned against the object. Measured at that commit on the same 15
rotate pushes with either sign (the toothpaste 8, the large brush 7), the two turned the objects alike: a mean net
turn in truth of 0.34 and 0.70 rad turning against them, 0.29 and 0.59 rad turning with them.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from workers.executor.controllers import (ControlState, Goal, HandTwist, Limits, clip,
                                          register_controller)


@register_controller
class RotateToHeading:
    name: ClassVar[str] = "rotate_to_heading"
    needs_theta: ClassVar[bool] = True
    primitive_kinds: ClassVar[tuple[str, ...]] = ("push",)
    steers_wrist: ClassVar[bool] = True  # eq. (20) follows the object's turn: the hand must not turn to a goal

    def __init__(self, sigma_g: float = 0.1, sigma_s: float = 0.9, max_forward_mps: float = 0.03,
                 limits: Limits = Limits()) -> None:
        self.sigma_g, self.sigma_s, self.max_forward_mps, self.limits = sigma_g, sigma_s, max_forward_mps, limits

    def reset(self, state: ControlState, goal: Goal) -> None:
        if goal.theta_rad is None:
            raise ValueError("rotate to heading needs a goal heading (Goal.theta_rad)")

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        if state.object.theta_rad is None or state.object.theta_dot_radps is None or goal.theta_rad is None:
            raise ValueError("rotate to heading needs the object's orientation, its rate and a goal heading")
        forward = min(self.sigma_g * abs(goal.theta_rad - state.object.theta_rad), self.max_forward_mps)  # eq. (19)
        heading = state.hand_phi_rad
        v = forward * np.array([math.cos(heading), math.sin(heading)])
        return clip(v, self.sigma_s * state.object.theta_dot_radps, self.limits)  # eq. (20), in the table's frame
