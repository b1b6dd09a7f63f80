"""Contact rules and the pushes contacts give (ch. 4.2)."""

import math

import numpy as np
import pytest

from schemas.perception import Footprint, Point2, Rectangle2
from workers.executor.contacts import (PushSpec, boundary_samples, contact_rule_names, make_contact_rule,
                                       push_from_contact, rectangle_push_direction)
from workers.executor.primitives import make_primitive


def _box(yaw=0.0, length=0.2, width=0.08, centre=(0.6, 0.0)):
    c, s = math.cos(yaw), math.sin(yaw)
    corners = [(-length / 2, -width / 2), (length / 2, -width / 2), (length / 2, width / 2), (-length / 2, width / 2)]
    boundary = [Point2(centre[0] + c * x - s * y, centre[1] + s * x + c * y) for x, y in corners]
    return Footprint(boundary=boundary, rectangle=Rectangle2(centre=Point2(*centre), length_m=length, width_m=width,
                                                             angle_rad=yaw), height_m=0.05)


def test_the_registry_has_the_three_rules():
    assert contact_rule_names() == ["goal_ray", "learned", "random"]
    with pytest.raises(ValueError, match="unknown contact rule"):
        make_contact_rule("nearest")


def test_fig_35_pushes_perpendicular_to_the_nearest_side_inwards():
    footprint = _box(yaw=math.pi / 6)
    along = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6)])
    across = np.array([-along[1], along[0]])
    centre = np.array([0.6, 0.0])
    near_long_side = centre + 0.05 * along - 0.04 * across  # on the long side below the centre
    assert np.allclose(rectangle_push_direction(footprint, near_long_side), across)
    near_end = centre + 0.1 * along + 0.01 * across
    assert np.allclose(rectangle_push_direction(footprint, near_end), -along)


def test_a_random_contact_is_drawn_uniformly_along_the_outline():
    footprint = _box()
    samples = boundary_samples(footprint)
    assert len(samples) == 56  # 0.56 m of outline every 1 cm
    rule = make_contact_rule("random")
    firsts = [rule.candidates(footprint, np.array([0.6, 0.0]), PushSpec("straight", np.zeros(2), seed=s),
                              make_primitive("fingertips_down_push"), None)[0].contact_xy for s in range(400)]
    on_long_sides = np.mean([abs(abs(p[1]) - 0.04) < 1e-9 for p in firsts])
    assert on_long_sides == pytest.approx(0.4 / 0.56, abs=0.07)  # the long sides' share of the outline's length


def test_the_push_a_contact_gives():
    footprint, centre = _box(), np.array([0.6, 0.0])
    contact = np.array([0.6, -0.04])
    straight = PushSpec("straight", np.zeros(2), goal_past_contact_m=0.3)
    direction, goal, theta = push_from_contact(straight, footprint, centre, 0.1, contact)
    assert np.allclose(direction, (0, 1)) and np.allclose(goal, (0.6, 0.3)) and theta is None
    rotate = PushSpec("rotate", np.zeros(2), goal_turn_rad=math.pi)
    direction, goal, theta = push_from_contact(rotate, footprint, centre, 0.1, np.array([0.65, -0.04]))
    assert np.allclose(direction, (0, 1)) and theta == pytest.approx(0.1 + math.pi)
    placement = make_primitive("fingertips_down_push").place_at(footprint, contact, direction)
    assert np.allclose(placement.start_xy, contact - 0.03 * direction) and placement.gripper_width_m == 0.0
