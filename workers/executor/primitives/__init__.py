"""Behaviour primitives (ch. 3.4, 2.2.4): where the hand goes against the object and how it is taken away again.

A primitive is a class with a ``name``, registered with `register_primitive`; every module of this package is
imported when the registry is first used, so adding one is adding a file. Its ``kind`` (``push`` or ``pull``) says
which control laws can drive it (each law lists the kinds it drives). A primitive owns its placement: ``place(
footprint, centroid, goal)`` gives the hand's start on the table, the heading it faces and its gripper width. The
default, for pushes, starts on the ray from the goal through the object's centroid, beyond the far side of its
footprint (`push_start`); the pull grasps across the footprint's rectangle at its centre. ``place_at(footprint,
contact, direction)`` puts the hand at a chosen contact instead (ch. 4: `workers.executor.contacts`), ``standoff_m``
behind it, facing ``direction``. Each primitive also gives
the hand's orientation for a heading (``hand_rpy``), the hand-frame axis that faces the push (``push_axis``: the
hand's heading phi is this axis's heading), its height over the table for an object's height (``hand_height_m``),
how far from the contact the hand starts (``standoff_m``), how far its pushing face reaches either side of the push
line (``half_width_m``) and its gripper width (``gripper_width_m``); a primitive whose hand depends on how wide the
object is across the push (`width_across`) overrides ``hand_for``, and one whose hand has parts above its pushing
face that reach farther ahead, which come down on a tall object's top, gives the standoff that clears them
(``clearing_standoff_m``: the executor comes down there when the hand stopped on the object). It may add steps
before and after the control phase (``before_control``, ``after_control``: the pull's grasp and release) on the arm
port (`workers.executor.behaviour.ArmPort`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np

from schemas.perception import Footprint
from workers.registry import Registry


@dataclass(frozen=True)
class Placement:
    """Where a primitive puts the hand before the control phase.

    Attributes:
        start_xy: The hand's start on the table, (x, y) metres, robot frame.
        heading_rad: The heading the primitive's hand faces (`Primitive.hand_rpy`'s argument).
        gripper_width_m: The finger gap to open to.
        contact_xy: Where the hand meets the object: the footprint point a push starts from, a grasp's centre.
    """

    start_xy: np.ndarray
    heading_rad: float
    gripper_width_m: float
    contact_xy: np.ndarray

    def backed_off(self, extra_m: float) -> Placement:
        """The same placement with the hand's start ``extra_m`` farther back from the contact, against its
        heading."""
        back = extra_m * np.array([math.cos(self.heading_rad), math.sin(self.heading_rad)])
        return Placement(np.asarray(self.start_xy, dtype=float) - back, self.heading_rad, self.gripper_width_m,
                         self.contact_xy)


class Primitive(Protocol):
    name: ClassVar[str]
    kind: ClassVar[str]
    standoff_m: ClassVar[float]
    half_width_m: ClassVar[float]
    gripper_width_m: ClassVar[float]
    push_axis: ClassVar[tuple[float, float, float]]

    def hand_rpy(self, heading_rad: float) -> tuple[float, float, float]: ...

    def hand_height_m(self, object_height_m: float) -> float: ...

    def clearing_standoff_m(self, object_height_m: float) -> float: ...

    def hand_for(self, across_m: float) -> tuple[float, float]: ...

    def place(self, footprint: Footprint, centroid: np.ndarray, goal: np.ndarray) -> Placement: ...

    def place_at(self, footprint: Footprint, contact: np.ndarray, direction: np.ndarray) -> Placement: ...

    def before_control(self, driver, side: str) -> None: ...

    def after_control(self, driver, side: str) -> None: ...


class PrimitiveBase:
    """Defaults: a push placed behind the object on the goal-centroid ray, the same hand for every object, no steps
    around the control phase."""

    def hand_for(self, across_m: float) -> tuple[float, float]:
        """(gripper width, half width of the pushing face) for an object ``across_m`` wide across the push."""
        return self.gripper_width_m, self.half_width_m

    def clearing_standoff_m(self, object_height_m: float) -> float:
        """How far behind its contact the hand starts when, coming down ``standoff_m`` behind it, it stopped on an
        object ``object_height_m`` tall: ``standoff_m`` (no other start: the hand has nothing above its pushing face
        that reaches farther ahead)."""
        return self.standoff_m

    def place(self, footprint: Footprint, centroid: np.ndarray, goal: np.ndarray) -> Placement:
        """The start behind ``footprint`` on the ray from ``goal`` through ``centroid`` (`push_start`), the hand
        opened for the object's width across the push.

        Raises:
            ValueError: no push direction (the goal at the centroid), or a degenerate footprint.
        """
        boundary = footprint.boundary_array
        toward = np.asarray(goal, dtype=float) - np.asarray(centroid, dtype=float)
        gripper_width, half_width = self.hand_for(
            width_across(boundary, toward / max(float(np.linalg.norm(toward)), 1e-9)))
        start, heading = push_start(boundary, centroid, goal, self.standoff_m, half_width)
        contact = start + self.standoff_m * np.array([math.cos(heading), math.sin(heading)])
        return Placement(start, heading, gripper_width, contact)

    def place_at(self, footprint: Footprint, contact: np.ndarray, direction: np.ndarray) -> Placement:
        """The hand ``standoff_m`` behind ``contact`` against the unit push ``direction``, facing it, opened for the
        object's width across it.

        Raises:
            ValueError: a direction of no length.
        """
        direction = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(direction))
        if not norm > 1e-9:
            raise ValueError("no push direction at the contact")
        direction = direction / norm
        gripper_width, _ = self.hand_for(width_across(footprint.boundary_array, direction))
        contact = np.asarray(contact, dtype=float)
        return Placement(contact - self.standoff_m * direction, math.atan2(direction[1], direction[0]), gripper_width,
                         contact)

    def before_control(self, driver, side: str) -> None:
        pass

    def after_control(self, driver, side: str) -> None:
        pass


def width_across(boundary: np.ndarray, direction: np.ndarray) -> float:
    """How wide the polygon ``boundary`` is across the unit ``direction`` (its extent along the perpendicular)."""
    lateral = np.array([-direction[1], direction[0]])
    spread = np.asarray(boundary, dtype=float) @ lateral
    return float(spread.max() - spread.min())


def _extent_behind(boundary: np.ndarray, centroid: np.ndarray, direction: np.ndarray, half_width_m: float
                   ) -> float | None:
    """How far the polygon ``boundary`` reaches behind ``centroid`` (against ``direction``) within the band of
    ``half_width_m`` either side of the line through it, or None where the band misses the polygon's edges."""
    lateral = np.array([-direction[1], direction[0]])
    best = None
    for a, b in zip(boundary, np.roll(boundary, -1, axis=0)):
        s_a, s_b = float((a - centroid) @ lateral), float((b - centroid) @ lateral)
        if abs(s_b - s_a) < 1e-12:  # parallel to the band: in it whole, or not at all
            ends = [a, b] if abs(s_a) <= half_width_m else []
        else:  # the part of the edge with |s| <= half_width_m (s is linear along it)
            t0, t1 = sorted(((-half_width_m - s_a) / (s_b - s_a), (half_width_m - s_a) / (s_b - s_a)))
            t0, t1 = max(t0, 0.0), min(t1, 1.0)
            ends = [a + t * (b - a) for t in (t0, t1)] if t0 <= t1 else []
        for point in ends:
            behind = float(-(point - centroid) @ direction)
            best = behind if best is None or behind > best else best
    return best


