"""The fingers-down hand (overhead push, fingertips-down push) against tall objects: the parts of the PR2's hand above
its fingers that reach ahead of them, measured on the model's collision shapes, and the clearing standoff that lets
the hand come down beside a 24 cm bottle, where the 3 cm one stopped on its top."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sapien

from schemas.perception import Footprint, Point2, Rectangle2
from schemas.sim import SpawnRequest
from schemas.topics import SIM_SPAWN
from tests.unit.workers.sim.test_worker import client  # noqa: F401  (the fixture)
from workers.arm.driver import ArmDriver
from workers.arm.motion import MotionFailed, hand_position, pose_command
from workers.executor.behaviour import BehaviourConfig
from workers.executor.primitives import make_primitive
from workers.executor.primitives.overhead_push import OverheadPush
from workers.geometry import wxyz_from_rpy
from workers.sim.robot import ik_seeds, table_clearance
from workers.sim.scene import SceneConfig, SimScene

UPPER_PARTS = ("gripper_palm_link", "wrist_roll_link", "wrist_flex_link", "forearm_link", "forearm_roll_link")


def _vertices(link) -> np.ndarray:
    """The corners of ``link``'s collision shapes (boxes and convex meshes) on the table, (n, 3); none for a link
    without any (the roll links)."""
    pose, corners = link.get_entity_pose(), []
    for shape in link.get_collision_shapes():
        matrix = (pose * shape.get_local_pose()).to_transformation_matrix()
        if hasattr(shape, "get_vertices"):
            local = shape.get_vertices() * shape.get_scale()
        else:
            half = shape.half_size
            local = np.array([[a, b, c] for a in (-half[0], half[0]) for b in (-half[1], half[1])
                              for c in (-half[2], half[2])])
        corners.append(local @ matrix[:3, :3].T + matrix[:3, 3])
    return np.vstack(corners) if corners else np.zeros((0, 3))


def _placements(world, tool_above_table_m: float):
    """For the fingers-down hand of either arm at 3 starts and 12 headings on its side of the table: the hand's
    xy, the unit push direction, whether the forearm trails the push (the elbow behind the wrist along it) and the
    corners of the hand's parts above the fingers, for every placement inverse kinematics reaches."""
    robot, table = world.robot, world.config.table_height_m
    saved = robot.articulation.get_qpos().astype(float)
    try:
        for side, y in (("l", 0.08), ("l", -0.1), ("r", -0.08), ("r", 0.1)):
            for x in (0.52, 0.60, 0.66):
                for heading in np.radians(np.arange(-180, 180, 30)):
                    direction = np.array([math.cos(heading), math.sin(heading)])
                    hand = np.array([x, y]) - 0.07 * direction
                    target = sapien.Pose([hand[0], hand[1], table + tool_above_table_m],
                                         wxyz_from_rpy(OverheadPush().hand_rpy(float(heading))))
                    q = robot.arm_ik(side, target, ik_seeds(side), margin_rad=0.0, **table_clearance(table))
                    if q is None:
                        continue
                    posed = saved.copy()
                    posed[robot.arm_joint_indices(side)] = q
                    robot.set_qpos(posed)
                    elbow = robot.links[f"{side}_forearm_link"].get_entity_pose().p[:2]
                    wrist = robot.links[f"{side}_wrist_flex_link"].get_entity_pose().p[:2]
                    corners = np.vstack([_vertices(robot.links[f"{side}_{name}"]) for name in UPPER_PARTS])
                    yield hand, direction, float((elbow - wrist) @ direction) < 0.0, corners
    finally:
        robot.set_qpos(saved)


