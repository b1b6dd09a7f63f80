"""Overhead push (ch. 3.4): the hand comes down from above, fingers pointing at the table, and pushes with the
fingers' flat sides. Opened, the fingers make two contacts up to 11 cm apart, which hold a box square to the push
(a single contact, like the fingertip push, lets it turn). The gap between them is the object's width across the
push less ``finger_overlap_m`` each side, so both fingers meet it: opened wide over a narrower object the fingers
passed either side of it (a 4.4 cm pill bottle stood untouched while the hand went 12 cm past it, hidden under the
hand; measured), and half the ch. 3 and ch. 5 objects are under 9 cm across one side.

The wrist stays above the hand (the thesis's primitive), so on an object taller than the fingers the hand's upper
parts meet it: the palm, the wrist and the forearm where it leaves the wrist, which reach farther ahead than the
fingers' faces (`HAND_ABOVE_FINGERS`), and may come down on its top: measured at `0dc7108`, with the standoff of
3 cm, the wrist and the forearm came down on a 24 cm red bottle's top, and both of its fingers-down pushes stopped
4.7 cm above their start, every time. When the hand stops so, the executor comes down again far enough back for
them to clear the object (`clearing_standoff_m`). Not at first: a hand that starts farther back pushes air for
longer, and the plan-once controller, whose naive model moves the object with the hand from the first tick, stops
short by as much (measured at `3c0eff1`, starting every push on the 14 cm large vitamins 4.3 cm back rather than
3 cm, in compare-controllers: 1 of 10 open-loop trials within 2 cm in truth, against 8 at 3 cm; no push on it had
stopped on the way down). Where the forearm leads the push (toward the arm's own shoulder) it lies over the object
16-23 cm ahead of the hand, and no standoff lets the hand down beside a tall object: such a placement still ends
``blocked``."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from workers.arm.gripper import GRIPPER_MAX_WIDTH_M
from workers.executor.primitives import PrimitiveBase, register_primitive

# How far the fingers-down hand's parts above the fingers reach ahead of the tool frame's axis (the fingers' faces
# reach 1.1 cm): (a height above the tool frame, m; how far ahead the parts that begin above it reach, at most, m):
# an object whose top is higher meets them. From the PR2 model's collision shapes over 138 placements of either arm
# at 12 headings, the tool frame 5 cm over the table (`tests/unit/workers/sim/test_overhead_hand.py` checks them in
# 5 mm steps): the palm from 5.5 cm up, 2.4 cm ahead; the wrist from 15 cm up, 4.6 cm; the forearm where it leaves
# the wrist, in the placements where it trails the push, 3.7 cm ahead from 8.5 cm up, 5.2 cm from 11.5 cm, 5.8 cm
# from 13 cm and 6.1 cm from 17.5 cm (where it leads the push, toward the arm's own shoulder, it reaches 16-23 cm
# ahead from 14 cm up).
HAND_ABOVE_FINGERS = ((0.05, 0.024), (0.085, 0.038), (0.115, 0.052), (0.13, 0.062))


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
    clearance_m: ClassVar[float] = 0.005  # between the object and the hand's parts above the fingers, coming down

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

    def clearing_standoff_m(self, object_height_m: float) -> float:
        """``standoff_m``, or, when the object's top reaches a part of the hand above the fingers that reaches
        farther ahead (`HAND_ABOVE_FINGERS`, with the tool frame at `hand_height_m`), far enough back for that part
        to clear it by ``clearance_m``."""
        above_tool = object_height_m - self.hand_height_m(object_height_m)
        return max([self.standoff_m] + [ahead + self.clearance_m for begins, ahead in HAND_ABOVE_FINGERS
                                        if above_tool > begins])
