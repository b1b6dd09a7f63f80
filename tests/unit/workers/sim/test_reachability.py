"""The reachability map of each arm over the table, and its PNG."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import sapien

from workers.sim.reachability import reachability_map, save_reachability_png
from workers.geometry import wxyz_from_rpy
from workers.sim.scene import SceneConfig, SimScene


@pytest.fixture(scope="module")
def maps():
    world = SimScene(SceneConfig())
    return world, {side: reachability_map(world, side) for side in "lr"}


def test_each_arm_reaches_its_side_of_the_table_and_they_mirror(maps):
    _, by_side = maps
    left, right = by_side["l"], by_side["r"]
    for reach in (left, right):
        assert 0.3 < reach.fraction < 0.9
    ys = np.repeat(left.ys[:, None], len(left.xs), axis=1)
    assert ys[left.reachable].mean() > 0.05 and ys[right.reachable].mean() < -0.05
    agreement = (left.reachable == right.reachable[::-1]).mean()
    assert agreement > 0.95, f"left and right maps agree on {agreement:.0%} of cells when mirrored"
    near_edge = left.xs < 0.6
    assert left.reachable[np.abs(left.ys) < 0.2][:, near_edge].all()  # in front of the robot: always reachable


def test_the_solutions_really_put_the_hand_there(maps):
    world, _ = maps
    robot = world.robot
    target = sapien.Pose([0.65, -0.2, world.config.table_height_m + 0.04], wxyz_from_rpy((0.0, 0.2, 0.0)))
    from workers.sim.robot import ik_seeds

    solution = robot.arm_ik("r", target, ik_seeds("r"))
    assert solution is not None
    q = robot.articulation.get_qpos().copy()
    q[robot.arm_joint_indices("r")] = solution
    robot.set_qpos(q)
    assert np.linalg.norm(robot.link_pose("r_gripper_tool_frame").p - target.p) < 0.003
    assert robot.arm_ik("r", sapien.Pose([1.5, -0.2, 0.8]), ik_seeds("r")) is None  # out of reach


def test_start_poses_can_be_required_to_keep_the_arm_above_the_table(maps):
    world, _ = maps
    robot = world.robot
    from workers.sim.robot import ik_seeds

    above = world.config.table_height_m + 0.06
    target = sapien.Pose([0.6, -0.2, world.config.table_height_m + 0.05], wxyz_from_rpy((0.0, 0.1, 0.0)))
    seeds = ik_seeds("r") + [np.random.default_rng(k).uniform(-2, 1, 7) for k in range(150)]
    solution = robot.arm_ik("r", target, seeds, margin_rad=0.15, links_above_z=above)
    assert solution is not None
    q = robot.articulation.get_qpos().copy()
    q[robot.arm_joint_indices("r")] = solution
    robot.set_qpos(q)
    for name in ("r_elbow_flex_link", "r_forearm_link", "r_wrist_flex_link"):
        assert robot.link_pose(name).p[2] > above
    assert robot.arm_ik("r", target, seeds, links_above_z=5.0) is None  # nothing is that high


def test_the_map_is_saved_as_a_png(maps, tmp_path):
    world, by_side = maps
    path = save_reachability_png([by_side["l"], by_side["r"]], world, tmp_path / "reachability.png")
    image = cv2.imread(str(path))
    assert image is not None and image.shape[0] > 400 and image.shape[1] > 800
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 10  # a drawn figure, not a blank canvas
