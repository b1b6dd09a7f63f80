"""Behaviour primitives (ch. 3.4, 2.2.4): how the hand is placed against the object and taken away again.

A primitive is a class with a ``name``, registered with `register_primitive`; every module of this package is
imported when the registry is first used, so adding one is adding a file. Its ``kind`` says where the hand goes:
``push`` primitives start on the ray from the goal through the object's centroid, beyond the far side of its
footprint (`push_start`); ``pull`` primitives grasp across the footprint's rectangle at its centre. Each gives
the hand's orientation for a push heading (``hand_rpy``), the hand-frame axis that faces the push
(``push_axis``: the hand's heading phi is this axis's heading), its height over the table for an object's height
(``hand_height_m``), how far from the contact the hand starts (``standoff_m``) and its gripper width, and may add
steps before and after the control phase (``before_control``, ``after_control``: the pull's grasp and release).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Protocol

import numpy as np

from workers.registry import Registry


class Primitive(Protocol):
    name: ClassVar[str]
    kind: ClassVar[str]
    standoff_m: ClassVar[float]
    gripper_width_m: ClassVar[float]
    push_axis: ClassVar[tuple[float, float, float]]

    def hand_rpy(self, heading_rad: float) -> tuple[float, float, float]: ...

    def hand_height_m(self, object_height_m: float) -> float: ...

    def before_control(self, driver, side: str) -> None: ...

    def after_control(self, driver, side: str) -> None: ...


class PrimitiveBase:
    """Defaults: no steps around the control phase."""

    def before_control(self, driver, side: str) -> None:
        pass

    def after_control(self, driver, side: str) -> None:
        pass


def _ray_exit(boundary: np.ndarray, origin: np.ndarray, direction: np.ndarray) -> float | None:
    """The largest t >= 0 with origin + t direction on the polygon ``boundary``, or None."""
    best = None
    for a, b in zip(boundary, np.roll(boundary, -1, axis=0)):
        edge = b - a
        matrix = np.array([[direction[0], -edge[0]], [direction[1], -edge[1]]])
        if abs(np.linalg.det(matrix)) < 1e-12:
            continue
        t, s = np.linalg.solve(matrix, a - origin)
        if t >= 0 and -1e-9 <= s <= 1 + 1e-9 and (best is None or t > best):
            best = float(t)
    return best


def push_start(boundary: np.ndarray, centroid: np.ndarray, goal: np.ndarray, standoff_m: float
               ) -> tuple[np.ndarray, float]:
    """(hand start (x, y), push heading): on the ray from the goal through the centroid, ``standoff_m`` beyond the
    far side of the footprint (ch. 3.2.1), the hand facing the goal.

    Raises:
        ValueError: the goal is at the centroid, or the footprint is degenerate.
    """
    offset = np.asarray(goal, dtype=float) - np.asarray(centroid, dtype=float)
    distance = float(np.linalg.norm(offset))
    if distance < 1e-6:
        raise ValueError("the goal is at the object's centroid: no push direction")
    direction = offset / distance
    exit_t = _ray_exit(np.asarray(boundary, dtype=float), np.asarray(centroid, dtype=float), -direction)
    if exit_t is None:
        raise ValueError("the footprint boundary does not surround the centroid")
    start = np.asarray(centroid, dtype=float) - direction * (exit_t + standoff_m)
    return start, math.atan2(direction[1], direction[0])


PRIMITIVES = Registry("primitive", __name__)
register_primitive = PRIMITIVES.register
primitive_names = PRIMITIVES.names


def make_primitive(name: str, **options: Any) -> Primitive:
    """A new primitive of the registered ``name`` (ValueError, listing the known ones, for an unknown name)."""
    return PRIMITIVES.make(name, **options)
