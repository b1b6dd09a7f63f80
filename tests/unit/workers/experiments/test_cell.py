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
