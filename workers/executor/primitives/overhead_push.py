"""Overhead push (ch. 3.4): the hand comes down from above, fingers pointing at the table, and pushes with the
fingers' flat sides. Opened, the fingers make two contacts up to 11 cm apart, which hold a box square to the push
(a single contact, like the fingertip push, lets it turn). The gap between them is the object's width across the
push less ``finger_overlap_m`` each side, so both fingers meet it: opened wide over a narrower object the fingers
passed either side of it (a 4.4 cm pill bottle stood untouched while the hand went 12 cm past it, hidden under the
hand; measured), and half the ch. 3 and ch. 5 objects are under 9 cm across one side."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from workers.arm.gripper import GRIPPER_MAX_WIDTH_M
from workers.executor.primitives import PrimitiveBase, register_primitive


@register_primitive
class OverheadPush(PrimitiveBase):
    name: ClassVar[str] = "overhead_push"
    kind: ClassVar[str] = "push"
    standoff_m: ClassVar[float] = 0.03  # the fingers' faces are 1.1 cm ahead of the tool frame's axis
    half_width_m: ClassVar[float] = 0.065  # the opened fingers' outer faces
    gripper_width_m: ClassVar[float] = GRIPPER_MAX_WIDTH_M
    push_axis: ClassVar[tuple[float, float, float]] = (0.0, 0.0, 1.0)
    finger_thickness_m: ClassVar[float] = 0.02  # from a finger's inner face to its outer face
    finger_overlap_m: ClassVar[float] = 0.015

    def hand_for(self, across_m: float) -> tuple[float, float]:
        gap = float(np.clip(across_m - 2 * self.finger_overlap_m, 0.0, self.gripper_width_m))
        return gap, gap / 2 + self.finger_thickness_m

    def hand_rpy(self, heading_rad: float) -> tuple[float, float, float]:
        # Fixed-axis roll, pitch, yaw: pitch down a quarter turn (fingers at the table, the gripper's z axis
        # forward), then yaw to the push heading: the fingers' +z faces lead.
        return (0.0, math.pi / 2, heading_rad)

    def hand_height_m(self, object_height_m: float) -> float:
        # The tool frame 1 cm above the fingertips' end: fingertips 1.5 cm over the table, at most mid-object.
        return float(np.clip(0.5 * object_height_m + 0.01, 0.025, 0.05))
