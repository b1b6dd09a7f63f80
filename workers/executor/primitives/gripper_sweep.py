"""Gripper sweep (ch. 3.4): the hand, fingers pointing across the push and tilted down, sweeps the object with the
flat outer face of a finger and the side of the palm."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from workers.executor.primitives import PrimitiveBase, register_primitive


@register_primitive
class GripperSweep(PrimitiveBase):
    name: ClassVar[str] = "gripper_sweep"
    kind: ClassVar[str] = "push"
    standoff_m: ClassVar[float] = 0.035
    half_width_m: ClassVar[float] = 0.04  # the palm's side around the tool frame
    gripper_width_m: ClassVar[float] = 0.0
    push_axis: ClassVar[tuple[float, float, float]] = (0.0, -1.0, 0.0)
    # The fingers point down by this much, so the wrist rides 6 cm above the fingertips. With a level hand 2-5 cm
    # over the table the forearm (9 cm thick) meets the table first: 8 of 12 level hands stopped 5-7 cm short of
    # the table on their way down, 2 of 12 pitched ones, within 1.2 cm (measured).
    pitch_rad: ClassVar[float] = 0.35

    def hand_rpy(self, heading_rad: float) -> tuple[float, float, float]:
        # Fingers pointing a quarter turn to the left of the push, pitched down about the gripper's y axis (which
        # stays level): the gripper's -y face leads, upright.
        return (0.0, self.pitch_rad, heading_rad + math.pi / 2)

    def hand_height_m(self, object_height_m: float) -> float:
        return float(np.clip(0.5 * object_height_m, 0.02, 0.05))
