"""Fingertip push (ch. 3.4): the closed fingers point along the push, pitched down, and their tips push."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from workers.executor.primitives import PrimitiveBase, register_primitive


@register_primitive
class FingertipPush(PrimitiveBase):
    name: ClassVar[str] = "fingertip_push"
    kind: ClassVar[str] = "push"
    standoff_m: ClassVar[float] = 0.04  # the fingertips reach 1 cm past the tool frame
    half_width_m: ClassVar[float] = 0.015  # the closed fingertips
    gripper_width_m: ClassVar[float] = 0.0
    push_axis: ClassVar[tuple[float, float, float]] = (1.0, 0.0, 0.0)
    pitch_rad: ClassVar[float] = 0.35

    def hand_rpy(self, heading_rad: float) -> tuple[float, float, float]:
        return (0.0, self.pitch_rad, heading_rad)

    def hand_height_m(self, object_height_m: float) -> float:
        return float(np.clip(0.7 * object_height_m, 0.03, 0.06))
