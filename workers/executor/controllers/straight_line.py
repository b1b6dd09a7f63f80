"""Open-loop straight-line push: the hand moves at constant speed along the line from the object's start toward
the goal, fixed at `reset`; feedback only decides when to stop (monitoring). ``speed_mps`` defaults to the
original implementation's goal velocity, 0.03 m/s."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.executor.controllers import (ControlState, Goal, HandTwist, Limits, clip,
                                          register_controller)


@register_controller
class StraightLine:
    name: ClassVar[str] = "straight_line"
    needs_theta: ClassVar[bool] = False
    primitive_kinds: ClassVar[tuple[str, ...]] = ("push",)

    def __init__(self, speed_mps: float = 0.03, limits: Limits = Limits()) -> None:
        self.speed_mps, self.limits = speed_mps, limits
        self.velocity: np.ndarray | None = None

    def reset(self, state: ControlState, goal: Goal) -> None:
        offset = goal.xy - state.object_xy
        norm = float(np.linalg.norm(offset))
        self.velocity = np.zeros(2) if norm < 1e-9 else offset / norm * self.speed_mps

    def command(self, state: ControlState, goal: Goal) -> HandTwist:
        if self.velocity is None:
            self.reset(state, goal)
        return clip(self.velocity, 0.0, self.limits)
