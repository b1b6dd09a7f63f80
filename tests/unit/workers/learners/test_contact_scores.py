"""The push scores of ch. 4.1.1 against hand-computed trajectories."""

import math

import numpy as np
import pytest

from workers.learners.contact.scores import ScoreError, log_target, push_stability, rotate_score


def test_a_trajectory_on_the_push_line_scores_zero():
    line = np.linspace([0.0, 0.0], [0.3, 0.3], 10)
    assert push_stability(line, goal_xy=(0.3, 0.3)) == pytest.approx(0.0, abs=1e-12)


def test_eq_14_is_the_mean_distance_from_the_line_through_the_start_toward_the_goal():
    # Fig. 30's kind: from the bottom left toward a goal at the top right, one path straight, one bowed
    goal = np.array([0.3, 0.3])
    bowed = np.array([[0.0, 0.0], [0.05, 0.15], [0.2, 0.3], [0.3, 0.3]])
    # distances from y = x: |x - y| / sqrt(2) = 0, 0.1/sqrt2, 0.1/sqrt2, 0
    assert push_stability(bowed, goal) == pytest.approx((0 + 0.1 + 0.1 + 0) / math.sqrt(2) / 4)
    straighter = np.array([[0.0, 0.0], [0.1, 0.11], [0.2, 0.21], [0.3, 0.3]])
    assert push_stability(straighter, goal) < push_stability(bowed, goal)


def test_a_given_direction_replaces_the_goal_line():
    offset_start = np.array([[0.0, 0.01], [0.1, 0.01], [0.2, 0.01]])
    assert push_stability(offset_start, goal_xy=(0.3, 0.0), direction=(1.0, 0.0)) == pytest.approx(0.0)
    assert push_stability(offset_start, goal_xy=(0.3, 0.0)) > 0.0


def test_the_rotate_score_is_the_net_turn_across_the_wrap():
    assert rotate_score([0.0, 0.5, 1.0, 0.8]) == pytest.approx(0.8)
    assert rotate_score([3.0, -3.0]) == pytest.approx(2 * math.pi - 6.0)  # 3.0 -> -3.0 rad is 0.28 rad on
    assert rotate_score([0.2]) == 0.0


def test_bad_trajectories_are_refused():
    with pytest.raises(ScoreError):
        push_stability(np.zeros((0, 2)), (1, 0))
    with pytest.raises(ScoreError):
        push_stability([[0.0, 0.0], [np.nan, 0.0]], (1, 0))
    with pytest.raises(ScoreError, match="goal is at the start"):
        push_stability([[0.1, 0.1]], (0.1, 0.1))
    with pytest.raises(ScoreError):
        rotate_score([])


def test_log_targets_are_floored():
    assert log_target(0.0, "straight") == pytest.approx(math.log(1e-4))
    assert log_target(0.02, "straight") == pytest.approx(math.log(0.02))
    assert log_target(0.0, "rotate") == pytest.approx(math.log(1e-3))
