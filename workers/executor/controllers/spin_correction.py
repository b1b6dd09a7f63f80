"""Spin-correction control (ch. 3.2.1, eqs. 1-6): push toward the goal, slide the contact sideways against spin.

u_x = k_g e_goal_x - sin(phi_g) e_rot                                   # eq. (1)
u_y = k_g e_goal_y + cos(phi_g) e_rot                                   # eq. (2)
e_goal = (x* - x, y* - y)                                               # eqs. (3), (4)
e_rot = k_sd theta_dot - k_sp (theta_0 - theta)                         # eq. (5)
phi_g = atan2(y* - y, x* - x)                                           # eq. (6)

State (x, y, theta, theta_dot); theta_0 is the orientation at `reset`. Gains from the original implementation:
k_g = push_control_goal_gain 0.1, k_sd = push_control_spin_gain 0.1, k_sp = push_control_position_spin_gain 0.15.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from workers.executor.controllers import (ControlState, Goal, HandTwist, Limits, clip,
                                          register_controller)


@register_controller
class SpinCorrection:
    name: ClassVar[str] = "spin_correction"
    needs_theta: ClassVar[bool] = True
    primitive_kinds: ClassVar[tuple[str, ...]] = ("push",)

    def __init__(self, k_g: float = 0.1, k_sd: float = 0.1, k_sp: float = 0.15, limits: Limits = Limits()) -> None:
        self.k_g, self.k_sd, self.k_sp, self.limits = k_g, k_sd, k_sp, limits
        self.theta_0: float | None = None

    def reset(self, state: ControlState, goal: Goal) -> None:
        self.theta_0 = state.object.theta_rad

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        if state.object.theta_rad is None or state.object.theta_dot_radps is None:
            raise ValueError("spin correction needs the object's orientation and its rate (an orienting proxy)")
        if self.theta_0 is None:
            self.theta_0 = state.object.theta_rad
        e_goal = goal.xy - state.object_xy  # eqs. (3), (4)
        theta, theta_dot = state.object.theta_rad, state.object.theta_dot_radps
        e_rot = self.k_sd * theta_dot - self.k_sp * (self.theta_0 - theta)  # eq. (5)
        phi_g = math.atan2(e_goal[1], e_goal[0])  # eq. (6)
        u = np.array([self.k_g * e_goal[0] - math.sin(phi_g) * e_rot,  # eq. (1)
                      self.k_g * e_goal[1] + math.cos(phi_g) * e_rot])  # eq. (2)
        return clip(u, 0.0, self.limits)
