"""Centroid-alignment control (ch. 3.2.2, eqs. 7-13) and its wrist-turning variant (ch. 5.5.1, eq. 24).

u_x = k_gc e_goal_x + k_c e_centroid_x                                  # eq. (7)
u_y = k_gc e_goal_y + k_c e_centroid_y                                  # eq. (8)
e_centroid = T - EE                                                     # eqs. (9), (10)
T = c + m e_goal / |e_goal|                                             # eqs. (11)-(13)
m = ((EE - c) . e_goal) / |e_goal|                                      # eq. (13)

T is the point of the goal-centroid line nearest the hand. (Eqs. (11)-(12) as printed scale e_goal by m without
normalising it, which is dimensionally a length squared; the projection above is what the figure and the
original implementation compute.) State (x, y). The variant adds u_phi = -k_s theta_dot (eq. 24), turning the wrist
against the object's rotation, and needs an orientation.

Gains: the original implementation's were k_gc = push_control_contact_goal_gain 0.1 and k_c =
push_control_contact_gain 0.2. Tuned for the simulator (30 Hz control, 0.05 m/s limit) to k_gc = 0.3, k_c = 0.3 and
kept for every object: at 0.1 the goal term slows to 2 mm/s 2 cm from the goal and the push stalls before
epsilon (measured: the food box stopped at 2.1 cm; 2.0 cm within 250 ticks at 0.3). k_s = 0.9
(rotate_to_heading_hand_spin_gain, the same role in eq. 20).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.executor.controllers import (ControlState, Goal, HandTwist, Limits, clip,
                                          register_controller)


def goal_line_point(centroid: np.ndarray, goal: np.ndarray, hand: np.ndarray) -> np.ndarray:
    """T of eqs. (11)-(13): the point of the line through the centroid toward the goal nearest the hand."""
    e_goal = goal - centroid
    norm = float(np.linalg.norm(e_goal))
    if norm < 1e-9:
        return centroid.copy()
    direction = e_goal / norm
    m = float((hand - centroid) @ direction)  # eq. (13)
    return centroid + m * direction  # eqs. (11), (12)


@register_controller
class CentroidAlignment:
    name: ClassVar[str] = "centroid_alignment"
    needs_theta: ClassVar[bool] = False
    primitive_kinds: ClassVar[tuple[str, ...]] = ("push",)

    def __init__(self, k_gc: float = 0.3, k_c: float = 0.3, limits: Limits = Limits()) -> None:
        self.k_gc, self.k_c, self.limits = k_gc, k_c, limits

    def reset(self, state: ControlState, goal: Goal) -> None:
        pass

    def _linear(self, state: ControlState, goal: Goal) -> np.ndarray:
        e_goal = goal.xy - state.object_xy
        e_centroid = goal_line_point(state.object_xy, goal.xy, state.hand_xy) - state.hand_xy  # eqs. (9), (10)
        return self.k_gc * e_goal + self.k_c * e_centroid  # eqs. (7), (8)

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        return clip(self._linear(state, goal), 0.0, self.limits)


@register_controller
class CentroidAlignmentWrist(CentroidAlignment):
    name: ClassVar[str] = "centroid_alignment_wrist"
    needs_theta: ClassVar[bool] = True

    def __init__(self, k_gc: float = 0.3, k_c: float = 0.3, k_s: float = 0.9, limits: Limits = Limits()) -> None:
        super().__init__(k_gc, k_c, limits)
        self.k_s = k_s

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        if state.object.theta_dot_radps is None:
            raise ValueError("the wrist variant needs the object's rotation rate (an orienting proxy)")
        return clip(self._linear(state, goal), -self.k_s * state.object.theta_dot_radps, self.limits)  # eq. (24)
