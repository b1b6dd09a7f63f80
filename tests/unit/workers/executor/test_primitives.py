"""Behaviour primitives: hand placement on the goal-centroid ray, orientations, the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from schemas.geometry import Quaternion
from workers.executor.primitives import make_primitive, primitive_names, push_start, register_primitive, width_across
from workers.geometry import heading_of_axis

SQUARE = np.array([[0.6, -0.1], [0.8, -0.1], [0.8, 0.1], [0.6, 0.1]])  # a 20 cm footprint centred at (0.7, 0)


def test_the_hand_starts_beyond_the_far_side_on_the_ray_from_the_goal_through_the_centroid():
    start, heading = push_start(SQUARE, np.array([0.7, 0.0]), np.array([1.0, 0.0]), 0.03)
    assert np.allclose(start, (0.57, 0.0)) and heading == pytest.approx(0.0)
    start, heading = push_start(SQUARE, np.array([0.7, 0.0]), np.array([0.7, -0.5]), 0.03)  # push toward -y
    assert np.allclose(start, (0.7, 0.13)) and heading == pytest.approx(-math.pi / 2)
    start, _ = push_start(SQUARE, np.array([0.7, 0.0]), np.array([1.0, 0.3]), 0.0)  # diagonal: through a corner
    assert np.allclose(start, (0.6, -0.1))
    with pytest.raises(ValueError, match="at the object's centroid"):
        push_start(SQUARE, np.array([0.7, 0.0]), np.array([0.7, 0.0]), 0.03)


@pytest.mark.parametrize("yaw", [0.5, 2.0, -2.7])  # about 45 degrees to the push
def test_the_hand_clears_a_turned_footprint_across_its_whole_width(yaw):
    """A box turned to the push reaches back past the ray's exit at its corners: the hand, 13 cm wide, starts
    behind the farthest footprint point within its width (tight: some point is exactly the standoff ahead)."""
    c, s = math.cos(yaw), math.sin(yaw)
    box = np.array([[0.7 + c * x - s * y, s * x + c * y] for x, y in ((-0.045, -0.03), (0.045, -0.03),
                                                                      (0.045, 0.03), (-0.045, 0.03))])
    centroid, goal, standoff, half_width = np.array([0.7, 0.0]), np.array([0.4, 0.1]), 0.03, 0.065
    on_ray, _ = push_start(box, centroid, goal, standoff)
    start, _ = push_start(box, centroid, goal, standoff, half_width)
    direction = (goal - centroid) / np.linalg.norm(goal - centroid)
    lateral = np.array([-direction[1], direction[0]])
    ahead = [(p - start) @ direction for p in box if abs((p - centroid) @ lateral) <= half_width]
    assert min(ahead) == pytest.approx(standoff)
    assert (on_ray - start) @ direction > 0.005  # the ray alone would have put the hand on a corner


@pytest.mark.parametrize("name", ["fingertip_push", "overhead_push", "gripper_sweep"])
def test_each_push_primitive_faces_its_push_axis_along_the_heading(name):
    primitive = make_primitive(name)
    for heading in (0.0, 1.0, -2.0):
        x, y, z, w = Rotation.from_euler("xyz", primitive.hand_rpy(heading)).as_quat()
        assert heading_of_axis(Quaternion(x, y, z, w), primitive.push_axis) == pytest.approx(heading, abs=1e-9)
        assert 0.02 <= primitive.hand_height_m(0.06) <= 0.06


def test_the_overhead_fingers_open_to_meet_the_object_with_both_fingers_and_the_others_keep_their_hand():
    assert width_across(SQUARE, np.array([1.0, 0.0])) == pytest.approx(0.2)
    diagonal = np.array([1.0, 1.0]) / math.sqrt(2)
    assert width_across(SQUARE, diagonal) == pytest.approx(0.2 * math.sqrt(2))
    overhead = make_primitive("overhead_push")
    assert overhead.hand_for(0.044) == pytest.approx((0.014, 0.027))  # the pill bottle: both fingers 1.5 cm on it
    assert overhead.hand_for(0.2) == pytest.approx((0.09, 0.065))  # a wide box: opened wide, 11 cm between faces
    assert overhead.hand_for(0.01) == pytest.approx((0.0, 0.02))  # narrower than the overlap: closed
    for name in ("fingertip_push", "gripper_sweep", "gripper_pull"):
        primitive = make_primitive(name)
        assert primitive.hand_for(0.044) == primitive.hand_for(0.2) == (primitive.gripper_width_m,
                                                                         primitive.half_width_m)


def test_the_registry():
    assert set(primitive_names()) == {"fingertip_push", "overhead_push", "gripper_sweep", "gripper_pull",
                                     "fingertips_down_push"}
    assert make_primitive("gripper_pull").kind == "pull" and make_primitive("gripper_pull").gripper_width_m == 0.09
    with pytest.raises(ValueError, match="unknown primitive 'poke'"):
        make_primitive("poke")
    with pytest.raises(ValueError, match="already registered"):
        @register_primitive
        class Impostor:
            name = "overhead_push"
