"""Overhead push (ch. 3.4): the hand comes down from above, fingers pointing at the table and opened wide, and
pushes with the fingers' flat sides: two contacts 12 cm apart, which hold a box square to the push (a single
contact, like the fingertip push, lets it turn)."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from workers.executor.primitives import PrimitiveBase, register_primitive
from workers.sim.robot import GRIPPER_MAX_WIDTH_M


@register_primitive
class OverheadPush(PrimitiveBase):
    name: ClassVar[str] = "overhead_push"
    kind: ClassVar[str] = "push"
    standoff_m: ClassVar[float] = 0.03  # the fingers' faces are 1.1 cm ahead of the tool frame's axis
    half_width_m: ClassVar[float] = 0.065  # the opened fingers' outer faces
    gripper_width_m: ClassVar[float] = GRIPPER_MAX_WIDTH_M
    push_axis: ClassVar[tuple[float, float, float]] = (0.0, 0.0, 1.0)

    def hand_rpy(self, heading_rad: float) -> tuple[float, float, float]:
        # Fixed-axis roll, pitch, yaw: pitch down a quarter turn (fingers at the table, the gripper's z axis
        # forward), then yaw to the push heading: the fingers' +z faces lead.
        return (0.0, math.pi / 2, heading_rad)

    def hand_height_m(self, object_height_m: float) -> float:
        # The tool frame 1 cm above the fingertips' end: fingertips 1.5 cm over the table, at most mid-object.
        return float(np.clip(0.5 * object_height_m + 0.01, 0.025, 0.05))
