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
from workers.sim.robot import ik_seeds
from workers.sim.scene import SceneConfig, SimScene, _quaternion

HALF_EXTENT_M = 0.06  # a food-box-sized footprint's half length along the push


@pytest.fixture(scope="module")
def world():
    return SimScene(SceneConfig())


def _placed(world, side: str, start: np.ndarray, goal: np.ndarray, primitive) -> bool:
    direction = (goal - start) / np.linalg.norm(goal - start)
    hand = start - direction * (HALF_EXTENT_M + primitive.standoff_m)
    orientation = _quaternion(primitive.hand_rpy(math.atan2(direction[1], direction[0])))
    table = world.config.table_height_m
    height = table + primitive.hand_height_m(0.06)
    return all(world.robot.arm_ik(side, sapien.Pose([hand[0], hand[1], z], orientation), ik_seeds(side),
                                  margin_rad=0.0, links_above_z=table + 0.02) is not None
               for z in (height, height + 0.1))


def test_the_arm_parts_lie_in_the_workspace_and_every_start_has_a_goal_0_2_m_away():
    rng = np.random.default_rng(1)
    for part in ARM_WORKSPACES.values():
        assert EXPERIMENT_WORKSPACE.contains(part.x_min, part.y_min)
        assert EXPERIMENT_WORKSPACE.contains(part.x_max, part.y_max)
        for _ in range(200):
            start = np.array(part.draw(rng)[:2])
            assert np.linalg.norm(random_goal(rng, start, part) - start) >= 0.2


@pytest.mark.parametrize("side", ["l", "r"])
def test_each_arm_places_the_overhead_push_across_its_part(world, side):
    rng, primitive = np.random.default_rng(0), make_primitive("overhead_push")
    part = ARM_WORKSPACES[side]
    pairs = []
    for _ in range(40):
        start = np.array(part.draw(rng)[:2])
        pairs.append((start, random_goal(rng, start, part)))
    placed = np.mean([_placed(world, side, start, goal, primitive) for start, goal in pairs])
    assert placed >= 0.9, placed  # measured 0.95 (left) and 0.93 (right) on 60 pairs