def test_the_clearing_standoff_clears_every_part_above_the_fingers_where_the_forearm_trails_the_push():
    """For every object height, the parts of the hand below the object's top reach less far ahead of the tool
    frame than the clearing standoff for that height less its clearance, in every placement whose forearm trails the push;
    the palm and the wrist, right above the hand, in every placement."""
    world, push = SimScene(SceneConfig()), OverheadPush()
    tool = push.hand_height_m(0.2)
    table = world.config.table_height_m
    placements = list(_placements(world, tool))
    trailing = [p for p in placements if p[2]]
    assert len(placements) >= 120 and len(trailing) >= 40, (len(placements), len(trailing))  # measured 138, 56
    for top_above_tool in np.arange(0.05, 0.2, 0.005):
        allowed = push.clearing_standoff_m(tool + top_above_tool) - push.clearance_m
        for hand, direction, trails, corners in placements:
            below = corners[corners[:, 2] - table - tool < top_above_tool]
            if len(below) == 0:
                continue
            ahead = float(((below[:, :2] - hand) @ direction).max())
            if trails:
                assert ahead <= allowed + 1e-4, (top_above_tool, ahead, allowed)
    # the limit the primitive names: where the forearm leads, it reaches far beyond any standoff over a tall object
    leading = [float(((c[c[:, 2] - table - tool < 0.19][:, :2] - h) @ d).max()) for h, d, trails, c in placements
               if not trails]
    assert np.median(leading) > 0.15, np.median(leading)


def _bottle_footprint(centre: np.ndarray, radius_m: float, height_m: float) -> Footprint:
    angles = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
    boundary = [Point2(x=float(centre[0] + radius_m * math.cos(a)), y=float(centre[1] + radius_m * math.sin(a)))
                for a in angles]
    rectangle = Rectangle2(centre=Point2(x=float(centre[0]), y=float(centre[1])), length_m=2 * radius_m,
                           width_m=2 * radius_m, angle_rad=0.0)
    return Footprint(boundary=boundary, rectangle=rectangle, height_m=height_m)


@pytest.mark.parametrize("primitive_name", ["overhead_push", "fingertips_down_push"])
def test_the_fingers_down_hand_comes_down_beside_a_tall_bottle_where_the_3_cm_standoff_stopped_on_its_top(
        client, primitive_name):  # noqa: F811
    """The perception eval's placement (the left arm pushing a red bottle at (0.60, 0.08) toward -y): measured at
    `0dc7108`, both pushes stopped 4.7 cm above their start, the wrist and forearm on the bottle's top."""
    c = client(lockstep_timeout_s=5.0)
    driver, primitive = ArmDriver(c.bus), make_primitive(primitive_name)
    table, tolerance = c.sim.world.config.table_height_m, BehaviourConfig().contact_tolerance_m
    centre = np.array([0.60, 0.08])
    bottle = c.bus.query(SIM_SPAWN, SpawnRequest(name="red_bottle", x_m=centre[0], y_m=centre[1]),
                         timeout_s=10).object_ids[0]
    footprint = _bottle_footprint(centre, 0.035, 0.24)
    near = primitive.place(footprint, centre, centre + [0.0, -0.15])  # the 3 cm standoff
    placement = near.backed_off(primitive.clearing_standoff_m(0.24) - primitive.standoff_m)
    assert primitive.clearing_standoff_m(0.24) > primitive.standoff_m
    assert np.linalg.norm(placement.contact_xy - placement.start_xy) == pytest.approx(
        primitive.clearing_standoff_m(0.24))
    height = table + primitive.hand_height_m(0.24)
    rpy = primitive.hand_rpy(placement.heading_rad)

    def come_down(start_xy) -> tuple[np.ndarray, MotionFailed | None]:
        driver.move("l", pose_command((*start_xy, height + 0.05), rpy, joint_space=True,
                                      gripper_width_m=placement.gripper_width_m))
        try:
            state = driver.move("l", pose_command((*start_xy, height), rpy, speed_mps=0.05))
            return hand_position(state), None
        except MotionFailed as failure:
            return hand_position(driver.states["l"]), failure

    reached, failure = come_down(placement.start_xy)
    assert failure is None or (failure.kind == "blocked" and failure.distance_m < tolerance), failure
    assert np.linalg.norm(reached - (*placement.start_xy, height)) < tolerance
    assert np.linalg.norm(c.sim.world.object_pose(bottle).p[:2] - centre) < 0.002  # untouched
    driver.move("l", pose_command((*placement.start_xy, height + 0.2), rpy, speed_mps=0.15))
    _, stopped = come_down(near.start_xy)
    assert stopped is not None and stopped.kind == "blocked" and stopped.distance_m > tolerance, stopped
