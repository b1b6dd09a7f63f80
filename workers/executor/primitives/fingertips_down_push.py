"""Fingertips-down push (ch. 4.2.1, Fig. 29): the hand of the straight-line pushes of contact learning. The closed
gripper points down at the table, as in the overhead push, and the closed fingers' broad side pushes: one narrow
contact, so where it meets the object is what decides how the object moves (the opened overhead push spans the
object with two contacts and holds it square whatever the contact). The thesis calls it a slightly modified
fingertip push; its low fingertips push low-profile objects."""

from __future__ import annotations

from typing import ClassVar

from workers.executor.primitives import register_primitive
from workers.executor.primitives.overhead_push import OverheadPush


@register_primitive
class FingertipsDownPush(OverheadPush):
    name: ClassVar[str] = "fingertips_down_push"
    gripper_width_m: ClassVar[float] = 0.0
    half_width_m: ClassVar[float] = OverheadPush.finger_thickness_m  # the two closed fingers side by side

    def hand_for(self, across_m: float) -> tuple[float, float]:
        return self.gripper_width_m, self.half_width_m