def push_start(boundary: np.ndarray, centroid: np.ndarray, goal: np.ndarray, standoff_m: float,
               half_width_m: float = 0.0) -> tuple[np.ndarray, float]:
    """(hand start (x, y), push heading): on the ray from the goal through the centroid, ``standoff_m`` beyond the
    far side of the footprint (ch. 3.2.1), the hand facing the goal. The far side is the footprint's farthest
    point behind the centroid across the hand's width (``half_width_m`` either side of the ray), so a footprint
    turned to the push, whose corners reach back past the ray's exit, does not end up under the hand.

    Raises:
        ValueError: the goal is at the centroid, or the footprint is degenerate.
    """
    centroid = np.asarray(centroid, dtype=float)
    offset = np.asarray(goal, dtype=float) - centroid
    distance = float(np.linalg.norm(offset))
    if distance < 1e-6:
        raise ValueError("the goal is at the object's centroid: no push direction")
    direction = offset / distance
    behind = _extent_behind(np.asarray(boundary, dtype=float), centroid, direction, half_width_m)
    if behind is None or behind < 0:
        raise ValueError("the footprint boundary does not surround the centroid")
    start = centroid - direction * (behind + standoff_m)
    return start, math.atan2(direction[1], direction[0])


PRIMITIVES = Registry("primitive", __name__)
register_primitive = PRIMITIVES.register
primitive_names = PRIMITIVES.names


def make_primitive(name: str, **options: Any) -> Primitive:
    """A new primitive of the registered ``name`` (ValueError, listing the known ones, for an unknown name)."""
    return PRIMITIVES.make(name, **options)
