"""Direct goal pull (ch. 3.2.3): with the object in the gripper, move toward the goal: u = k (goal - centroid).

The gain is the original implementation's push_control_direct_goal_gain 0.15. State (x, y).
"""

from __future__ import annotations

from typing import ClassVar

from workers.executor.controllers import (ControlState, Goal, HandTwist, Limits, clip,
                                          register_controller)


@register_controller
class DirectGoalPull:
    name: ClassVar[str] = "direct_goal_pull"
    needs_theta: ClassVar[bool] = False
    primitive_kinds: ClassVar[tuple[str, ...]] = ("pull",)

    def __init__(self, k: float = 0.15, limits: Limits = Limits()) -> None:
        self.k, self.limits = k, limits

    def reset(self, state: ControlState, goal: Goal) -> None:
        pass

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        return clip(self.k * (goal.xy - state.object_xy), 0.0, self.limits)
