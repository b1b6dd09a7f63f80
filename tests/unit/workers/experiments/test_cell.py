"""The experiment cell's experimenter: an arm that did not get back to its ready pose is put back, the object left
where it lies."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.control import BehaviourRequest, BehaviourResult
from schemas.topics import CONTROL_BEHAVIOUR
from workers.experiments.cell import HALF_RESOLUTION, Cell
from workers.arm.driver import ArmDriver
from workers.arm.motion import pose_command


def _hand(driver: ArmDriver, side: str) -> np.ndarray:
    p = driver.states[side].hand.position
    return np.array([p.x, p.y, p.z])


@pytest.mark.parametrize("retreated", [True, False])
def test_an_arm_left_away_from_its_ready_pose_is_put_back_with_the_object_where_it_was(retreated):
    cell = Cell(["centroid"], camera=HALF_RESOLUTION)
    try:
        cell.place("salt", 0.6, 0.05, 0.7)
        driver = ArmDriver(cell.bus)
        driver.step()
        ready = _hand(driver, "l")
        driver.move("l", pose_command((0.5, 0.2, ready[2] - 0.05), (0.0, 0.0, 0.0), speed_mps=0.2))
        away = _hand(driver, "l")
        assert np.linalg.norm(away - ready) > 0.3
        real_query = cell.bus.query

        def query(topic, request, **options):  # the executor's reply, as after a retreat that failed (or not)
            if topic == CONTROL_BEHAVIOUR:
                return BehaviourResult(success=False, outcome="not_moving", arm="l", retreated=retreated)
            return real_query(topic, request, **options)

        cell.bus.query = query
        before = cell.object_xy()
        cell.attempt(BehaviourRequest(goal_x_m=0.6, goal_y_m=-0.15))
        driver.step()
        expected = away if retreated else ready
        assert np.linalg.norm(_hand(driver, "l") - expected) < 0.01
        assert np.linalg.norm(cell.object_xy() - before) < 0.002
    finally:
        cell.close()


def test_an_object_knocked_off_the_table_is_placed_where_the_experimenter_last_put_it():
    """An arm not back in its ready pose is put back by a reset, which places the object again where it lies. One
    knocked off the table cannot be placed there (the simulator refuses: measured, a red bottle knocked 2.8 m away
    ended that object's exploration), so it is placed where the experimenter last put it; the attempt still
    records where it went."""
    import msgspec

    cell = Cell(["centroid"], camera=HALF_RESOLUTION)
    try:
        cell.place("red_bottle", 0.6, 0.05, 0.7)
        real_query = cell.bus.query

        def query(topic, request, **options):  # the bottle knocked off the table, the arm not back
            if topic == CONTROL_BEHAVIOUR:
                pose = cell.truth["pose"]
                off = msgspec.structs.replace(pose.position, x=-1.303, y=-2.566, z=0.05)
                cell.truth["pose"] = msgspec.structs.replace(pose, position=off)
                return BehaviourResult(success=False, outcome="not_moving", arm="l", retreated=False)
            return real_query(topic, request, **options)

        cell.bus.query = query
        truth = cell.attempt(BehaviourRequest(goal_x_m=0.6, goal_y_m=-0.15))
        assert truth.true_final[:2] == pytest.approx((-1.303, -2.566))
        assert np.allclose(cell.object_xy(), (0.6, 0.05), atol=0.002)
    finally:
        cell.close()
