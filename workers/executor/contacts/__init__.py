"""Where a push meets the object (ch. 4): contact rules, and the push a chosen contact gives.

A contact rule is a class with a ``name``, registered with `register_contact_rule`; every module of this package is
imported when the registry is first used, so adding a rule is adding a file. A rule's ``candidates(footprint,
centroid, push, scorer)`` gives the contacts to try, best first (`Candidate`); the behaviour tries them in turn
while the hand cannot reach one (at most ``BehaviourConfig.contact_tries``). Rules other than ``goal_ray`` choose
among the footprint's boundary sampled every ``SAMPLE_SPACING_M`` by length (`boundary_samples`).

The push a contact gives (`push_from_contact`):

* a straight-line push of ch. 4.2.1 (``goal_past_contact_m``): along the vector from the contact to the centroid,
  the goal that far past the centroid;
* a rotate-to-heading push of ch. 4.2.2 (``goal_turn_rad``): perpendicular to the side of the footprint's
  rectangle nearest the contact, inwards (Fig. 35), the goal heading the start's turned by that much, and a
  position goal `ROTATE_GOAL_AHEAD_M` ahead along the push for the monitor's push rules;
* otherwise the request's goal, the hand pushing from the contact toward the centroid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Protocol

import numpy as np

from schemas.learning import ROTATE, STRAIGHT
from schemas.perception import Footprint
from workers.executor.primitives import Placement
from workers.geometry import resample_closed_polyline
from workers.registry import Registry

SAMPLE_SPACING_M = 0.01
ROTATE_GOAL_AHEAD_M = 0.3


# (push kind, candidate points (n, 2), the object's centroid (2,)) -> a predicted score per point; raises
# ContactUnavailable when no score can be had.
ContactScorer = Callable[[str, np.ndarray, np.ndarray], np.ndarray]


class ContactUnavailable(Exception):
    """A rule could not choose a contact (no learner answering, no boundary); the message says why."""


@dataclass(frozen=True)
class PushSpec:
    """What the request asks of the push: its kind and how its goal follows from the contact.

    Attributes:
        kind: ``straight`` or ``rotate`` (ch. 4's two tasks).
        goal_xy: The request's goal position.
        goal_theta_rad: The request's goal heading, or None.
        goal_past_contact_m: See `schemas.control.BehaviourRequest`.
        goal_turn_rad: See `schemas.control.BehaviourRequest`.
        seed: The request's ``contact_seed``.
    """

    kind: str
    goal_xy: np.ndarray
    goal_theta_rad: float | None = None
    goal_past_contact_m: float | None = None
    goal_turn_rad: float | None = None
    seed: int = 0


@dataclass(frozen=True)
class Candidate:
    """A contact to try.

    Attributes:
        contact_xy: The point on the footprint's boundary.
        score: The learner's predicted score there (``learned``), else None.
        placement: The primitive's own placement for it (``goal_ray``); None: `push_from_contact` places the hand.
    """

    contact_xy: np.ndarray
    score: float | None = None
    placement: Placement | None = None


class ContactRule(Protocol):
    name: ClassVar[str]

    def candidates(self, footprint: Footprint, centroid: np.ndarray, push: PushSpec, primitive,
                   scorer: ContactScorer | None) -> list[Candidate]: ...


CONTACT_RULES = Registry("contact rule", __name__)
register_contact_rule = CONTACT_RULES.register
contact_rule_names = CONTACT_RULES.names


def make_contact_rule(name: str, **options: Any) -> ContactRule:
    """A new contact rule of the registered ``name`` (ValueError, listing the known ones, for an unknown name)."""
    return CONTACT_RULES.make(name, **options)


def boundary_samples(footprint: Footprint, spacing_m: float = SAMPLE_SPACING_M) -> np.ndarray:
    """(n, 2) points every ``spacing_m`` along the footprint's boundary.

    Raises:
        ContactUnavailable: a boundary of fewer than 3 points or of no length.
    """
    try:
        return resample_closed_polyline(footprint.boundary_array, spacing_m)
    except ValueError as error:
        raise ContactUnavailable(f"no boundary to choose a contact on: {error}") from None


def rectangle_push_direction(footprint: Footprint, contact: np.ndarray) -> np.ndarray:
    """Fig. 35: the unit inward normal of the side of the footprint's rectangle (long side along the object's
    dominant orientation) nearest ``contact``."""
    rectangle = footprint.rectangle
    centre = np.array([rectangle.centre.x, rectangle.centre.y])
    along = np.array([math.cos(rectangle.angle_rad), math.sin(rectangle.angle_rad)])
    across = np.array([-along[1], along[0]])
    offset = np.asarray(contact, dtype=float) - centre
    # distance of the contact to each side: the sides at +-length/2 along, +-width/2 across
    u, v = float(offset @ along), float(offset @ across)
    sides = [(abs(u - rectangle.length_m / 2), -along), (abs(u + rectangle.length_m / 2), along),
             (abs(v - rectangle.width_m / 2), -across), (abs(v + rectangle.width_m / 2), across)]
    return min(sides, key=lambda side: side[0])[1]


def push_from_contact(push: PushSpec, footprint: Footprint, centroid: np.ndarray, theta_rad: float | None,
                      contact: np.ndarray) -> tuple[np.ndarray, np.ndarray, float | None]:
    """(unit push direction, goal (x, y), goal heading or None) for a push at ``contact`` (see the module
    docstring).

    Raises:
        ContactUnavailable: the contact is at the centroid (no direction), or a turn is asked of an object without
            a tracked heading.
    """
    centroid, contact = np.asarray(centroid, dtype=float), np.asarray(contact, dtype=float)
    inward = centroid - contact
    distance = float(np.linalg.norm(inward))
    if push.goal_turn_rad is not None:
        if theta_rad is None:
            raise ContactUnavailable("a turn is asked, and the proxy gives no heading")
        direction = rectangle_push_direction(footprint, contact)
        return direction, centroid + ROTATE_GOAL_AHEAD_M * direction, theta_rad + push.goal_turn_rad
    if distance < 1e-6:
        raise ContactUnavailable("the contact is at the centroid: no push direction")
    direction = inward / distance
    if push.goal_past_contact_m is not None:
        return direction, centroid + push.goal_past_contact_m * direction, push.goal_theta_rad
    return direction, np.asarray(push.goal_xy, dtype=float), push.goal_theta_rad


__all__ = ["CONTACT_RULES", "Candidate", "ContactRule", "ContactScorer", "ContactUnavailable", "PushSpec",
           "ROTATE", "STRAIGHT", "boundary_samples", "contact_rule_names", "make_contact_rule", "push_from_contact",
           "rectangle_push_direction", "register_contact_rule"]
