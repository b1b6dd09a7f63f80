"""Each control law against values computed by hand on synthetic states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas.perception import ObjectState
from workers.executor.controllers import (ControlState, Goal, Limits, controller_class, controller_names,
                                          make_controller, register_controller)
from workers.executor.controllers.centroid_alignment import goal_line_point
from workers.executor.primitives import make_primitive

WIDE = Limits(max_speed_mps=10.0, max_turn_radps=10.0)  # no clipping, to see the raw law


def test_the_registry_has_every_law_with_what_it_needs_and_drives():
    assert set(controller_names()) >= {"spin_correction", "centroid_alignment", "centroid_alignment_wrist",
                                       "direct_goal_pull", "rotate_to_heading", "straight_line", "mpc",
                                       "open_loop_naive"}
    assert controller_class("spin_correction").needs_theta and not controller_class("centroid_alignment").needs_theta
    assert controller_class("direct_goal_pull").primitive_kinds == ("pull",) == (make_primitive("gripper_pull").kind,)
    assert make_primitive("overhead_push").kind in controller_class("mpc").primitive_kinds
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        make_controller("pid")
    with pytest.raises(ValueError, match="already registered"):
        @register_controller
        class Impostor:
            name = "mpc"


def test_spin_correction_equations_1_to_6():
    law = make_controller("spin_correction", limits=WIDE)
    start = ControlState(object=ObjectState(x_m=0.5, y_m=0.0, theta_rad=0.2, theta_dot_radps=0.0),
                         hand_x_m=0.4, hand_y_m=0.0)
    goal = Goal(0.8, 0.3)
    law.reset(start, goal)  # theta_0 = 0.2
    state = ControlState(object=ObjectState(x_m=0.6, y_m=0.1, theta_rad=0.3, theta_dot_radps=0.5),
                         hand_x_m=0.5, hand_y_m=0.1)
    twist = law.command(state, goal)
    e_goal = (0.2, 0.2)
    e_rot = 0.1 * 0.5 - 0.15 * (0.2 - 0.3)  # 0.065
    phi_g = math.atan2(0.2, 0.2)
    assert twist.v_x_mps == pytest.approx(0.1 * e_goal[0] - math.sin(phi_g) * e_rot)
    assert twist.v_y_mps == pytest.approx(0.1 * e_goal[1] + math.cos(phi_g) * e_rot)
    with pytest.raises(ValueError, match="orientation"):
        law.command(ControlState(object=ObjectState(x_m=0.6, y_m=0.1), hand_x_m=0.5, hand_y_m=0.1), goal)


def test_centroid_alignment_equations_7_to_13_and_the_wrist_variant():
    # Centroid at the origin, goal along +x: the goal-centroid line is the x axis. The hand at (-0.1, 0.05) is
    # 5 cm off it; T = (-0.1, 0).
    assert np.allclose(goal_line_point(np.zeros(2), np.array([0.3, 0.0]), np.array([-0.1, 0.05])), (-0.1, 0.0))
    state = ControlState(object=ObjectState(x_m=0.0, y_m=0.0, theta_dot_radps=0.2), hand_x_m=-0.1, hand_y_m=0.05)
    goal = Goal(0.3, 0.0)
    twist = make_controller("centroid_alignment", k_gc=0.1, k_c=0.2, limits=WIDE).command(state, goal)
    assert (twist.v_x_mps, twist.v_y_mps) == pytest.approx((0.1 * 0.3, 0.2 * -0.05))
    wrist = make_controller("centroid_alignment_wrist", k_gc=0.1, k_c=0.2, limits=WIDE).command(state, goal)
    assert (wrist.v_x_mps, wrist.v_y_mps, wrist.w_phi_radps) == pytest.approx((0.03, -0.01, -0.9 * 0.2))
    tuned = make_controller("centroid_alignment", limits=WIDE)  # the simulator's gains, fixed for every object
    assert (tuned.k_gc, tuned.k_c) == (0.3, 0.3)


def test_direct_goal_pull_and_rotate_to_heading():
    pull = make_controller("direct_goal_pull", limits=WIDE).command(
        ControlState(object=ObjectState(x_m=0.7, y_m=0.1), hand_x_m=0.7, hand_y_m=0.1), Goal(0.5, 0.0))
    assert (pull.v_x_mps, pull.v_y_mps) == pytest.approx((0.15 * -0.2, 0.15 * -0.1))
    law = make_controller("rotate_to_heading", limits=WIDE)
    goal = Goal(0.0, 0.0, theta_rad=1.0)
    state = ControlState(object=ObjectState(x_m=0.7, y_m=0.0, theta_rad=0.8, theta_dot_radps=0.1),
                         hand_x_m=0.6, hand_y_m=0.0, hand_phi_rad=math.pi / 2)
    law.reset(state, goal)
    twist = law.command(state, goal)
    forward = 0.1 * 0.2  # eq. (19): sigma_g |theta* - theta|, along the hand's heading (+y here)
    # eq. (20) turns the wrist about the palm's downward axis by -sigma_s theta_dot: with the object, about the table's
    # vertical (the original's palm-frame command)
    assert (twist.v_x_mps, twist.v_y_mps, twist.w_phi_radps) == pytest.approx((0.0, forward, 0.9 * 0.1), abs=1e-12)
    far = law.command(ControlState(object=ObjectState(x_m=0.7, y_m=0.0, theta_rad=-2.0, theta_dot_radps=0.0),
                                   hand_x_m=0.6, hand_y_m=0.0),
                      goal)
    assert twist.v_y_mps < far.v_x_mps == pytest.approx(0.03)  # capped at max_heading_push_u_x
    with pytest.raises(ValueError, match="goal heading"):
        law.reset(state, Goal(0.0, 0.0))


def test_straight_line_is_fixed_at_reset_and_every_law_respects_the_speed_limit():
    law = make_controller("straight_line")
    law.reset(ControlState(object=ObjectState(x_m=0.5, y_m=0.0), hand_x_m=0.4, hand_y_m=0.0), Goal(0.5, 0.4))
    moved = law.command(ControlState(object=ObjectState(x_m=0.6, y_m=0.1), hand_x_m=0.5, hand_y_m=0.1), Goal(0.5, 0.4))
    assert (moved.v_x_mps, moved.v_y_mps) == pytest.approx((0.0, 0.03))  # still along the first line
    limits = Limits(max_speed_mps=0.02, max_turn_radps=0.1)
    far = ControlState(object=ObjectState(x_m=0.0, y_m=0.0, theta_rad=0.0, theta_dot_radps=5.0),
                       hand_x_m=-0.5, hand_y_m=0.4)
    for name in ("spin_correction", "centroid_alignment", "centroid_alignment_wrist", "direct_goal_pull"):
        law = make_controller(name, limits=limits)
        law.reset(far, Goal(2.0, 1.0))
        twist = law.command(far, Goal(2.0, 1.0))
        assert math.hypot(twist.v_x_mps, twist.v_y_mps) <= 0.02 + 1e-12 and abs(twist.w_phi_radps) <= 0.1
