"""Arm motions through the simulator worker: pose moves, the fingertip push, the gripper, and rejected commands."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.sim import SpawnRequest
from schemas.topics import SIM_SPAWN
from tests.unit.workers.sim.test_worker import client  # noqa: F401  (the fixture)
from workers.arm.driver import ArmDriver
from workers.arm.motion import MotionFailed, hand_position, pose_command
from workers.geometry import pose_from_rpy


def _pose(position, rpy) -> dict:
    return dict(pose=pose_from_rpy(position, rpy))


class Ticks:
    """Counts the ticks of one client and repeats a command until the arm has arrived."""

    def __init__(self, c) -> None:
        self.c, self.tick = c, 0

    def send(self, **right):
        self.tick += 1
        return self.c.send(self.tick, right)

    def until_arrived(self, limit: int = 300, **right):
        for _ in range(limit):
            state = self.send(**right)
            assert state.status != "rejected", state.reason
            if state.arrived:
                return state
        raise AssertionError(f"no arrival in {limit} ticks: {state}")


def _hand(state) -> np.ndarray:
    return np.array([state.hand.position.x, state.hand.position.y, state.hand.position.z])


@pytest.mark.parametrize("heading_deg", [0.0, 30.0])
def test_a_fingertip_push_moves_a_box_along_the_commanded_direction(client, heading_deg):  # noqa: F811
    c = client(lockstep_timeout_s=5.0)
    ticks = Ticks(c)
    table = c.sim.world.config.table_height_m
    yaw = np.radians(heading_deg)
    direction = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    centre = np.array([0.72, -0.2, table])
    box_id = c.bus.query(SIM_SPAWN, SpawnRequest(name="food_box", x_m=centre[0], y_m=centre[1], yaw_rad=yaw),
                         timeout_s=10).object_ids[0]
    half_length = c.sim.world.objects[box_id].spec.extent_m[1][0]
    start = centre - direction * (half_length + 0.04)
    fingers = (0.0, 0.35, yaw)  # pointing along the push, pitched down

    ticks.until_arrived(**_pose(start + [0, 0, 0.12], fingers))  # approach above
    lowered = ticks.until_arrived(**_pose(start + [0, 0, 0.06], fingers), speed_mps=0.05)  # lower
    assert np.linalg.norm(_hand(lowered) - (start + [0, 0, 0.06])) < 0.005
    box_before = np.array([c.truth[-1].objects[0].pose.position.x, c.truth[-1].objects[0].pose.position.y])
    statuses = set()
    for _ in range(72):  # 2.4 s at 5 cm/s: 12 cm of hand travel, the first 4 cm to the box
        statuses.add(ticks.send(v_x_mps=0.05 * direction[0], v_y_mps=0.05 * direction[1]).status)
    ticks.until_arrived(**_pose(_hand(c.states["r"][-1]) + [0, 0, 0.1], fingers))  # raise
    ready = ticks.until_arrived(ready=True)  # retreat
    assert statuses == {"tracking"}
    assert np.linalg.norm(_hand(ready) - c.sim.world.ready_hand_pose("r").p) < 0.005

    box = c.truth[-1].objects[0].pose.position
    moved = np.array([box.x, box.y]) - box_before
    heading_error = np.degrees(np.arctan2(moved[1], moved[0]) - yaw)
    assert np.linalg.norm(moved) > 0.07, moved
    assert abs(heading_error) < 5.0, heading_error


def test_the_gripper_opens_and_closes_to_commanded_widths(client):  # noqa: F811
    c = client(lockstep_timeout_s=5.0)
    ticks = Ticks(c)
    for width in (0.08, 0.03, 0.0):
        for _ in range(15):
            state = ticks.send(gripper_width_m=width)
        assert abs(state.gripper_width_m - width) < 0.001, (width, state.gripper_width_m)


@pytest.mark.parametrize("command, reason", [
    (dict(gripper_width_m=0.2), "gripper width"),
    (dict(ready=True, v_x_mps=0.1), "no twist"),
    (dict(_pose((1.6, -0.2, 0.8), (0, 0, 0))), "out of reach"),
    (dict(_pose((0.7, -0.2, 0.8), (0, 0, 0)), ready=True), "not both"),
    (dict(ready=True, speed_mps=0.0), "positive speeds"),
])
def test_bad_arm_commands_are_rejected_with_the_reason_and_the_arm_holds_still(client, command, reason):  # noqa: F811
    """(A NaN cannot reach the simulator: JSON has none, so it arrives as null and fails decoding; that case is
    test_worker's malformed command.)"""
    c = client(lockstep_timeout_s=5.0)
    ticks = Ticks(c)
    before = ticks.send()
    for _ in range(3):
        state = ticks.send(**command)
        assert state.status == "rejected" and reason in state.reason, state.reason
    assert np.linalg.norm(_hand(state) - _hand(before)) < 0.002
    assert ticks.send(v_z_mps=0.05).status == "tracking"  # the next good command is carried out


def test_a_spawn_or_a_replace_inside_the_robot_is_refused_and_nothing_changes(client):  # noqa: F811
    from bus import QueryFailed
    from schemas.sim import ObjectRequest
    from schemas.topics import SIM_SET_POSE

    c = client(lockstep_timeout_s=5.0)
    ticks = Ticks(c)
    table = c.sim.world.config.table_height_m
    ticks.until_arrived(**_pose((0.7, -0.2, table + 0.12), (0.0, 0.35, 0.0)))
    ticks.until_arrived(**_pose((0.7, -0.2, table + 0.06), (0.0, 0.35, 0.0)))  # the fingers down by the table
    with pytest.raises(QueryFailed, match="would overlap the robot's r_") as failed:
        c.bus.query(SIM_SPAWN, SpawnRequest(name="food_box", x_m=0.7, y_m=-0.2), timeout_s=10)
    assert failed.value.code == "bad_request"
    elsewhere = c.bus.query(SIM_SPAWN, SpawnRequest(name="food_box", x_m=0.7, y_m=0.2), timeout_s=10)
    assert [p.object_id for p in elsewhere.placed] == elsewhere.object_ids  # the refused one left nothing behind
    with pytest.raises(QueryFailed, match="would overlap the robot's"):
        c.bus.query(SIM_SET_POSE, ObjectRequest(object_id=elsewhere.object_ids[0], x_m=0.7, y_m=-0.2), timeout_s=10)
    assert abs(c.sim.world.object_pose(elsewhere.object_ids[0]).p[1] - 0.2) < 0.01  # still where it was


def test_a_pose_move_onto_an_object_fails_as_blocked_with_its_distance_and_out_of_reach_as_rejected(client):  # noqa: F811
    c = client(lockstep_timeout_s=5.0)
    driver = ArmDriver(c.bus)
    table = c.sim.world.config.table_height_m
    box_id = c.bus.query(SIM_SPAWN, SpawnRequest(name="food_box", x_m=0.65, y_m=-0.2), timeout_s=10).object_ids[0]
    top = table + c.sim.world.objects[box_id].spec.extent_m[1][2]
    level = (0.0, 0.0, 0.0)
    above = driver.move("r", pose_command((0.65, -0.2, top + 0.1), level, speed_mps=0.15)).tick
    target = (0.65, -0.2, table + 0.02)  # inside the box
    with pytest.raises(MotionFailed) as blocked:
        driver.move("r", pose_command(target, level, speed_mps=0.05))
    assert blocked.value.kind == "blocked", blocked.value
    # Stopped on its way down (from 10 cm over the box), above the box top, and reported within a second or two of
    # touching it rather than after the move's 300 ticks.
    stopped = hand_position(driver.states["r"])
    assert top < stopped[2] < top + 0.09 and abs(blocked.value.distance_m - (stopped[2] - target[2])) < 0.005
    assert driver.states["r"].tick - above < 3 * 30, driver.states["r"].tick - above
    with pytest.raises(MotionFailed) as rejected:
        driver.move("r", pose_command((1.6, -0.2, table + 0.1), level))
    assert rejected.value.kind == "rejected" and "out of reach" in str(rejected.value)


@pytest.mark.parametrize("x, y, heading", [(0.64, 0.17, -1.35), (0.51, 0.0, -2.86), (0.57, 0.05, -2.76)])
def test_the_sweeping_hand_comes_down_to_its_start_where_a_level_one_stops_short(client, x, y, heading):  # noqa: F811
    """Measured placements of the left arm's sweep where a level hand stopped 5-7 cm short of its start, its
    forearm on the table (on the arm's boxes; on its hulls 2.1-5.5 cm); the sweep's pitched hand comes down to
    within the executor's contact tolerance, and the level one stops outside it."""
    from workers.executor.primitives import make_primitive
    from workers.executor.behaviour import BehaviourConfig

    c = client(lockstep_timeout_s=5.0)
    driver, sweep = ArmDriver(c.bus), make_primitive("gripper_sweep")
    start = (x, y, c.sim.world.config.table_height_m + sweep.hand_height_m(0.06))
    rpy = sweep.hand_rpy(heading)
    driver.move("l", pose_command((x, y, start[2] + 0.1), rpy, joint_space=True))
    try:
        state = driver.move("l", pose_command(start, rpy, speed_mps=0.05))
    except MotionFailed as failure:
        assert failure.kind == "blocked" and failure.distance_m < BehaviourConfig().contact_tolerance_m, failure
        state = driver.states["l"]
    assert np.linalg.norm(hand_position(state) - start) < BehaviourConfig().contact_tolerance_m
    level = (0.0, 0.0, rpy[2])
    driver.move("l", pose_command((x, y, start[2] + 0.1), level, joint_space=True))
    with pytest.raises(MotionFailed) as stopped:
        driver.move("l", pose_command(start, level, speed_mps=0.05))
    assert stopped.value.kind == "blocked" and stopped.value.distance_m > BehaviourConfig().contact_tolerance_m
