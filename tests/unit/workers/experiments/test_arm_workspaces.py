"""Each arm's part of the experiment workspace is where that arm can place the overhead push (inverse kinematics on
the physics-only scene, as the simulator checks a pose): for random starts and goals 0.2 m apart in the part, the
fingers-down hand reaches its approach and its push start."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sapien

from workers.executor.primitives import make_primitive
from workers.experiments.cell import ARM_WORKSPACES, EXPERIMENT_WORKSPACE, random_goal
from workers.sim.robot import ik_seeds, table_clearance
from workers.geometry import wxyz_from_rpy
from workers.sim.scene import SceneConfig, SimScene

HALF_EXTENT_M = 0.06  # a food-box-sized footprint's half length along the push


@pytest.fixture(scope="module")
def world():
    return SimScene(SceneConfig())


def _placed(world, side: str, start: np.ndarray, goal: np.ndarray, primitive) -> bool:
    direction = (goal - start) / np.linalg.norm(goal - start)
    hand = start - direction * (HALF_EXTENT_M + primitive.standoff_m)
    orientation = wxyz_from_rpy(primitive.hand_rpy(math.atan2(direction[1], direction[0])))
    table = world.config.table_height_m
    height = table + primitive.hand_height_m(0.06)
    return all(world.robot.arm_ik(side, sapien.Pose([hand[0], hand[1], z], orientation), ik_seeds(side),
                                  margin_rad=0.0, **table_clearance(table)) is not None
               for z in (height, height + 0.1))


def test_the_arm_parts_lie_in_the_workspace_and_every_start_has_a_goal_0_2_m_away():
    rng = np.random.default_rng(1)
    for part in ARM_WORKSPACES.values():
        assert EXPERIMENT_WORKSPACE.contains(part.x_min, part.y_min)
        assert EXPERIMENT_WORKSPACE.contains(part.x_max, part.y_max)
        for _ in range(200):
            start = np.array(part.draw(rng)[:2])
            assert np.linalg.norm(random_goal(rng, start, part) - start) >= 0.2


def _placed_fraction(world, side: str, primitive_name: str, pushes: int = 40) -> float:
    """The fraction of random pushes (start and goal 0.2 m apart in the arm's part) whose hand ``side`` places."""
    rng, primitive, part = np.random.default_rng(0), make_primitive(primitive_name), ARM_WORKSPACES[side]
    placed = []
    for _ in range(pushes):
        start = np.array(part.draw(rng)[:2])
        placed.append(_placed(world, side, start, random_goal(rng, start, part), primitive))
    return float(np.mean(placed))


@pytest.mark.parametrize("side", ["l", "r"])
def test_each_arm_places_the_overhead_push_across_its_part(world, side):
    placed = _placed_fraction(world, side, "overhead_push")
    assert placed >= 0.9, placed  # measured 0.97 (left) and 0.98 (right) on 60 pairs


@pytest.mark.parametrize("side", ["l", "r"])
def test_each_arm_places_the_sweeping_hand_in_most_pushes(world, side):
    """The sweep's hand 2-5 cm over the table needs an elbow-up arm: the many IK seeds find one."""
    placed = _placed_fraction(world, side, "gripper_sweep")
    assert placed >= 0.45, placed  # measured 0.62 (left) and 0.77 (right) on 60 pairs; 0.00-0.03 with 4 seeds


def test_a_solution_with_the_upper_arm_on_the_table_is_refused(world):
    """Measured: this right-arm solution (elbow frame 4.5 cm over the table) put the upper arm's collision box on
    the table's near edge and stalled the approach; the clearance check refuses it, the bare IK does not."""
    robot, table = world.robot, world.config.table_height_m
    saved = robot.articulation.get_qpos().astype(float)
    q = saved.copy()
    arm = np.array([-0.06, 0.6, -1.44, -1.87, 2.53, -1.76, -1.85])
    q[robot.arm_joint_indices("r")] = arm
    robot.set_qpos(q)
    hand = robot.link_pose(robot.hand_link("r"))
    robot.set_qpos(saved)
    assert robot.arm_ik("r", hand, [arm]) is not None
    assert robot.arm_ik("r", hand, [arm], **table_clearance(table)) is None
