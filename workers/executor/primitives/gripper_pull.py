"""Gripper pull (ch. 3.2.3, 3.4): open, come down over the object, close on it, pull it to the goal, release.

The grasp is across the narrow side of the footprint's minimum-area rectangle, at its centre, fingers pointing
down: the PR2's parallel fingers open to 9 cm, so the object must be narrower (the thesis placed the hand at the
footprint point nearest the goal; for a rigid object a grasp across the centre is the one that holds). The hand
stops ``grasp_depth_m`` below the object's top.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from schemas.perception import Footprint
from workers.arm.gripper import GRIPPER_MAX_WIDTH_M
from workers.executor.primitives import Placement, PrimitiveBase, register_primitive


@register_primitive
class GripperPull(PrimitiveBase):
    name: ClassVar[str] = "gripper_pull"
    kind: ClassVar[str] = "pull"
    standoff_m: ClassVar[float] = 0.0
    half_width_m: ClassVar[float] = 0.0  # grasps at the centre: no push line
    gripper_width_m: ClassVar[float] = GRIPPER_MAX_WIDTH_M
    push_axis: ClassVar[tuple[float, float, float]] = (0.0, 0.0, -1.0)  # pulling: the gripper's back leads
    grasp_depth_m: ClassVar[float] = 0.02
    close_ticks: ClassVar[int] = 20

    def place(self, footprint: Footprint, centroid: np.ndarray, goal: np.ndarray) -> Placement:
        """The rectangle's centre, the fingers closing across its narrow side."""
        centre = np.array([footprint.rectangle.centre.x, footprint.rectangle.centre.y])
        return Placement(centre, footprint.rectangle.angle_rad + math.pi / 2, self.gripper_width_m, centre)

    def hand_rpy(self, across_rad: float) -> tuple[float, float, float]:
        # Fingers down; the opening axis (the gripper's y) across the object.
        return (0.0, math.pi / 2, across_rad - math.pi / 2)

    def hand_height_m(self, object_height_m: float) -> float:
        return max(object_height_m - self.grasp_depth_m, 0.02) + 0.01  # the tool frame 1 cm above the fingertips

    def before_control(self, driver, side: str) -> None:
        for _ in range(self.close_ticks):
            driver.step(**{("right" if side == "r" else "left"): dict(gripper_width_m=0.0)})

    def after_control(self, driver, side: str) -> None:
        for _ in range(self.close_ticks):
            driver.step(**{("right" if side == "r" else "left"): dict(gripper_width_m=GRIPPER_MAX_WIDTH_M)})
